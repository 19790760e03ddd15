"""Robot configuration: reading and checking `robots/<name>/robot.toml`.

Every robot-specific number lives in that file (the segment figures live in the MJCF next
to it).  This module turns it into frozen dataclasses and refuses a file with a missing,
mistyped, out-of-range or unknown field with one line that names the field.  The human reference
model (`jaxwalk/data/human.toml`) is read here too.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import pathlib
import tomllib

PACKAGE_DATA = pathlib.Path(__file__).resolve().parent.parent / "data"
ROBOTS_DIR = pathlib.Path(__file__).resolve().parents[2] / "robots"
DEFAULT_ROBOT = "coman"   # the command line's robot when none is named (robots/coman)

LEG_JOINTS = ("hip", "knee", "ankle")
ARM_JOINTS = ("shoulder", "elbow")
# The leg actuators, in the order every per-actuator array starts with.
LEG_ACTUATORS = ("hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R")


class ConfigError(ValueError):
  """A robot folder, config file or parameter file that jaxwalk cannot use."""


TRUNK_LEANS = ("imu", "com")
MAX_DURATION = 3600.0     # [s] simulated per walk


def check_duration(duration: float, init_duration: float, name: str = "duration") -> None:
  """A walk must outlast the initiation phase, or there is no walking to score, and stay
  within MAX_DURATION simulated seconds; `name` is how the caller's user wrote it."""
  if not math.isfinite(duration):
    raise ConfigError(f"{name} {duration}: must be a finite number of seconds")
  if duration <= init_duration:
    raise ConfigError(f"{name} {duration:g} must be longer than the {init_duration:g} s initiation")
  if duration > MAX_DURATION:
    raise ConfigError(f"{name} {duration:g} is over the {MAX_DURATION:g} s limit of one walk")


