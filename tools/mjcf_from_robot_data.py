"""Writes a planar MJCF model from a robot-data JSON file (segment set B, nominal pose).

    python tools/mjcf_from_robot_data.py ../shared/robot-data/coman.json robots/coman

The JSON gives segment masses, centres of mass, inertia tensors and joint positions taken
from the robot's public URDF (see ../shared/robot-data/README.md).  The robot's TOML gives
the sole mesh and the armature.  The output keeps only the sagittal degrees of freedom of
MODEL.md section 1: root slide x, slide z, hinge pitch; hip, knee, ankle per leg; trunk
pitch; shoulder and elbow per arm.  Every other joint is locked at the nominal pose and its
links are lumped into the segments, as the JSON already does.  MuJoCo's own contacts and
constraints are off: jaxwalk computes the ground contact itself (MODEL section 9).

The generated file is committed, so the runtime never needs the JSON.
"""

import json
import pathlib
import sys
import tomllib


def _vec(v):
  return " ".join(f"{x:.6g}" for x in v)


def _inertial(seg):
  i = seg["inertia_com_kgm2"]
  full = [i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]]
  return (f'<inertial pos="{_vec(seg["com_m"])}" mass="{seg["mass_kg"]:.6g}" '
          f'fullinertia="{_vec(full)}"/>')


def _capsule(name, start, end, radius, rgba):
  return (f'<geom name="{name}" type="capsule" fromto="{_vec(start)} {_vec(end)}" '
          f'size="{radius:.4g}" rgba="{rgba}"/>')


