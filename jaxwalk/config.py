"""Robot configuration: reading and checking `robots/<name>/robot.toml`.

Every robot-specific number lives in that file (the segment figures live in the MJCF next
to it).  This module turns it into frozen dataclasses and refuses a file with a missing,
mistyped or out-of-range field with one line that names the field.  The human reference
model (`jaxwalk/data/human.toml`) is read here too.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib
from typing import Any

PACKAGE_DATA = pathlib.Path(__file__).parent / "data"
ROBOTS_DIR = pathlib.Path(__file__).resolve().parent.parent / "robots"

LEG_JOINTS = ("hip", "knee", "ankle")
ARM_JOINTS = ("shoulder", "elbow")
ACTUATED_JOINTS = LEG_JOINTS + ("trunk",) + ARM_JOINTS


class ConfigError(ValueError):
  """A robot folder, config file or parameter file that jaxwalk cannot use."""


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


@dataclasses.dataclass(frozen=True)
class SeaType:
  """One SEA type of Tables B.2/B.3 plus its low-level controller design target."""
  J_m: float          # motor inertia, joint side [kg m^2]
  k_over_R: float     # voltage-to-torque ratio [Nm/V]
  bemf: float         # k^2/R [Nm s/rad]
  K_s: float          # spring stiffness [Nm/rad]
  D_s: float          # spring damping [Nm s/rad]
  bandwidth_hz: float
  damping_ratio: float


@dataclasses.dataclass(frozen=True)
class RobotConfig:
  """Everything robot-specific, as read from robot.toml."""
  name: str
  folder: pathlib.Path
  mjcf: pathlib.Path
  leg_length: float
  scaling_mass: float
  dt: float
  engine: str               # rigid-body terms: "planar" (default) or "mjx" (physics.py)
  init_duration: float
  blend_duration: float
  perturbation_speed: float
  # gait state machine (MODEL §5)
  stance_threshold: float
  min_stance: float
  min_swing: float
  max_ankle_for_stance: float
  scale_durations: bool
  # fitness (MODEL §11)
  d_min: float
  reference_duration: float
  speed_sigma: float
  v_margin: float
  cot_sigma: float
  # falling
  fall_min_hip_height: float
  fall_max_pitch: float
  x_ref_end_bounds: tuple[float, float]
  # contact (MODEL §9)
  k_z: float
  d_z: float
  k_xy: float
  d_xy: float
  mu: float
  stiction_speed: float
  points_x: tuple[float, ...]
  points_y: tuple[float, ...]
  sole_z: float
  # poses and controllers
  init_pose: dict
  init_kp: dict
  init_kd: dict
  init_com_kp: float
  init_com_kd: float
  init_support: float
  init_ramp: float
  trunk_ref: float
  trunk_kp: float
  trunk_kd: float
  elbow_ref: float
  shoulder_gain: float
  arm_kp: float
  arm_kd: float
  limit_stiffness: float
  limit_damping: float
  joint_limits: dict
  actuator_kind: str
  bemf_compensation: bool
  actuator_types: dict
  actuator_of_joint: dict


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


ENGINES = ("planar", "mjx")


def _engine(sim: _Reader) -> str:
  value = sim.table.get("engine", "planar")
  if value not in ENGINES:
    sim._fail("engine", f"must be one of {', '.join(ENGINES)}, got {value!r}")
  return value


def load_robot_config(robot: str | pathlib.Path) -> RobotConfig:
  folder = resolve_robot_dir(robot)
  path = folder / "robot.toml"
  r = _Reader(_load_toml(path), str(path))
  rob, sim, gait, fit, fall = r.sub("robot"), r.sub("sim"), r.sub("gait"), r.sub("fitness"), r.sub("fall")
  contact, pose, init, ub, lim, act = (r.sub("contact"), r.sub("init_pose"), r.sub("initiation"),
                                       r.sub("upper_body"), r.sub("joint_limits"), r.sub("actuators"))
  mjcf = folder / rob.string("mjcf")
  if not mjcf.is_file():
    raise ConfigError(f"{path} [robot]: mjcf: file {mjcf} does not exist")
  dt = sim.number("dt", positive=True)
  if dt > 0.005:
    raise ConfigError(f"{path} [sim]: dt: {dt} s is too coarse for the contact model (at most 0.005)")

  types = {}
  tt = act.sub("types")
  for name in tt.table:
    t = tt.sub(name)
    types[name] = SeaType(
        J_m=t.number("J_m", positive=True), k_over_R=t.number("k_over_R", positive=True),
        bemf=t.number("bemf", nonneg=True), K_s=t.number("K_s", positive=True),
        D_s=t.number("D_s", nonneg=True), bandwidth_hz=t.number("bandwidth_hz", positive=True),
        damping_ratio=t.number("damping_ratio", positive=True))
  joint_types = {}
  jt = act.sub("joints")
  for j in ACTUATED_JOINTS:
    name = jt.string(j)
    if name not in types:
      raise ConfigError(f"{path} [actuators.joints]: {j}: unknown actuator type {name!r} "
                        f"(defined: {', '.join(types) or 'none'})")
    joint_types[j] = name
  kind = act.string("kind")
  if kind != "sea":
    raise ConfigError(f"{path} [actuators]: kind: only 'sea' joints are wired into the rollout, got {kind!r}")

  limits = {j: lim.interval(j) for j in ACTUATED_JOINTS}
  x_ref = r.sub("open_parameters").interval("x_ref_end")
  points_x = contact.numbers("points_x")
  points_y = contact.numbers("points_y")

  return RobotConfig(
      name=rob.string("name"), folder=folder, mjcf=mjcf,
      leg_length=rob.number("leg_length", positive=True),
      scaling_mass=rob.number("scaling_mass", positive=True),
      dt=dt, engine=_engine(sim), init_duration=sim.number("init_duration", positive=True),
      blend_duration=sim.number("blend_duration", positive=True),
      perturbation_speed=sim.number("perturbation_speed", nonneg=True),
      stance_threshold=gait.number("stance_threshold", positive=True),
      min_stance=gait.number("min_stance", nonneg=True),
      min_swing=gait.number("min_swing", nonneg=True),
      max_ankle_for_stance=gait.number("max_ankle_for_stance"),
      scale_durations=gait.boolean("scale_durations"),
      d_min=fit.number("d_min", positive=True),
      reference_duration=fit.number("reference_duration", positive=True),
      speed_sigma=fit.number("speed_sigma", positive=True),
      v_margin=fit.number("v_margin", positive=True),
      cot_sigma=fit.number("cot_sigma", positive=True),
      fall_min_hip_height=fall.number("min_hip_height", positive=True),
      fall_max_pitch=fall.number("max_pitch", positive=True),
      x_ref_end_bounds=x_ref,
      k_z=contact.number("k_z", positive=True), d_z=contact.number("d_z", nonneg=True),
      k_xy=contact.number("k_xy", positive=True), d_xy=contact.number("d_xy", nonneg=True),
      mu=contact.number("mu", positive=True),
      stiction_speed=contact.number("stiction_speed", positive=True),
      points_x=points_x, points_y=points_y, sole_z=contact.number("sole_z"),
      init_pose={k: pose.number(k) for k in ("hip", "knee", "trunk", "shoulder", "elbow")},
      init_kp=init.per_joint("kp", ("hip", "knee"), positive=True),
      init_kd=init.per_joint("kd", ("hip", "knee"), nonneg=True),
      init_com_kp=init.number("com_kp", nonneg=True),
      init_com_kd=init.number("com_kd", nonneg=True),
      init_support=init.number("support", positive=True),
      init_ramp=init.number("ramp", positive=True),
      trunk_ref=ub.number("trunk_ref"), trunk_kp=ub.number("trunk_kp", positive=True),
      trunk_kd=ub.number("trunk_kd", nonneg=True), elbow_ref=ub.number("elbow_ref"),
      shoulder_gain=ub.number("shoulder_gain"), arm_kp=ub.number("arm_kp", nonneg=True),
      arm_kd=ub.number("arm_kd", nonneg=True),
      limit_stiffness=lim.number("stiffness", nonneg=True),
      limit_damping=lim.number("damping", nonneg=True),
      joint_limits=limits, actuator_kind=kind,
      bemf_compensation=act.boolean("bemf_compensation"),
      actuator_types=types, actuator_of_joint=joint_types)


@dataclasses.dataclass(frozen=True)
class MuscleSpec:
  """One human muscle of jaxwalk/data/human.toml (MODEL §4 table, §7)."""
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
      w=hill.number("w", positive=True), c=hill.number("c"), N=hill.number("N", positive=True),
      K=hill.number("K", positive=True), eps_ref=hill.number("eps_ref", positive=True),
      muscles=muscles)


def as_dict(obj: Any) -> Any:
  """A JSON-friendly copy of a config dataclass (paths as strings)."""
  if dataclasses.is_dataclass(obj):
    return {f.name: as_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
  if isinstance(obj, dict):
    return {k: as_dict(v) for k, v in obj.items()}
  if isinstance(obj, (list, tuple)):
    return [as_dict(v) for v in obj]
  if isinstance(obj, pathlib.Path):
    return str(obj)
  return obj
