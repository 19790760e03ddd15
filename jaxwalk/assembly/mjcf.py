"""The one path from a robot's segment figures to its simulation model (MJCF).

    python -m jaxwalk.assembly.mjcf robots/coman        # rewrite robots/coman/coman.xml

Input: a figures dict in the schema of ../shared/robot-data/*.json (segment masses, centres
of mass, inertia tensors, joint positions and ranges of the robot's public description,
copied into the robot folder as figures.json; `jaxwalk import-urdf` produces the same dict
from a URDF, jaxwalk/assembly/urdf.py) and the robot folder's robot.toml ([model], [contact],
[armature], [sim]).  Output: a planar MJCF with docs/model.md §1's degrees of freedom -- root slide
x, slide z, hinge pitch; hip, knee, ankle pitch per leg; and, where robot.toml keeps them,
trunk pitch and shoulder and elbow pitch per arm.  Every other joint is locked at the
nominal pose: its links are already lumped into the segments of the figures, and a
segment the model does not articulate (the upper body without a trunk joint, arms that are
not simulated) is lumped into its parent with the parallel-axis theorem.

Body and joint names are fixed (pelvis, torso, thigh_L, shank_L, foot_L, upper_arm_L,
forearm_L, ...; joints named after their role), which is how robot.py finds them.  The
pelvis body's origin is the midpoint of the two hip-pitch joints (the figures' pelvis frame),
so its height is the hip-midpoint height the fall test uses.  MuJoCo's own contacts,
constraints and limits are off: jaxwalk computes the contact (model.md §9) and the soft limits
itself; the joint ranges are written for those (and for viewers).
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import sys

import numpy as np

ARM_JOINTS = ("shoulder", "elbow")


@dataclasses.dataclass(frozen=True)
class ModelSpec:
  """What the generator needs from robot.toml."""
  name: str
  dt: float
  trunk_joint: bool
  arms: bool
  armature: dict            # joint kind -> kg m^2
  points_x: tuple           # sole mesh in the ankle frame [m]
  points_y: tuple
  sole_z: float
  leg_length: float         # only for the visual capsule radii


@dataclasses.dataclass
class Segment:
  """A rigid segment in a frame parallel to the world: mass, COM and inertia about the COM."""
  mass: float
  com: np.ndarray           # (3,)
  inertia: np.ndarray       # (3, 3) about the COM, world-parallel axes

  @classmethod
  def of(cls, seg: dict) -> "Segment":
    return cls(float(seg["mass_kg"]), np.asarray(seg["com_m"], float),
               np.asarray(seg["inertia_com_kgm2"], float))

  def shifted(self, offset) -> "Segment":
    """The same segment expressed in a frame whose origin is `offset` behind this one's."""
    return Segment(self.mass, self.com + np.asarray(offset, float), self.inertia)


def lump(parts: list[Segment]) -> Segment:
  """One rigid body of several, in a common frame (parallel-axis theorem)."""
  mass = sum(p.mass for p in parts)
  if mass <= 0:
    raise ValueError("cannot lump massless segments")
  com = sum(p.mass * p.com for p in parts) / mass
  inertia = np.zeros((3, 3))
  for p in parts:
    d = p.com - com
    inertia += p.inertia + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
  return Segment(mass, com, inertia)


def _far_end(seg: dict) -> np.ndarray:
  """Where a segment without a distal joint is drawn to: twice its COM from its origin."""
  return 2.0 * np.asarray(seg["com_m"], float)


def _vec(v):
  return " ".join(f"{x:.6g}" for x in v)


def _inertial(s: Segment):
  i = s.inertia
  full = [i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]]
  return f'<inertial pos="{_vec(s.com)}" mass="{s.mass:.6g}" fullinertia="{_vec(full)}"/>'


def _capsule(name, start, end, radius, rgba):
  """A capsule from `start` to `end`; a sphere where they (nearly) coincide, since MuJoCo
  refuses a capsule of zero length (a zero-length segment of an imported robot)."""
  start, end = np.asarray(start, float), np.asarray(end, float)
  if np.linalg.norm(end - start) < 1e-6:
    return f'<geom name="{name}" type="sphere" pos="{_vec(start)}" size="{radius:.4g}" rgba="{rgba}"/>'
  return (f'<geom name="{name}" type="capsule" fromto="{_vec(start)} {_vec(end)}" '
          f'size="{radius:.4g}" rgba="{rgba}"/>')