def build(data, cfg):
  seg = data["segments_model_B_nominal_pose"]
  contact = cfg["contact"]
  arm = cfg.get("armature", {})
  name = cfg["robot"]["name"]
  leg = cfg["robot"]["leg_length"]
  r_leg = 0.05 * leg  # visual radius only
  waist = seg["pelvis"]["distal_joint"]["position_m"]
  ub = seg["upper_body_without_arms"]

  lines = [
      f'<mujoco model="{name}">',
      '  <compiler angle="radian" autolimits="true"/>',
      f'  <option timestep="{cfg["sim"]["dt"]}" gravity="0 0 -9.81" integrator="Euler">',
      '    <flag contact="disable" constraint="disable" equality="disable" '
      'frictionloss="disable" limit="disable" actuation="disable" eulerdamp="disable"/>',
      '  </option>',
      '  <visual><global offwidth="1280" offheight="720"/></visual>',
      '  <default>',
      '    <geom contype="0" conaffinity="0" density="0"/>',
      '    <site size="0.005" rgba="1 0.3 0.1 1"/>',
      '  </default>',
      '  <asset>',
      '    <texture name="grid" type="2d" builtin="checker" rgb1=".85 .85 .85" '
      'rgb2=".65 .65 .65" width="300" height="300"/>',
      '    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>',
      '    <texture name="sky" type="skybox" builtin="gradient" rgb1=".9 .95 1" '
      'rgb2="1 1 1" width="32" height="32"/>',
      '  </asset>',
      '  <worldbody>',
      '    <light name="sun" pos="0 -2 4" dir="0 0.5 -1" directional="true"/>',
      '    <geom name="floor" type="plane" size="0 0 0.05" material="grid"/>',
      # The pelvis z is placed by the loader; 1 m keeps the file valid on its own.
      '    <body name="pelvis" pos="0 0 1">',
      '      <camera name="side" mode="trackcom" pos="0 -1.7 0.05" xyaxes="1 0 0 0 0.1 1"/>',
      '      <joint name="root_x" type="slide" axis="1 0 0"/>',
      '      <joint name="root_z" type="slide" axis="0 0 1"/>',
      '      <joint name="root_pitch" type="hinge" axis="0 1 0"/>',
      f'      {_inertial(seg["pelvis"])}',
      f'      {_capsule("pelvis", [0, -0.6 * r_leg * 3, 0], [0, 0.6 * r_leg * 3, 0], r_leg * 1.2, ".4 .45 .6 1")}',
      f'      <body name="torso" pos="{_vec(waist)}">',
      f'        <joint name="trunk" type="hinge" axis="0 1 0" armature="{arm.get("trunk", 0.0)}"/>',
      f'        {_inertial(ub)}',
      f'        {_capsule("torso", [0, 0, 0], [0, 0, ub["shoulder_joint_L"]["position_m"][2]], r_leg * 2.0, ".4 .45 .6 1")}',
  ]
  for side, rgba in (("L", ".25 .55 .85 1"), ("R", ".85 .45 .25 1")):
    ua, fa = seg[f"upper_arm_{side}"], seg[f"forearm_hand_{side}"]
    sh = ub[f"shoulder_joint_{side}"]["position_m"]
    el = ua["distal_joint"]["position_m"]
    wr = fa["wrist_joint"]["position_m"]
    lines += [
        f'        <body name="upper_arm_{side}" pos="{_vec(sh)}">',
        f'          <joint name="shoulder_{side}" type="hinge" axis="0 1 0" armature="{arm.get("shoulder", 0.0)}"/>',
        f'          {_inertial(ua)}',
        f'          {_capsule(f"upper_arm_{side}", [0, 0, 0], el, r_leg * 0.8, rgba)}',
        f'          <body name="forearm_{side}" pos="{_vec(el)}">',
        f'            <joint name="elbow_{side}" type="hinge" axis="0 1 0" armature="{arm.get("elbow", 0.0)}"/>',
        f'            {_inertial(fa)}',
        f'            {_capsule(f"forearm_{side}", [0, 0, 0], wr, r_leg * 0.7, rgba)}',
        '          </body>',
        '        </body>',
    ]
  lines.append('      </body>')
  hip_y = data["hip"]["hip_pitch_joint_in_root_frame_m"]
  sole_z = contact["sole_z"]
  px, py = contact["points_x"], contact["points_y"]
  for side, rgba in (("L", ".25 .55 .85 1"), ("R", ".85 .45 .25 1")):
    th, sk, ft = seg[f"thigh_{side}"], seg[f"shank_{side}"], seg[f"foot_{side}"]
    knee = th["distal_joint"]["position_m"]
    ankle = sk["distal_joint"]["position_m"]
    lines += [
        f'      <body name="thigh_{side}" pos="{_vec(hip_y[side])}">',
        f'        <joint name="hip_{side}" type="hinge" axis="0 1 0" armature="{arm.get("hip", 0.0)}"/>',
        f'        {_inertial(th)}',
        f'        {_capsule(f"thigh_{side}", [0, 0, 0], knee, r_leg, rgba)}',
        f'        <body name="shank_{side}" pos="{_vec(knee)}">',
        f'          <joint name="knee_{side}" type="hinge" axis="0 1 0" armature="{arm.get("knee", 0.0)}"/>',
        f'          {_inertial(sk)}',
        f'          {_capsule(f"shank_{side}", [0, 0, 0], ankle, r_leg * 0.9, rgba)}',
        f'          <body name="foot_{side}" pos="{_vec(ankle)}">',
        f'            <joint name="ankle_{side}" type="hinge" axis="0 1 0" armature="{arm.get("ankle", 0.0)}"/>',
        f'            {_inertial(ft)}',
        f'            <geom name="foot_{side}" type="box" size="{(px[-1] - px[0]) / 2 + 0.01:.4g} '
        f'{max(abs(y) for y in py) + 0.01:.4g} 0.01" pos="{(px[-1] + px[0]) / 2:.4g} 0 {sole_z + 0.01:.4g}" '
        f'rgba="{rgba}"/>',
    ]
    k = 0
    for x in px:
      for y in py:
        lines.append(f'            <site name="contact_{side}_{k}" pos="{x:.6g} {y:.6g} {sole_z:.6g}"/>')
        k += 1
    lines += ['          </body>', '        </body>', '      </body>']
  lines += ['    </body>', '  </worldbody>', '</mujoco>', '']
  return "\n".join(lines)


def main(argv):
  if len(argv) != 3:
    print(__doc__.splitlines()[2].strip())
    return 2
  data = json.loads(pathlib.Path(argv[1]).read_text())
  robot_dir = pathlib.Path(argv[2])
  cfg = tomllib.loads((robot_dir / "robot.toml").read_text())
  out = robot_dir / cfg["robot"]["mjcf"]
  header = (f"<!-- Generated by tools/mjcf_from_robot_data.py from {pathlib.Path(argv[1]).name} "
            f"({data['source']['repository']} {data['source']['commit'][:7]}, "
            f"{data['source']['license']}); segment set B, nominal pose. -->\n")
  out.write_text(header + build(data, cfg))
  print(f"wrote {out}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