class _Reader:
  """Typed access to a TOML table that names the file and key on every error."""

  def __init__(self, table: dict, where: str):
    self.table, self.where = table, where

  def _fail(self, key, what):
    raise ConfigError(f"{self.where}: {key}: {what}")

  def sub(self, key: str) -> "_Reader":
    value = self.table.get(key)
    if not isinstance(value, dict):
      self._fail(f"[{key}]", "missing table" if value is None else "must be a table")
    return _Reader(value, f"{self.where} [{key}]")

  def has(self, key: str) -> bool:
    return key in self.table

  def only(self, *known: str) -> "_Reader":
    """Refuse a key this table does not have: a misspelt optional key would otherwise fall
    back to its default without a word."""
    for key in self.table:
      if key not in known:
        near = difflib.get_close_matches(key, known, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else f" (known: {', '.join(known)})"
        self._fail(key, f"unknown key{hint}")
    return self

  def number(self, key: str, *, positive=False, nonneg=False, default=None) -> float:
    value = self.table.get(key, default)
    if value is None:
      self._fail(key, "missing field")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
      self._fail(key, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
      self._fail(key, f"must be finite, got {value}")
    if positive and value <= 0:
      self._fail(key, f"must be > 0, got {value}")
    if nonneg and value < 0:
      self._fail(key, f"must be >= 0, got {value}")
    return value

  def boolean(self, key: str, default=None) -> bool:
    value = self.table.get(key, default)
    if not isinstance(value, bool):
      self._fail(key, "missing field" if value is None else f"must be true or false, got {value!r}")
    return value

  def string(self, key: str) -> str:
    value = self.table.get(key)
    if not isinstance(value, str) or not value:
      self._fail(key, "missing field" if value is None else f"must be a string, got {value!r}")
    return value

  def numbers(self, key: str, length: int | None = None) -> tuple[float, ...]:
    value = self.table.get(key)
    if not isinstance(value, list) or not value:
      self._fail(key, "missing field" if value is None else "must be a list of numbers")
    if length is not None and len(value) != length:
      self._fail(key, f"must have {length} numbers, got {len(value)}")
    out = []
    for v in value:
      if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        self._fail(key, f"must hold finite numbers, got {v!r}")
      out.append(float(v))
    return tuple(out)

  def interval(self, key: str) -> tuple[float, float]:
    lo, hi = self.numbers(key, 2)
    if not lo < hi:
      self._fail(key, f"lower bound {lo} must be below upper bound {hi}")
    return lo, hi

  def per_joint(self, key: str, joints, *, positive=False, nonneg=False) -> dict:
    sub = self.sub(key)
    return {j: sub.number(j, positive=positive, nonneg=nonneg) for j in joints}


ACTUATOR_KINDS = ("sea", "dc", "torque")


@dataclasses.dataclass(frozen=True)
class Torques:
  """How every torque reaches a joint (issue 20; docs/MODELLING.md "Torques").

  soft_limits "actuator": the musculoskeletal model's soft limits join the controller's
    torque reference, so they pass the joint's torque limit and actuator like any command;
    "joint": they act on the joint directly, outside every actuator (GH10's ligaments).
  push_only_stops: a hardware stop's spring-damper only pushes out of the stop (its damper
    never pulls the joint in); False: the plain spring-damper.
  stops: the controller.toml section of the stops' stiffness and damping.
  bemf_compensation: None: robot.toml [actuators] bemf_compensation; else this.
  legacy_ratings: the torque limits of robot.toml [legacy.torque_limit] where it has them.
  legacy_replay: replay the gaits found before issue 20 bit for bit: their controller (the
    trunk leans as the IMU sees it, robot.toml trunk_lean ignored; the trailing leg's HFL
    gains the thesis's S_MAX, trailing_hfl ignored) and their step as XLA compiled it (the
    reference layout; no count of steps at the torque limit).
  """
  name: str
  soft_limits: str
  push_only_stops: bool
  stops: str
  bemf_compensation: bool | None
  legacy_ratings: bool
  legacy_replay: bool = False


# "honest": what the robot's hardware could do (the default).  "legacy": the physics the
# shipped gaits were found under before issue 20, bit for bit; used only where a params
# file records it.  "soft_on_joint": honest, but with the soft limits on the joint, to
# compare.
TORQUES = {
    "honest": Torques("honest", "actuator", True, "stops", None, False),
    "legacy": Torques("legacy", "joint", False, "limits", True, True, legacy_replay=True),
    "soft_on_joint": Torques("soft_on_joint", "joint", True, "stops", None, False),
}
DEFAULT_TORQUES = "honest"


def torques_variant(name: str | None) -> Torques:
  """The named torque variant (None: the default)."""
  key = DEFAULT_TORQUES if name is None else name
  if key not in TORQUES:
    raise ConfigError(f"unknown torques variant {name!r} (one of {', '.join(TORQUES)})")
  return TORQUES[key]


@dataclasses.dataclass(frozen=True)
class ActuatorType:
  """One actuator type of the thesis's Appendix B (joint-side figures).

  kind "sea": a DC motor behind a series spring (Tables B.2, B.3, eqs. 3.8-3.10);
  "dc": a geared DC motor driving the joint directly (Table B.1, eq. 3.7);
  "torque": an ideal torque source (a robot whose motors are not described).
  """
  kind: str
  k_over_R: float = 0.0     # voltage-to-torque ratio [Nm/V]
  bemf: float = 0.0         # k^2/R [Nm s/rad]
  J_m: float = 0.0          # SEA motor inertia [kg m^2]
  K_s: float = 0.0          # SEA spring stiffness [Nm/rad]
  D_s: float = 0.0          # SEA spring damping [Nm s/rad]
  voltage: float | None = None       # supply voltage [V] (saturates the command), None: none
  torque_limit: float | None = None  # joint torque limit [Nm], None: the scaled default


@dataclasses.dataclass(frozen=True)
class RobotConfig:
  """Everything robot-specific, as read from robot.toml (the segment figures are in the
  figures file, the generated MJCF next to it; human-scale controller constants are in
  jaxwalk/data/controller.toml and reach a robot through dynamic scaling)."""
  name: str
  folder: pathlib.Path
  mjcf: pathlib.Path
  figures: pathlib.Path
  leg_length: float
  scaling_mass: float
  # which sagittal joints the model simulates, which body carries the IMU
  trunk_joint: bool
  arms: bool
  imu: str
  # theta of the reflexes (model.md §5, the trunk's lean): "imu", the IMU body's pitch; "com",
  # that plus the zero pose's angle of the line from the hips to the upper body's COM
  trunk_lean: str
  dt: float
  engine: str               # "planar" (default), "mjx" (physics.py), "pallas", "unroll" (sim/kernel.py)
  init_duration: float
  # gait state machine (model.md §5)
  stance_threshold: float
  min_stance: float
  min_swing: float
  max_ankle_for_stance: float
  scale_durations: bool
  # fitness (model.md §11)
  d_min: float
  reference_duration: float
  speed_sigma: float
  v_margin: float
  swing_knee_flexion: float   # [rad] fitness factor target (fitness.knee_factor), 0: off
  x_ref_end_bounds: tuple[float, float]
  # contact (model.md §9)
  k_z: float
  d_z: float
  k_xy: float
  d_xy: float
  mu: float
  stiction_speed: float
  points_x: tuple[float, ...]
  points_y: tuple[float, ...]
  sole_z: float
  # standing pose, actuators, hardware figures
  init_pose: dict
  actuator_types: dict
  actuator_of_joint: dict
  bemf_compensation: bool
  legacy_torque_limit: dict  # joint kind -> [Nm], robot.toml [legacy.torque_limit]
  armature: dict            # joint kind -> kg m^2 (robot data or the scaled default)
  overrides: dict           # "section.name" -> value replacing a controller.toml entry
  # model.md §5's double-support boost of the trailing leg's HFL; None: S_MAX (the thesis)
  trailing_hfl: float | None = None


def resolve_robot_dir(robot: str | pathlib.Path) -> pathlib.Path:
  """A robot name under robots/ or the path of a robot folder."""
  text = str(robot)
  path = pathlib.Path(text)
  candidates = [path] if (path.is_absolute() or "/" in text or text.startswith(".")) else [
      ROBOTS_DIR / text, path]
  for c in candidates:
    if (c / "robot.toml").is_file():
      return c.resolve()
  known = sorted(p.name for p in ROBOTS_DIR.iterdir() if (p / "robot.toml").is_file()) \
      if ROBOTS_DIR.is_dir() else []
  raise ConfigError(f"unknown robot {text!r}: no robot.toml there "
                    f"(robots under {ROBOTS_DIR}: {', '.join(known) or 'none'})")


def _load_toml(path: pathlib.Path) -> dict:
  try:
    return tomllib.loads(path.read_text())
  except tomllib.TOMLDecodeError as e:
    raise ConfigError(f"{path}: not valid TOML ({e})") from None
  except OSError as e:
    raise ConfigError(f"{path}: cannot read ({e.strerror})") from None


# planar and mjx compute the rigid-body terms (physics.py); pallas and unroll are the planar
# physics stepped by a GPU kernel or an unrolled scan (sim/kernel.py).
PHYSICS_ENGINES = ("planar", "mjx")
ENGINES = PHYSICS_ENGINES + ("pallas", "unroll")
POSE_JOINTS = ("hip", "knee", "trunk", "shoulder", "elbow")
# robot.toml's tables; [thesis] holds the thesis's results for docs/results.md (analysis/results.py).
ROBOT_TABLES = ("robot", "model", "sim", "gait", "fitness", "contact", "init_pose", "actuators",
                "open_parameters", "armature", "overrides", "legacy", "thesis")
# [thesis]: the figures as printed (text), and the CoT target issue 21 holds the gait to.
THESIS_TEXT = ("speed", "cost_of_transport", "stride_length", "stride_period")
THESIS_KEYS = THESIS_TEXT + ("cot_target",)
# robot.toml's per-joint-kind tables ([actuators.joints], [armature], [legacy.torque_limit]).
JOINT_KINDS = LEG_JOINTS + ("trunk",) + ARM_JOINTS


def _engine(sim: _Reader) -> str:
  # JAXWALK_ENGINE picks the engine for every robot of a process (a GPU run, a benchmark).
  value = os.environ.get("JAXWALK_ENGINE") or sim.table.get("engine", "planar")
  if value not in ENGINES:
    sim._fail("engine", f"must be one of {', '.join(ENGINES)}, got {value!r}")
  return value


ACTUATOR_KEYS = {"torque": ("kind", "torque_limit"),
                 "dc": ("kind", "torque_limit", "k_over_R", "bemf", "voltage")}
ACTUATOR_KEYS["sea"] = ACTUATOR_KEYS["dc"] + ("J_m", "K_s", "D_s")


def _actuator_type(t: _Reader) -> ActuatorType:
  kind = t.string("kind")
  if kind not in ACTUATOR_KINDS:
    t._fail("kind", f"must be one of {', '.join(ACTUATOR_KINDS)}, got {kind!r}")
  t.only(*ACTUATOR_KEYS[kind])
  opt = lambda key: t.number(key, positive=True) if t.has(key) else None
  if kind == "torque":
    return ActuatorType(kind=kind, torque_limit=opt("torque_limit"))
  common = dict(kind=kind, k_over_R=t.number("k_over_R", positive=True),
                bemf=t.number("bemf", nonneg=True), voltage=opt("voltage"),
                torque_limit=opt("torque_limit"))
  if kind == "dc":
    return ActuatorType(**common)
  return ActuatorType(**common, J_m=t.number("J_m", positive=True), K_s=t.number("K_s", positive=True),
                      D_s=t.number("D_s", nonneg=True))


def load_robot_config(robot: str | pathlib.Path, *, require_mjcf: bool = True) -> RobotConfig:
  """robot.toml of a robot folder, checked; require_mjcf=False for the generator that writes it."""
  folder = resolve_robot_dir(robot)
  path = folder / "robot.toml"
  r = _Reader(_load_toml(path), str(path)).only(*ROBOT_TABLES)
  rob = r.sub("robot").only("name", "mjcf", "figures", "leg_length", "scaling_mass")
  model = r.sub("model").only("trunk_joint", "arms", "imu", "trunk_lean", "trailing_hfl")
  sim = r.sub("sim").only("dt", "init_duration", "engine")
  gait = r.sub("gait").only("stance_threshold", "min_stance", "min_swing", "max_ankle_for_stance",
                            "scale_durations")
  fit = r.sub("fitness").only("d_min", "reference_duration", "speed_sigma", "v_margin",
                              "swing_knee_flexion")
  contact = r.sub("contact").only("k_z", "d_z", "k_xy", "d_xy", "mu", "stiction_speed", "points_x",
                                  "points_y", "sole_z")
  pose = r.sub("init_pose").only(*POSE_JOINTS)
  act = r.sub("actuators").only("bemf_compensation", "types", "joints")
  r.sub("open_parameters").only("x_ref_end")
  if r.has("thesis"):
    r.sub("thesis").only(*THESIS_KEYS)
  mjcf = folder / rob.string("mjcf")
  if require_mjcf and not mjcf.is_file():
    raise ConfigError(f"{path} [robot]: mjcf: file {mjcf} does not exist "
                      f"(write it with: python -m jaxwalk.assembly.mjcf {folder})")
  figures = folder / rob.string("figures")
  if not require_mjcf and not figures.is_file():
    raise ConfigError(f"{path} [robot]: figures: file {figures} does not exist")
  dt = sim.number("dt", positive=True)
  if dt > 0.005:
    raise ConfigError(f"{path} [sim]: dt: {dt} s is too coarse for the contact model (at most 0.005)")
  trunk_joint, arms = model.boolean("trunk_joint"), model.boolean("arms")
  imu = model.string("imu")
  if imu not in ("pelvis", "torso") or (imu == "torso" and not trunk_joint):
    model._fail("imu", f"must be 'pelvis'{' or torso' if trunk_joint else ''}, got {imu!r}")
  trunk_lean = model.table.get("trunk_lean", "imu")
  if trunk_lean not in TRUNK_LEANS:
    model._fail("trunk_lean", f"must be one of {', '.join(TRUNK_LEANS)}, got {trunk_lean!r}")
  trailing_hfl = None
  if "trailing_hfl" in model.table:
    trailing_hfl = model.number("trailing_hfl", positive=True)
    if trailing_hfl > 1.0:
      model._fail("trailing_hfl", f"is a stimulation, at most S_MAX = 1, got {trailing_hfl:g}")

  types = {}
  tt = act.sub("types")
  for name in tt.table:
    types[name] = _actuator_type(tt.sub(name))
  needed = list(LEG_JOINTS) + (["trunk"] if trunk_joint else []) + (list(ARM_JOINTS) if arms else [])
  joint_types = {}
  jt = act.sub("joints").only(*JOINT_KINDS)
  for j in needed:
    name = jt.string(j)
    if name not in types:
      raise ConfigError(f"{path} [actuators.joints]: {j}: unknown actuator type {name!r} "
                        f"(defined: {', '.join(types) or 'none'})")
    joint_types[j] = name
  armature = {}
  if r.has("armature"):
    arm = r.sub("armature").only(*JOINT_KINDS)
    armature = {k: arm.number(k, nonneg=True) for k in arm.table}
  overrides = {}
  if r.has("overrides"):
    ov = r.sub("overrides")
    for section in ov.table:
      sub = ov.sub(section)
      for key in sub.table:
        overrides[f"{section}.{key}"] = sub.number(key)
  legacy_limit = {}
  if r.has("legacy") and r.sub("legacy").has("torque_limit"):
    tl = r.sub("legacy").only("torque_limit").sub("torque_limit").only(*JOINT_KINDS)
    legacy_limit = {k: tl.number(k, positive=True) for k in tl.table}
  init_pose = {k: pose.number(k) for k in POSE_JOINTS
               if k in ("hip", "knee") or (k == "trunk" and trunk_joint) or (k in ARM_JOINTS and arms)}

  return RobotConfig(
      name=rob.string("name"), folder=folder, mjcf=mjcf, figures=figures,
      leg_length=rob.number("leg_length", positive=True),
      scaling_mass=rob.number("scaling_mass", positive=True),
      trunk_joint=trunk_joint, arms=arms, imu=imu, trunk_lean=trunk_lean,
      dt=dt, engine=_engine(sim), init_duration=sim.number("init_duration", positive=True),
      stance_threshold=gait.number("stance_threshold", positive=True),
      min_stance=gait.number("min_stance", nonneg=True),
      min_swing=gait.number("min_swing", nonneg=True),
      max_ankle_for_stance=gait.number("max_ankle_for_stance"),
      scale_durations=gait.boolean("scale_durations"),
      d_min=fit.number("d_min", positive=True),
      reference_duration=fit.number("reference_duration", positive=True),
      speed_sigma=fit.number("speed_sigma", positive=True),
      v_margin=fit.number("v_margin", positive=True),
      swing_knee_flexion=fit.number("swing_knee_flexion", nonneg=True, default=0.0),
      x_ref_end_bounds=r.sub("open_parameters").interval("x_ref_end"),
      k_z=contact.number("k_z", positive=True), d_z=contact.number("d_z", nonneg=True),
      k_xy=contact.number("k_xy", positive=True), d_xy=contact.number("d_xy", nonneg=True),
      mu=contact.number("mu", positive=True),
      stiction_speed=contact.number("stiction_speed", positive=True),
      points_x=contact.numbers("points_x"), points_y=contact.numbers("points_y"),
      sole_z=contact.number("sole_z"),
      init_pose=init_pose, actuator_types=types, actuator_of_joint=joint_types,
      bemf_compensation=act.boolean("bemf_compensation"),
      legacy_torque_limit=legacy_limit, armature=armature, overrides=overrides,
      trailing_hfl=trailing_hfl)


CONTROLLER_KINDS = ("dimensionless", "angle", "time", "frequency", "speed", "torque", "rot_stiffness",
                    "rot_damping", "torque_per_length", "torque_per_speed", "inertia", "length")


def load_controller_table(path: pathlib.Path = PACKAGE_DATA / "controller.toml") -> dict:
  """{"section.name": (human value, kind)} of jaxwalk/data/controller.toml."""
  raw = _load_toml(path)
  out = {}
  for section, entries in raw.items():
    for key, entry in entries.items():
      if (not isinstance(entry, list) or len(entry) != 2 or isinstance(entry[0], bool)
          or not isinstance(entry[0], (int, float)) or entry[1] not in CONTROLLER_KINDS):
        raise ConfigError(f"{path}: {section}.{key}: expected [value, kind] with kind one of "
                          f"{', '.join(CONTROLLER_KINDS)}")
      out[f"{section}.{key}"] = (float(entry[0]), entry[1])
  return out


@dataclasses.dataclass(frozen=True)
class MuscleSpec:
  """One human muscle of jaxwalk/data/human.toml (model.md §4 table, §7)."""
  name: str
  F_max: float
  v_max: float            # [l_opt/s], positive as tabulated
  l_opt: float            # [m]
  l_slack: float          # [m]
  mass: float             # [kg]
  lam: float              # fraction of slow-twitch fibres
  joints: tuple           # ((joint, s, r0 [m], phi_max [rad] or None, phi_ref [rad], rho), ...)


@dataclasses.dataclass(frozen=True)
class HumanModel:
  leg_length: float
  mass: float
  tau_activation: float
  delay_long: float
  delay_medium: float
  delay_short: float
  s_min: float
  s_max: float
  k_phi: float
  scale_time: bool
  soft_limits: dict     # joint kind -> (lower, upper) [rad], MuJoCo angles
  w: float
  c: float
  N: float
  K: float
  eps_ref: float
  muscles: dict


def load_human_model(path: pathlib.Path = PACKAGE_DATA / "human.toml") -> HumanModel:
  r = _Reader(_load_toml(path), str(path))
  body, neural, hill = r.sub("body"), r.sub("neural"), r.sub("hill")
  muscles = {}
  mt = r.sub("muscles")
  for name in mt.table:
    m = mt.sub(name)
    joints = []
    for entry in m.table.get("joints", []):
      joint, s, r0, phi_max, phi_ref, rho = entry
      joints.append((joint, int(s), r0 / 100.0,
                     None if phi_max == "none" else math.radians(phi_max),
                     math.radians(phi_ref), float(rho)))
    muscles[name] = MuscleSpec(
        name=name, F_max=m.number("F_max", positive=True), v_max=m.number("v_max", positive=True),
        l_opt=m.number("l_opt", positive=True) / 100.0,
        l_slack=m.number("l_slack", positive=True) / 100.0,
        mass=m.number("mass", positive=True), lam=m.number("lambda", nonneg=True),
        joints=tuple(joints))
  return HumanModel(
      leg_length=body.number("leg_length", positive=True), mass=body.number("mass", positive=True),
      tau_activation=neural.number("tau_activation", positive=True),
      delay_long=neural.number("delay_long", nonneg=True),
      delay_medium=neural.number("delay_medium", nonneg=True),
      delay_short=neural.number("delay_short", nonneg=True),
      s_min=neural.number("s_min", positive=True), s_max=neural.number("s_max", positive=True),
      k_phi=neural.number("k_phi", nonneg=True), scale_time=neural.boolean("scale_time"),
      soft_limits={k: r.sub("soft_limits").interval(k) for k in ("hip", "knee", "ankle", "shoulder", "elbow")},
      w=hill.number("w", positive=True), c=hill.number("c"), N=hill.number("N", positive=True),
      K=hill.number("K", positive=True), eps_ref=hill.number("eps_ref", positive=True),
      muscles=muscles)