def _upper_body(indent, shoulders, com, leg_length, r_leg, rgba) -> list:
  """The trunk's shapes from its origin (hip midpoint or waist joint): a spine up to the
  shoulders' midpoint and a bar between the shoulders; without arms, up to twice its COM."""
  if shoulders:
    top = 0.5 * (shoulders["L"] + shoulders["R"]) if len(shoulders) == 2 else \
        next(iter(shoulders.values()))
  else:
    top = np.array([0.0, 0.0, max(2.0 * float(com[2]), 0.1 * leg_length)])
  out = [f'{indent}{_capsule("trunk", [0, 0, 0], top, 2 * r_leg, rgba)}']
  if len(shoulders) == 2:
    out.append(f'{indent}{_capsule("shoulders", shoulders["R"], shoulders["L"], 1.2 * r_leg, rgba)}')
  return out


def _range(figures: dict, joint: str, side: str = "L"):
  entry = figures["joints"].get(f"{joint}_pitch")
  if entry is None:
    return None
  entry = entry.get(side, entry)
  rng = entry.get("range_about_world_plus_y_rad")
  return None if rng is None else (float(rng[0]), float(rng[1]))


def _joint(name: str, kind: str, spec: ModelSpec, figures: dict, side: str = "L") -> str:
  rng = _range(figures, kind, side)
  extra = "" if rng is None else f' range="{rng[0]:.6g} {rng[1]:.6g}"'
  return (f'<joint name="{name}" type="hinge" axis="0 1 0" '
          f'armature="{spec.armature.get(kind, 0.0):.6g}"{extra}/>')


def model_segments(figures: dict, spec: ModelSpec):
  """The bodies the model articulates: (root, torso or None, arms {side: (upper, fore)} or
  None), each a Segment in its own frame, plus the joint positions that connect them."""
  B = figures["segments_model_B_nominal_pose"]
  has_torso = "pelvis" in B and "upper_body_without_arms" in B
  if spec.trunk_joint and not has_torso:
    raise ValueError(f"{spec.name}: the figures have no torso pitch joint; set trunk_joint = false")
  if has_torso:
    pelvis = Segment.of(B["pelvis"])
    waist = np.asarray(B["pelvis"]["distal_joint"]["position_m"], float)
    upper = B["upper_body_without_arms"]
  else:
    pelvis, waist, upper = None, np.zeros(3), B["trunk_without_arms"]
  body = Segment.of(upper)
  # A robot without arms has them in the trunk already (no shoulder joints in the figures);
  # an arm without an elbow is one segment, one without a wrist ends at twice its COM.
  shoulders = {s: np.asarray(upper[f"shoulder_joint_{s}"]["position_m"], float)
               for s in "LR" if f"shoulder_joint_{s}" in upper}
  arms = {}
  for s in shoulders:
    ua, fa = B[f"upper_arm_{s}"], B.get(f"forearm_hand_{s}")
    if fa is None:
      arms[s] = (Segment.of(ua), None, _far_end(ua), None)
      continue
    elbow = np.asarray(ua["distal_joint"]["position_m"], float)
    wrist = np.asarray(fa["wrist_joint"]["position_m"], float) if "wrist_joint" in fa \
        else _far_end(fa)
    arms[s] = (Segment.of(ua), Segment.of(fa), elbow, wrist)
  complete = len(arms) == 2 and all(a[1] is not None for a in arms.values())
  if spec.arms and not complete:
    raise ValueError(f"{spec.name}: the figures have no two arms of shoulder and elbow; "
                     "set arms = false")
  if not spec.arms:   # arms hang at the nominal pose, part of the body they hang from
    parts = [body]
    for s, (ua, fa, elbow, _) in arms.items():
      parts.append(ua.shifted(shoulders[s]))
      if fa is not None:
        parts.append(fa.shifted(shoulders[s] + elbow))
    body = lump([p for p in parts if p.mass > 0])
  if spec.trunk_joint:
    return pelvis, (body, waist), shoulders, (arms if spec.arms else None)
  root = body if pelvis is None else lump([pelvis, body.shifted(waist)])
  # Without a trunk joint the arms hang from the root body.
  shoulders = {s: p + waist for s, p in shoulders.items()}
  return root, None, shoulders, (arms if spec.arms else None)


