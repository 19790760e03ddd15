"""A new robot folder from a URDF: the thesis's URDF converter (Appendix A) for jaxwalk.

    jaxwalk import-urdf FILE.urdf --name NAME [--out DIR]

reads the URDF into the sagittal segment figures (urdf.py), writes them as figures.json,
writes a robot.toml with every robot-specific number the figures give and documented
defaults for the rest, and writes the MJCF through the same generator as the shipped robots
(mjcf.py) -- the folder is of the same kind as robots/coman and loads with
`jaxwalk rollout --robot DIR`.

What a URDF cannot say, and the defaults written for it (edit robot.toml to change them,
then rerun `python -m jaxwalk.assembly.mjcf DIR`):
- L_R = the root frame's height above the sole (the thesis's "leg", Table 4.1), M_R the
  total mass;
- actuators: ideal torque sources ("torque"), limited at the URDF's joint effort where it
  gives one, else at controller.toml's adult peak torques scaled to the robot;
- the sagittal joints: a trunk joint when the URDF has a torso pitch joint, arms when it has
  both shoulder and elbow pitch;
- contact: the thesis's Table 3.2 figures for CoMan, WalkMan and Atlas; the sole mesh spans
  the foot's footprint (4 x 2 points);
- fitness: d_min = 18 m x sqrt(l) in 60 s and x_ref_end up to 0.14 L_R (the thesis's four
  robots lie within 20% of these), v_margin 0.05 m/s, speed_sigma 0.1 m/s; dt 0.5 ms and a
  20 N stance threshold scaled by the weight ratio to CoMan's.
"""

from __future__ import annotations

import json
import math
import pathlib
import xml.etree.ElementTree as ET

from jaxwalk.assembly.config import ConfigError

_LEGS = (("hip", "hip_pitch"), ("knee", "knee_pitch"), ("ankle", "ankle_pitch"))


def _efforts(urdf_path: pathlib.Path) -> dict:
  """joint name -> effort limit [Nm] of the URDF's <limit> elements that give one."""
  try:
    root = ET.parse(urdf_path).getroot()
  except (ET.ParseError, OSError):
    return {}
  out = {}
  for joint in root.iter("joint"):
    limit = joint.find("limit")
    if limit is not None and limit.get("effort"):
      try:
        value = float(limit.get("effort"))
      except ValueError:
        continue
      if value > 0:
        out[joint.get("name")] = value
  return out


def _source_name(figures: dict, key: str):
  entry = figures["joints"].get(key)
  if not entry:
    return None
  return entry.get("L", entry).get("source_name")


