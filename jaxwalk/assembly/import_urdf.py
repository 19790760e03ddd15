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
  gives one of at least half controller.toml's adult peak torque scaled to the robot, else
  at that scaled torque (with a warning: some files carry placeholder efforts);
- the sagittal joints: a trunk joint when the URDF has a torso pitch joint, arms when it has
  both shoulder and elbow pitch;
- contact: the thesis's Table 3.2 figures for CoMan, WalkMan and Atlas, used as they are for
  robots of CoMan's weight and up; lighter robots get them dynamically scaled from CoMan
  (model.md §2: stiffness like force over length, m/l; damping like force over speed,
  m/sqrt(l)); the sole mesh spans the foot's footprint (4 x 2 points);
- time step: CoMan's 0.5 ms, times sqrt(l) below CoMan's leg (a contact's period scales with
  the time ratio);
- fitness: d_min = 18 m x sqrt(l) in 60 s and x_ref_end up to 0.14 L_R (the thesis's four
  robots lie within 20% of these), v_margin 0.05 m/s, speed_sigma 0.1 m/s; dt 0.5 ms and a
  20 N stance threshold scaled by the weight ratio to CoMan's.

Checks before anything is reported: a robot under MIN_MASS kg or with legs shorter than
MIN_LEG m is refused (not a walker the model is made for); every segment's inertia is made
physical (principal moments raised until each pair sums to at least the third, and to a
floor; a raise above 1% of a segment's largest moment is a warning); the written MJCF is
loaded with MuJoCo and the folder with jaxwalk's config loader.  README.md in the folder
lists what was imported (report_table).
"""

from __future__ import annotations

import json
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

from jaxwalk.assembly.config import ConfigError

MIN_MASS = 0.5          # kg: below this a URDF is not a walker (a gripper, a placeholder)
MIN_LEG = 0.05          # m: hip-to-ankle length below which it is refused
# CoMan, the reference of the thesis's contact figures (Table 3.2) and time step (model.md §1).
REF_MASS, REF_LEG, REF_DT = 31.0, 0.52, 0.0005
CONTACT = {"k_z": 81500.0, "d_z": 30.0, "k_xy": 8200.0, "d_xy": 30.0}
# A segment's principal moment raised by more than this share of its largest is a warning.
INERTIA_WARN = 0.01
# Principal moments are kept at least this share of the largest (MuJoCo needs them > 0).
INERTIA_FLOOR = 1e-6
INERTIA_MIN = 1e-9      # kg m^2, and at least this (a massless-inertia link zeroed in a file)
SEGMENT_BLOCKS = ("segments_model_A_zero_pose", "segments_model_A_nominal_pose",
                  "segments_model_B_nominal_pose")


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


def valid_inertia(inertia) -> tuple[list, list]:
  """A physical inertia tensor near the one given: principal moments raised (never lowered)
  until each is at least INERTIA_FLOOR of the largest and the triangle inequality holds
  (I_a + I_b >= I_c, which a rigid body always meets but rounding and lumping can break).

  Returns (tensor as nested lists, [(principal moment before, raise)] for each raised)."""
  i = np.asarray(inertia, float)
  i = 0.5 * (i + i.T)
  w, v = np.linalg.eigh(i)
  top = max(float(np.abs(w).max()), 1e-12)
  new = np.maximum(w, max(INERTIA_FLOOR * top, INERTIA_MIN))
  # The largest moment must not exceed the other two together: raise the smaller ones
  # evenly (with a relative margin that survives the MJCF's 6 significant digits).
  excess = new[2] - (new[0] + new[1]) + 1e-5 * new[2]
  if excess > 0:
    new[0] += 0.5 * excess
    new[1] += 0.5 * excess
  raised = [(float(a), float(b - a)) for a, b in zip(w, new) if b - a > 1e-15]
  if not raised:
    return [[float(x) for x in row] for row in i], []
  fixed = v @ np.diag(new) @ v.T
  return [[float(x) for x in row] for row in 0.5 * (fixed + fixed.T)], raised


def make_inertias_valid(figures: dict, warnings: list) -> list:
  """Every segment's inertia made physical in place (valid_inertia); returns one note per
  raised segment of the recommended blocks, and warns where a raise exceeds INERTIA_WARN."""
  notes = []
  for block in SEGMENT_BLOCKS:
    for seg, entry in figures.get(block, {}).items():
      if entry["mass_kg"] <= 0.0:
        continue
      fixed, raised = valid_inertia(entry["inertia_com_kgm2"])
      if not raised:
        continue
      entry["inertia_com_kgm2"] = fixed
      entry["Iyy_com_kgm2"] = fixed[1][1]
      top = max(abs(m) for m, _ in raised) if raised else 0.0
      largest = max(np.linalg.eigvalsh(np.asarray(fixed)))
      share = max(d for _, d in raised) / max(largest, 1e-15)
      text = (f"segment {seg} ({block}): principal moment(s) "
              f"{', '.join(f'{m:.4g}' for m, _ in raised)} kg m^2 raised by "
              f"{', '.join(f'{d:.3g}' for _, d in raised)} ({100 * share:.3g}% of its largest, "
              f"{largest:.4g}) to meet the triangle inequality")
      entry["inertia_made_valid"] = text
      if block == "segments_model_B_nominal_pose":
        notes.append(text)
        if share > INERTIA_WARN:
          warnings.append(text)
  return notes


def check_plausible(figures: dict, path) -> None:
  """Refuses a URDF that is no walker of the model's kind (too light, legs too short)."""
  mass = float(figures["total_mass_kg"])
  if not mass >= MIN_MASS:
    raise ConfigError(f"{path}: total mass {mass:.4g} kg is below {MIN_MASS} kg: not a walking "
                      "robot this model is made for (are the <inertial> masses in kg?)")
  legs = figures["leg_summary"]
  leg = float(legs["hip_to_knee_m"]) + float(legs["knee_to_ankle_m"])
  hip = figures["joints"]["hip_pitch"]["L"]["source_name"]
  if not leg >= MIN_LEG:
    raise ConfigError(f"{path}: the leg from hip {hip!r} to the ankle is {leg:.4g} m, below "
                      f"{MIN_LEG} m: not a walking robot this model is made for")
  height = leg_length(figures)[0]
  if not height > 0.5 * leg:
    raise ConfigError(f"{path}: the legs' branch frame is {height:.4g} m above the sole, less than half "
                      f"the leg ({leg:.4g} m): the legs do not hang below the body at the "
                      "nominal pose")
  for block in ("segments_model_B_nominal_pose",):
    for seg in ("thigh", "shank", "foot"):
      for s in "LR":
        entry = figures[block][f"{seg}_{s}"]
        if entry["mass_kg"] <= 0.0:
          joint = figures["joints"][f"{dict(thigh='hip', shank='knee', foot='ankle')[seg]}_pitch"][s]
          raise ConfigError(f"{path}: segment {seg}_{s} (below joint {joint['source_name']!r}) "
                            "has no mass: every link in it is massless or lacks <inertial>")


def leg_length(figures: dict) -> tuple[float, str]:
  """L_R, the thesis's "leg" (Table 4.1: the pelvis frame's height above the sole): the root
  frame's height where the legs branch from the root link, else the height of the link they
  branch from (AzureLoong's and ToddlerBot's roots are the upper torso, above a waist chain).
  Returns (L_R, note: empty where it is the root frame's)."""
  hip = figures["hip"]
  root = float(figures["leg_summary"]["root_frame_height_above_sole_m"])
  branch = hip.get("legs_branch_link")
  if branch is None or hip["root_frame"].split(" ")[0] == branch:
    return root, ""
  height = float(hip["legs_branch_link_height_above_sole_m"])
  return height, (f"the legs branch from link {branch!r}, not from the root link: L_R is its "
                  f"frame's height above the sole, {height:.4g} m (the root frame's is "
                  f"{root:.4g} m)")


def defaults(figures: dict) -> dict:
  """The size-dependent defaults of robot.toml (see the module docstring)."""
  from jaxwalk.assembly import scaling
  from jaxwalk.assembly.config import load_controller_table, load_human_model
  mass = float(figures["total_mass_kg"])
  leg = leg_length(figures)[0]
  k = min(1.0, (mass / REF_MASS) / (leg / REF_LEG))
  d = min(1.0, (mass / REF_MASS) / math.sqrt(leg / REF_LEG))
  contact = {"k_z": CONTACT["k_z"] * k, "d_z": CONTACT["d_z"] * d,
             "k_xy": CONTACT["k_xy"] * k, "d_xy": CONTACT["d_xy"] * d}
  dt = REF_DT * min(1.0, math.sqrt(leg / REF_LEG))
  dt = math.floor(dt * 1e5) / 1e5          # whole 10 us
  r = scaling.ratios(leg, mass, load_human_model())
  gains = scaling.controller_gains(load_controller_table(), r)
  torque = {kind: gains[f"torque_limit.{kind}"]
            for kind in ("hip", "knee", "ankle", "trunk", "shoulder", "elbow")}
  return {"contact": contact, "dt": dt, "torque": torque, "contact_scale": (k, d)}


KNEE_STAND = 0.10        # rad: the bundled robots' standing knee flexion
HIP_STAND = -0.05        # rad: and hip flexion, kept where the COM is over the feet
COM_OFF_FOOT = 0.1       # share of the foot length the COM may lie from above the ankle


def standing_hip(figures: dict) -> tuple[float, str]:
  """The standing pose's hip angle: the bundled robots' -0.05 rad where the whole-body COM
  lies within COM_OFF_FOOT foot lengths of the ankle (as on all four), else the hip angle
  (pelvis upright, knee KNEE_STAND) that puts the ankles under the COM, so the robot does
  not start by falling off its heels or toes.  Returns (angle, note)."""
  g = figures["leg_geometry_per_side"]["L"]
  hip, ankle = np.asarray(g["hip_pitch_joint_m"]), np.asarray(g["ankle_pitch_joint_m"])
  com = np.asarray(figures["whole_body_com"]["nominal_pose_root_frame_m"])
  foot = float(g["foot_length_m"])
  if abs(com[0] - ankle[0]) <= COM_OFF_FOOT * foot:
    return HIP_STAND, ""
  t, sh = np.asarray(g["hip_to_knee_sagittal_dx_dz_m"]), np.asarray(g["knee_to_ankle_sagittal_dx_dz_m"])
  x_of = lambda th, v: v[0] * math.cos(th) + v[1] * math.sin(th)   # rotation about +y
  angles = np.linspace(-0.6, 0.4, 1001)
  reach = np.array([x_of(h, t) + x_of(h + KNEE_STAND, sh) for h in angles])
  h = float(angles[np.argmin(np.abs(reach - (com[0] - hip[0])))])
  return round(h, 3), (f"the whole-body COM lies {com[0] - ankle[0]:+.3g} m from the ankle at the "
                       f"nominal pose: the standing hip angle is {h:.3g} rad (not {HIP_STAND}) to "
                       "put the ankles under it")


def robot_toml(figures: dict, name: str, mjcf: str, efforts: dict, warnings: list | None = None) -> str:
  """The robot.toml text for figures read from a URDF (see the module docstring)."""
  warnings = [] if warnings is None else warnings
  legs = figures["leg_summary"]
  l_r, l_note = leg_length(figures)
  if l_note:
    warnings.append(l_note)
  mass = float(figures["total_mass_kg"])
  l = l_r / 1.0
  joints = figures["joints"]
  has = lambda key: bool(joints.get(key)) and joints[key].get("L", joints[key]).get(
      "range_about_world_plus_y_rad") is not None
  B = figures["segments_model_B_nominal_pose"]
  trunk = has("torso_pitch") and "upper_body_without_arms" in B
  arms = has("shoulder_pitch") and has("elbow_pitch") and all(
      f"forearm_hand_{s}" in B for s in "LR")
  size = defaults(figures)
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
    scaled = size["torque"][kind]
    if effort and effort >= 0.5 * scaled:
      limit = f"torque_limit = {fmt(effort)}   # URDF effort of {source}"
    elif effort:
      limit = (f"# URDF effort of {source} is {fmt(effort)} Nm, under half the scaled adult peak "
               f"torque {fmt(scaled)} Nm: the scaled default limit is used")
      warnings.append(f"joint {source!r}: URDF effort {effort:g} Nm is under half the scaled "
                      f"adult peak torque ({scaled:.3g} Nm); the {kind} is limited at "
                      f"{scaled:.3g} Nm (set torque_limit in robot.toml to change)")
    else:
      limit = (f"# no effort in the URDF for {source}: controller.toml's scaled default limit "
               f"({fmt(scaled)} Nm)")
    types.append(f'[actuators.types.{kind}]\nkind = "torque"\n{limit}\n')
    mapping.append(f'{kind} = "{kind}"')
  hip_angle, hip_note = standing_hip(figures)
  if hip_note:
    warnings.append(hip_note)
  pose = [f"hip = {hip_angle:g}", f"knee = {KNEE_STAND:g}"] + (["trunk = 0.0"] if trunk else []) + \
      (["shoulder = 0.0", "elbow = -0.3"] if arms else [])
  c = size["contact"]
  k_s, d_s = size["contact_scale"]
  contact_note = ("# the thesis's Table 3.2 (model.md §9), as for CoMan, WALK-MAN and Atlas" if k_s >= 1.0
                  else f"# Table 3.2 scaled from CoMan (model.md §2): stiffness x {k_s:.3g} (m/l), "
                       f"damping x {d_s:.3g} (m/sqrt(l))")
  src = figures.get("source", {})
  return f'''# {name} -- imported from {src.get("path", "a URDF")} by `jaxwalk import-urdf`.
# Every figure of the segments and joints is in figures.json (read from the URDF); what a
# URDF cannot give is a documented default (jaxwalk/assembly/import_urdf.py): check and edit,
# then rewrite the MJCF with `python -m jaxwalk.assembly.mjcf <this folder>`.  README.md
# lists what was imported.

[robot]
name = "{name}"
mjcf = "{mjcf}"
figures = "figures.json"
leg_length = {fmt(l_r)}     # L_R: {"root frame" if not l_note else "legs' branch link frame"} height above the sole [m]
scaling_mass = {fmt(mass)}    # M_R: total mass [kg]

[model]
trunk_joint = {str(trunk).lower()}
arms = {str(arms).lower()}
imu = "pelvis"

[sim]
dt = {fmt(size["dt"])}   # s: CoMan's 0.5 ms{"" if size["dt"] >= REF_DT else ", times sqrt(l) (a smaller robot's contact is faster)"}
init_duration = 2.0

[gait]
stance_threshold = {fmt(20.0 * mass / 31.0 if mass < 31.0 else 20.0)}   # N: 20 N (model.md §1), lighter robots in proportion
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
x_ref_end = [0.0, {fmt(0.14 * l_r)}]

[contact]
{contact_note}
k_z = {fmt(c["k_z"])}
d_z = {fmt(c["d_z"])}
k_xy = {fmt(c["k_xy"])}
d_xy = {fmt(c["d_xy"])}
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


def _num(x, digits=4) -> str:
  return "-" if x is None else f"{float(x):.{digits}g}"


def _axis(v) -> str:
  return "(" + ", ".join(f"{float(a):+.2f}" for a in v) + ")"


def report_table(figures: dict, toml_text: str, warnings: list, notes: list) -> str:
  """What was imported, as Markdown: segments, joints kept and locked, soles, warnings."""
  B = figures["segments_model_B_nominal_pose"]
  out = [f"# {figures['robot']}: imported by `jaxwalk import-urdf`", "",
         f"Source: `{figures['source']['path']}` (sha256 {figures['source']['sha256'][:12]}).  "
         f"Total mass {_num(figures['total_mass_kg'])} kg, root frame "
         f"{_num(figures['leg_summary']['root_frame_height_above_sole_m'])} m above the sole.  "
         "Segment frames: origin at the proximal joint, world-parallel axes (figures.json "
         "`conventions`); the MJCF is generated from segment set B "
         "(`segments_model_B_nominal_pose`).", "",
         "## Segments", "",
         "| segment | mass kg | length m | COM x, z m | Iyy COM kg m^2 | links |",
         "|---|---|---|---|---|---|"]
  for seg, e in B.items():
    com = e["com_m"]
    length = e.get("segment_length_sagittal_m")
    out.append(f"| {seg} | {_num(e['mass_kg'])} | {_num(length)} | {_num(com[0])}, "
               f"{_num(com[2])} | {_num(e['Iyy_com_kgm2'])} | {len(e['links'])} |")
  out += ["", "## Joints kept (sagittal)", "",
          "| role | side | URDF joint | world axis, nominal pose | range about +y rad |",
          "|---|---|---|---|---|"]
  for role, entry in figures["joints"].items():
    if not entry:
      continue
    for side, j in (entry.items() if "L" in entry else [("-", entry)]):
      rng = j["range_about_world_plus_y_rad"]
      out.append(f"| {role} | {side} | {j['source_name']} | "
                 f"{_axis(j['source_axis_world_nominal_pose'])} | "
                 f"{'-' if rng is None else f'{rng[0]:.3g} .. {rng[1]:.3g}'} |")
  model = [l for l in toml_text.splitlines() if l.startswith(("trunk_joint", "arms ="))]
  out += ["", f"Simulated: legs, {'; '.join(model)} (robot.toml [model]).", "",
          "## Joints locked at the nominal pose", ""]
  axes = figures.get("locked_joints_world_axis_nominal_pose", {})
  locked = figures["other_movable_joints_locked_at_nominal_pose"]
  out += [f"{len(locked)} joint(s): " + ", ".join(
      f"{j} {_axis(axes[j])}" if j in axes else j for j in locked) if locked else "none"]
  pose = figures["nominal_pose"]["joint_values_rad"]
  if pose:
    out += ["", "Nominal pose (others 0): " + ", ".join(f"{k} = {v:.4g}" for k, v in pose.items())]
  contact = [l for l in toml_text.splitlines() if l.startswith(("points_x", "points_y", "sole_z"))]
  out += ["", "## Feet", "",
          "| side | ankle above sole m | heel, toe from ankle m | width m | source |",
          "|---|---|---|---|---|"]
  for s, g in figures["leg_geometry_per_side"].items():
    out.append(f"| {s} | {_num(g['ankle_height_above_sole_m'])} | {_num(g['heel_from_ankle_x_m'])}, "
               f"{_num(g['toe_from_ankle_x_m'])} | {_num(g['foot_width_m'])} | "
               f"{g['foot_extent_source']} |")
  out += ["", "Sole points in the ankle frame (robot.toml [contact]): " + "; ".join(contact)]
  out += ["", "## Inertias made valid", ""] + ([f"- {n}" for n in notes] or ["none needed"])
  out += ["", "## Warnings", ""] + ([f"- {w}" for w in warnings] or ["none"])
  return "\n".join(out) + "\n"


def self_check(folder: pathlib.Path) -> None:
  """Loads the written folder as a run would: jaxwalk's config and MuJoCo's compiler."""
  import mujoco
  from jaxwalk.assembly.config import load_robot_config
  cfg = load_robot_config(folder)
  try:
    mujoco.MjModel.from_xml_path(str(cfg.mjcf))
  except ValueError as e:
    raise ConfigError(f"{cfg.mjcf}: MuJoCo refuses the written model: "
                      f"{' '.join(str(e).split())}") from None


def import_urdf(path, name: str, out=None) -> tuple[pathlib.Path, list]:
  """Write the robot folder `out` (default robots/NAME) for the URDF at `path`.

  Returns (folder, warnings).  Raises ConfigError (urdf.UrdfError) for a URDF that cannot
  be read or is no walker (check_plausible), for a folder that already holds a robot, and
  for a written model that does not load (the files written are removed again).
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
  check_plausible(figures, path)
  notes = make_inertias_valid(figures, warnings)
  toml_text = robot_toml(figures, name, f"{name}.xml", _efforts(pathlib.Path(path)), warnings)
  made = not folder.exists()
  folder.mkdir(parents=True, exist_ok=True)
  written = [folder / "figures.json", folder / "robot.toml", folder / f"{name}.xml",
             folder / "README.md"]
  try:
    written[0].write_text(json.dumps(figures, indent=1) + "\n")
    written[1].write_text(toml_text)
    try:
      mjcf.write(folder)
    except ValueError as e:
      raise ConfigError(f"{folder}: cannot write the MJCF: {e}") from None
    self_check(folder)
    written[3].write_text(report_table(figures, toml_text, warnings, notes))
  except BaseException:
    for f in written:
      f.unlink(missing_ok=True)
    if made:
      try:
        folder.rmdir()
      except OSError:
        pass
    raise
  return folder, warnings