def build(figures: dict, spec: ModelSpec, source: str = "") -> str:
  """The MJCF text of the planar model."""
  root, torso, shoulders, arms = model_segments(figures, spec)
  r_leg = 0.05 * spec.leg_length   # visual radius only
  px, py = spec.points_x, spec.points_y
  header = f"<!-- Generated by jaxwalk.assembly.mjcf from {source or 'figures'}; do not edit by hand. -->"
  lines = [
      header,
      f'<mujoco model="{spec.name}">',
      '  <compiler angle="radian" autolimits="true"/>',
      f'  <option timestep="{spec.dt}" gravity="0 0 -9.81" integrator="Euler">',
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
      f'      <camera name="side" mode="trackcom" pos="0 {-3.3 * spec.leg_length:.3g} 0.05" '
      'xyaxes="1 0 0 0 0.1 1"/>',
      '      <joint name="root_x" type="slide" axis="1 0 0"/>',
      '      <joint name="root_z" type="slide" axis="0 0 1"/>',
      '      <joint name="root_pitch" type="hinge" axis="0 1 0"/>',
      f'      {_inertial(root)}',
  ]
  # Visual geometry only (density 0, contacts off): each segment is drawn from its proximal
  # joint to its distal joints, so that every body's shapes meet its parent's at the joint.
  B = figures["segments_model_B_nominal_pose"]
  hips = figures["hip"]["hip_pitch_joint_in_root_frame_m"]
  mid = 0.5 * (np.asarray(hips["L"], float) + np.asarray(hips["R"], float))
  hip_at = {s: np.asarray(hips[s], float) - mid for s in "LR"}
  grey = ".4 .45 .6 1"
  lines.append(f'      {_capsule("pelvis", hip_at["R"], hip_at["L"], 1.2 * r_leg, grey)}')
  indent = "      "
  if torso is not None:
    seg, waist = torso
    if np.linalg.norm(waist) > 1e-6:
      lines.append(f'      {_capsule("waist", [0, 0, 0], waist, 1.5 * r_leg, grey)}')
    lines += [f'      <body name="torso" pos="{_vec(waist)}">',
              f'        {_joint("trunk", "torso", spec, figures)}',
              f'        {_inertial(seg)}']
    indent = "        "
    top_com = seg.com
  else:
    top_com = root.com
  lines += _upper_body(indent, shoulders, top_com, spec.leg_length, r_leg, grey)
  if arms is not None:
    for side, rgba in (("L", ".25 .55 .85 1"), ("R", ".85 .45 .25 1")):
      ua, fa, elbow, wrist = arms[side]
      lines += [
          f'{indent}<body name="upper_arm_{side}" pos="{_vec(shoulders[side])}">',
          f'{indent}  {_joint(f"shoulder_{side}", "shoulder", spec, figures, side)}',
          f'{indent}  {_inertial(ua)}',
          f'{indent}  {_capsule(f"upper_arm_{side}", [0, 0, 0], elbow, 0.8 * r_leg, rgba)}',
          f'{indent}  <body name="forearm_{side}" pos="{_vec(elbow)}">',
          f'{indent}    {_joint(f"elbow_{side}", "elbow", spec, figures, side)}',
          f'{indent}    {_inertial(fa)}',
          f'{indent}    {_capsule(f"forearm_{side}", [0, 0, 0], wrist, 0.7 * r_leg, rgba)}',
          f'{indent}  </body>',
          f'{indent}</body>']
  if torso is not None:
    lines.append('      </body>')
  for side, rgba in (("L", ".25 .55 .85 1"), ("R", ".85 .45 .25 1")):
    th, sk, ft = B[f"thigh_{side}"], B[f"shank_{side}"], B[f"foot_{side}"]
    knee = th["distal_joint"]["position_m"]
    ankle = sk["distal_joint"]["position_m"]
    half_h = 0.02 * spec.leg_length
    plate_top = spec.sole_z + 2 * half_h
    lines += [
        f'      <body name="thigh_{side}" pos="{_vec(hip_at[side])}">',
        f'        {_joint(f"hip_{side}", "hip", spec, figures, side)}',
        f'        {_inertial(Segment.of(th))}',
        f'        {_capsule(f"thigh_{side}", [0, 0, 0], knee, r_leg, rgba)}',
        f'        <body name="shank_{side}" pos="{_vec(knee)}">',
        f'          {_joint(f"knee_{side}", "knee", spec, figures, side)}',
        f'          {_inertial(Segment.of(sk))}',
        f'          {_capsule(f"shank_{side}", [0, 0, 0], ankle, 0.9 * r_leg, rgba)}',
        f'          <body name="foot_{side}" pos="{_vec(ankle)}">',
        f'            {_joint(f"ankle_{side}", "ankle", spec, figures, side)}',
        f'            {_inertial(Segment.of(ft))}',
        f'            <geom name="foot_{side}" type="box" size="{(px[-1] - px[0]) / 2 + 0.01:.4g} '
        f'{max(abs(y) for y in py) + 0.01:.4g} {half_h:.4g}" '
        f'pos="{(px[-1] + px[0]) / 2:.4g} 0 {spec.sole_z + half_h:.4g}" rgba="{rgba}"/>',
    ]
    if plate_top < 0:   # the ankle stands above the plate: a post joins them
      lines.append(f'            {_capsule(f"ankle_{side}", [0, 0, 0], [0, 0, plate_top], 0.7 * r_leg, rgba)}')
    k = 0
    for x in px:
      for y in py:
        lines.append(f'            <site name="contact_{side}_{k}" pos="{x:.6g} {y:.6g} {spec.sole_z:.6g}"/>')
        k += 1
    lines += ['          </body>', '        </body>', '      </body>']
  lines += ['    </body>', '  </worldbody>', '</mujoco>', '']
  return "\n".join(lines)