def robot_toml(figures: dict, name: str, mjcf: str, efforts: dict) -> str:
  """The robot.toml text for figures read from a URDF (see the module docstring)."""
  legs = figures["leg_summary"]
  leg_length = float(legs["root_frame_height_above_sole_m"])
  mass = float(figures["total_mass_kg"])
  l = leg_length / 1.0
  joints = figures["joints"]
  has = lambda key: bool(joints.get(key)) and joints[key].get("L", joints[key]).get(
      "range_about_world_plus_y_rad") is not None
  B = figures["segments_model_B_nominal_pose"]
  trunk = has("torso_pitch") and "upper_body_without_arms" in B
  arms = has("shoulder_pitch") and has("elbow_pitch")
  heel, toe = float(legs["heel_from_ankle_x_m"]), float(legs["toe_from_ankle_x_m"])
  width, ankle_h = float(legs["foot_width_m"]), float(legs["ankle_height_above_sole_m"])
  xs = [heel + (toe - heel) * k / 3 for k in range(4)]
  ys = [-0.4 * width, 0.4 * width]
  fmt = lambda v: f"{v:.6g}"
  kinds = [("hip", "hip_pitch"), ("knee", "knee_pitch"), ("ankle", "ankle_pitch")]
  if trunk:
    kinds.append(("trunk", "torso_pitch"))
  if arms:
    kinds += [("shoulder", "shoulder_pitch"), ("elbow", "elbow_pitch")]
  types, mapping = [], []
  for kind, key in kinds:
    source = _source_name(figures, key)
    effort = efforts.get(source)
    limit = (f"torque_limit = {fmt(effort)}   # URDF effort of {source}" if effort else
             f"# no effort in the URDF for {source}: controller.toml's scaled default limit")
    types.append(f'[actuators.types.{kind}]\nkind = "torque"\n{limit}\n')
    mapping.append(f'{kind} = "{kind}"')
  pose = ["hip = -0.05", "knee = 0.10"] + (["trunk = 0.0"] if trunk else []) + \
      (["shoulder = 0.0", "elbow = -0.3"] if arms else [])
  src = figures.get("source", {})
  return f'''# {name} -- imported from {src.get("path", "a URDF")} by `jaxwalk import-urdf`.
# Every figure of the segments and joints is in figures.json (read from the URDF); what a
# URDF cannot give is a documented default (jaxwalk/assembly/import_urdf.py): check and edit,
# then rewrite the MJCF with `python -m jaxwalk.assembly.mjcf <this folder>`.

[robot]
name = "{name}"
mjcf = "{mjcf}"
figures = "figures.json"
leg_length = {fmt(leg_length)}     # L_R: root frame height above the sole [m]
scaling_mass = {fmt(mass)}    # M_R: total mass [kg]

[model]
trunk_joint = {str(trunk).lower()}
arms = {str(arms).lower()}
imu = "pelvis"

[sim]
dt = 0.0005
init_duration = 2.0

[gait]
stance_threshold = {fmt(20.0 * mass / 31.0 if mass < 31.0 else 20.0)}   # N: 20 N (MODEL §1), lighter robots in proportion
min_stance = 0.2
min_swing = 0.15
max_ankle_for_stance = 0.6
scale_durations = true

[fitness]
d_min = {fmt(18.0 * math.sqrt(l))}
reference_duration = 60.0
speed_sigma = 0.1
v_margin = 0.05

[open_parameters]
x_ref_end = [0.0, {fmt(0.14 * leg_length)}]

[contact]
k_z = 81500.0
d_z = 30.0
k_xy = 8200.0
d_xy = 30.0
mu = 0.8
stiction_speed = 0.01
points_x = [{", ".join(fmt(x) for x in xs)}]
points_y = [{", ".join(fmt(y) for y in ys)}]
sole_z = {fmt(-ankle_h)}

[init_pose]
{chr(10).join(pose)}

[actuators]
bemf_compensation = false  # as the thesis (its 3.1.2); docs/MODELLING.md "Torques"

{chr(10).join(types)}
[actuators.joints]
{chr(10).join(mapping)}
'''


def import_urdf(path, name: str, out=None) -> tuple[pathlib.Path, list]:
  """Write the robot folder `out` (default robots/NAME) for the URDF at `path`.

  Returns (folder, warnings).  Raises ConfigError (urdf.UrdfError) for a URDF that cannot
  be read, and for a folder that already holds a robot.
  """
  from jaxwalk.assembly import mjcf
  from jaxwalk.assembly.config import ROBOTS_DIR
  from jaxwalk.assembly.urdf import figures_from_urdf
  if not name or not name.replace("_", "").replace("-", "").isalnum():
    raise ConfigError(f"--name {name!r}: use letters, digits, '-' and '_'")
  folder = pathlib.Path(out) if out is not None else ROBOTS_DIR / name
  if (folder / "robot.toml").exists():
    raise ConfigError(f"{folder} already holds a robot (robot.toml); choose another --out")
  figures, warnings = figures_from_urdf(path, name=name, nominal_pose="arms_down")
  folder.mkdir(parents=True, exist_ok=True)
  (folder / "figures.json").write_text(json.dumps(figures, indent=1) + "\n")
  (folder / "robot.toml").write_text(robot_toml(figures, name, f"{name}.xml", _efforts(pathlib.Path(path))))
  mjcf.write(folder)
  return folder, warnings