def armature(cfg) -> dict:
  """Armature per joint kind: robot.toml's [armature], else controller.toml's scaled default."""
  from jaxwalk.assembly import scaling
  from jaxwalk.assembly.config import load_controller_table, load_human_model
  r = scaling.ratios(cfg.leg_length, cfg.scaling_mass, load_human_model())
  gains = scaling.controller_gains(load_controller_table(), r)
  # figures' joint kind -> (robot.toml [armature] key, controller.toml group)
  default = {"hip": ("hip", "leg"), "knee": ("knee", "leg"), "ankle": ("ankle", "leg"),
             "torso": ("trunk", "trunk"), "shoulder": ("shoulder", "arm"), "elbow": ("elbow", "arm")}
  return {kind: cfg.armature.get(key, gains[f"armature.{group}"]) for kind, (key, group) in default.items()}


def spec_from_config(cfg) -> ModelSpec:
  """The generator's inputs from a loaded RobotConfig (jaxwalk.assembly.config)."""
  return ModelSpec(name=cfg.name, dt=cfg.dt, trunk_joint=cfg.trunk_joint, arms=cfg.arms,
                   armature=armature(cfg), points_x=cfg.points_x, points_y=cfg.points_y,
                   sole_z=cfg.sole_z, leg_length=cfg.leg_length)


def write(robot_dir) -> pathlib.Path:
  """Regenerate the MJCF of the robot folder from its figures.json and robot.toml."""
  from jaxwalk.assembly.config import load_robot_config
  cfg = load_robot_config(robot_dir, require_mjcf=False)
  figures = json.loads(cfg.figures.read_text())
  src = figures.get("source", {})
  source = (f"{cfg.figures.name} ({src.get('repository', '')} {str(src.get('commit', ''))[:7]}, "
            f"{src.get('license', '')})").replace("--", "-")
  cfg.mjcf.write_text(build(figures, spec_from_config(cfg), source))
  return cfg.mjcf


def main(argv):
  if len(argv) != 2:
    print(__doc__.splitlines()[2].strip())
    return 2
  print(f"wrote {write(argv[1])}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
