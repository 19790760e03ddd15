"""A robot, loaded once: its config, MJCF, scaled muscles, gains and every index the step needs.

`load_robot("coman")` reads robots/coman/robot.toml and its MJCF (written by jaxwalk.assembly.mjcf
from the folder's figures), scales the human muscles and the human-scale controller
constants of jaxwalk/data/controller.toml to the robot (scaling.py, docs/model.md §2), designs
the low-level SEA controllers (actuator.py), places the robot on the ground in its
standing pose and resolves joint, body and site names to index arrays.  The code holds no
robot's name or number: which sagittal joints exist (a trunk joint, arms), the actuator of
every joint and every figure come from the robot folder.  Everything here is static:
jitted code only indexes into it.
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
import types

import jax.numpy as jnp
import mujoco
import numpy as np

from jaxwalk.model import actuator
from jaxwalk.model import geometry
from jaxwalk.model import initiation
from jaxwalk.sim import physics
from jaxwalk.assembly import scaling
from jaxwalk.assembly.config import (ARM_JOINTS, LEG_ACTUATORS, ConfigError, HumanModel, RobotConfig, Torques,
                            load_controller_table, load_human_model, load_robot_config,
                            torques_variant)
from jaxwalk.model.contact import ContactParams
from jaxwalk.model.fall import FallParams
from jaxwalk.model.gait_state import GaitParams
from jaxwalk.model.muscle import HillConstants, MuscleParams
from jaxwalk.assembly.params import ParamSpace, space
from jaxwalk.model.reflex import ReflexConstants

GRAVITY = 9.81
ROOT_JOINTS = ("root_x", "root_z", "root_pitch")
_NO_VOLTAGE = 1e9   # an actuator without a supply voltage never saturates


def actuated_joints(cfg: RobotConfig) -> tuple:
  """Actuated joints in the order of every per-actuator array: the legs, the trunk if the
  model has one, then each arm's shoulder and elbow if it has arms."""
  arms = tuple(f"{j}_{s}" for s in "LR" for j in ARM_JOINTS) if cfg.arms else ()
  return LEG_ACTUATORS + (("trunk",) if cfg.trunk_joint else ()) + arms


def muscle_joints(cfg: RobotConfig) -> tuple:
  """Joints the muscles span, in the order of the geometry tables."""
  return LEG_ACTUATORS + (tuple(f"{j}_{s}" for s in "LR" for j in ARM_JOINTS) if cfg.arms else ())


def muscle_names(cfg: RobotConfig) -> tuple:
  """7 leg muscles of L, of R, then (with arms) 4 arm muscles of L, of R."""
  legs = tuple(f"{m}_{s}" for s in "LR" for m in geometry.LEG_MUSCLES)
  return legs + (tuple(f"{m}_{s}" for s in "LR" for m in geometry.ARM_MUSCLES) if cfg.arms else ())


class UpperBody(dict):
  """Scaled trunk and arm constants (controller.toml [trunk], [arms])."""
  __getattr__ = dict.__getitem__


@dataclasses.dataclass(frozen=True, eq=False)
class Robot:
  cfg: RobotConfig
  human: HumanModel
  ratios: scaling.Ratios
  gains: types.MappingProxyType   # "section.name" -> robot-scale controller constant
  mj_model: mujoco.MjModel
  physics: physics.PhysicsModel
  space: ParamSpace
  qpos0: np.ndarray           # standing pose on the ground
  dof: dict                   # joint name -> dof (= qpos) index
  actuators: tuple            # actuated joint names (actuated_joints)
  act_dof: np.ndarray         # (A,) dofs of the actuators
  dof_actuator: np.ndarray    # (nv,) index into actuators of each dof, -1 if unactuated
  act_kinds: tuple            # (A,) "sea", "dc" or "torque"
  sea_index: np.ndarray       # actuators driven by SEAs, in actuator order
  dc_index: np.ndarray
  torque_index: np.ndarray
  torque_limit: np.ndarray    # (A,) [Nm], the joint's rating: it clips the torque reference
  speed_limit: np.ndarray     # (A,) [rad/s] the motor's no-load speed at its supply voltage (inf: none)
  copper_coef: np.ndarray     # (A,) 1/(k^2/R) [W/Nm^2]: copper loss = coef T_m^2 (0: ideal source)
  muscle_names: tuple
  muscle_dof: np.ndarray      # (J,) dofs of the muscle joints
  muscle_act: np.ndarray      # (J,) actuator index of each muscle joint
  agonist_pairs: np.ndarray   # (2, 3, 2) geometry pair of each leg joint's initiation agonists
  imu_dofs: tuple             # ((dof, sign), ...): the IMU body's pitch = sum sign * q
  lean_offset: float          # [rad] the COM line's lean at the zero pose (trunk_lean "com"), else 0;
                              # added to that pitch where lean_waist is empty (walker.trunk_lean)
  lean_waist: tuple           # trunk_lean "com" with a trunk joint: (dof, sign, base, arm) of
                              # upper_body.com_line_lean, the lean as the waist bends; else ()
  muscles: MuscleParams       # (M,) scaled, in muscle_names order
  geometry: geometry.Geometry
  hill: HillConstants
  sea: actuator.SeaParams     # (n_sea,)
  dc: actuator.DcParams       # (n_dc,)
  limits: np.ndarray          # (A, 2) the hardware's joint ranges (mechanical stops beyond)
  limit_stiffness: float
  limit_damping: float
  push_only_stops: bool       # the stops only push (config.Torques)
  soft_limits: np.ndarray     # (J, 2) the musculoskeletal model's ranges of the muscle joints
  soft_stiffness: float
  soft_damping: float
  soft_on_joint: bool         # the soft limits act on the joint (else through the actuator)
  torques: Torques            # the torque variant these fields were built for
  upper: UpperBody
  gait: GaitParams
  reflex: ReflexConstants
  contact: ContactParams
  fall: FallParams
  init: initiation.InitiationParams
  delays: np.ndarray          # (n_signals,) steps, see walker.sensor_delays
  delay_length: int
  tau_activation: float       # [s], scaled
  perturbation_speed: float   # [m/s] sd of a search rollout's initial push
  cot_sigma: float
  mass: float                 # [kg], from the MJCF
  weight: float               # [N]
  dt: float
  actuator_fitness: bool = True   # the fitness's actuator factor is on (fitness.actuator_factor):
                                  # off in the legacy torques, and for runs started before it

  @property
  def name(self) -> str:
    return self.cfg.name

  @property
  def has_trunk(self) -> bool:
    return self.cfg.trunk_joint

  @property
  def has_arms(self) -> bool:
    return self.cfg.arms

  def steps(self, seconds: float) -> int:
    return int(round(seconds / self.dt))


def _standing_pose(m: mujoco.MjModel, cfg: RobotConfig, dof: dict, foot_bodies) -> np.ndarray:
  """qpos of the standing pose: robot.toml's joint angles, each ankle chosen so its foot
  is level, the soles on the ground at the static penetration of double stance."""
  q = np.zeros(m.nq)
  for side in "LR":
    for joint, value in cfg.init_pose.items():
      name = joint if joint == "trunk" else f"{joint}_{side}"
      q[dof[name]] = value
  d = mujoco.MjData(m)
  for side, foot in zip("LR", foot_bodies):
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    angle = np.arctan2(d.xmat[foot][2], d.xmat[foot][0])   # rotation about y (xmat[0, 2], [0, 0])
    j = m.joint(f"ankle_{side}").id
    q[dof[f"ankle_{side}"]] = -angle / np.sign(m.jnt_axis[j][1])
  d.qpos[:] = q
  mujoco.mj_kinematics(m, d)
  sites = [i for i in range(m.nsite) if m.site(i).name.startswith("contact_")]
  lowest = min(d.site_xpos[i][2] for i in sites)
  sink = m.body_subtreemass[1] * GRAVITY / (cfg.k_z * len(sites))
  q[dof["root_z"]] -= lowest + sink
  return q


def _check_model(m: mujoco.MjModel, path: pathlib.Path, cfg: RobotConfig, acts: tuple):
  names = [m.joint(i).name for i in range(m.njnt)]
  needed = list(ROOT_JOINTS) + list(acts)
  missing = [n for n in needed if n not in names]
  if missing:
    raise ConfigError(f"{path}: missing joints {', '.join(missing)} (robot.toml [model] asks for "
                      f"trunk_joint = {str(cfg.trunk_joint).lower()}, arms = {str(cfg.arms).lower()}; "
                      f"regenerate it with python -m jaxwalk.assembly.mjcf {cfg.folder})")
  extra = [n for n in names if n not in needed]
  if extra:
    raise ConfigError(f"{path}: unexpected joints {', '.join(extra)} (the model is planar; "
                      f"robot.toml [model] asks for none of them)")
  for body in ("pelvis", "foot_L", "foot_R") + (("torso",) if cfg.trunk_joint else ()):
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body) < 0:
      raise ConfigError(f"{path}: no body named {body!r}")
  for i in range(m.njnt):
    if int(m.jnt_type[i]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
      raise ConfigError(f"{path}: joint {m.joint(i).name} must be a hinge or slide")
  n_sites = sum(m.site(i).name.startswith("contact_") for i in range(m.nsite))
  if n_sites != 2 * len(cfg.points_x) * len(cfg.points_y):
    raise ConfigError(f"{path}: has {n_sites} contact sites, robot.toml's mesh needs "
                      f"{2 * len(cfg.points_x) * len(cfg.points_y)} (regenerate the MJCF)")
  if not abs(m.opt.timestep - cfg.dt) < 1e-12:
    raise ConfigError(f"{path}: timestep {m.opt.timestep} differs from robot.toml dt {cfg.dt}")


def _kind_of(joint: str) -> str:
  return joint.split("_")[0]


def _actuators(cfg: RobotConfig, acts: tuple, gains: dict, r: scaling.Ratios, tq: Torques):
  """Per actuator its type; SEA and DC parameter arrays; the torque limits, no-load speeds
  and copper-loss coefficients."""
  f32 = lambda a: jnp.asarray(np.asarray(a, np.float64), jnp.float32)
  kinds, limit, sea, dc = [], [], {k: [] for k in actuator.SeaParams._fields}, \
      {k: [] for k in actuator.DcParams._fields}
  speed, copper = [], []
  compensate = cfg.bemf_compensation if tq.bemf_compensation is None else tq.bemf_compensation
  comp = 1.0 if compensate else 0.0
  for name in acts:
    kind = _kind_of(name)
    t = cfg.actuator_types[cfg.actuator_of_joint[kind]]
    kinds.append(t.kind)
    if tq.legacy_ratings and kind in cfg.legacy_torque_limit:
      limit.append(cfg.legacy_torque_limit[kind])
    else:
      limit.append(t.torque_limit if t.torque_limit is not None else gains[f"torque_limit.{kind}"])
    v_max = t.voltage if t.voltage is not None else _NO_VOLTAGE
    ideal = t.kind == "torque" or t.bemf <= 0.0
    speed.append(np.inf if ideal or t.voltage is None
                 else actuator.no_load_speed(t.k_over_R, t.bemf, t.voltage))
    copper.append(0.0 if ideal else 1.0 / t.bemf)
    if t.kind == "sea":
      band = gains["actuators." + ("arm" if kind in ARM_JOINTS else kind if kind == "trunk" else "leg")
                   + "_bandwidth"]
      kp, kd = actuator.design_gains(t.J_m, t.k_over_R, t.K_s, t.D_s, band,
                                     gains["actuators.damping_ratio"])
      for k, v in (("J_m", t.J_m), ("k_over_R", t.k_over_R), ("bemf", t.bemf), ("K_s", t.K_s),
                   ("D_s", t.D_s), ("kp", kp), ("kd", kd), ("compensate", comp), ("v_max", v_max)):
        sea[k].append(v)
    elif t.kind == "dc":
      for k, v in (("k_over_R", t.k_over_R), ("bemf", t.bemf), ("compensate", comp), ("v_max", v_max)):
        dc[k].append(v)
  index = lambda k: np.array([i for i, kk in enumerate(kinds) if kk == k], np.int32)
  return (tuple(kinds), index("sea"), index("dc"), index("torque"), np.array(limit),
          np.array(speed), np.array(copper, np.float32), actuator.SeaParams(**{k: f32(v) for k, v in sea.items()}),
          actuator.DcParams(**{k: f32(v) for k, v in dc.items()}))


def upper_body_com_line(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
  """(base, arm), the sagittal (x, z) vectors of upper_body.com_line_lean at the model's zero
  pose (pelvis level): the COM of everything but the legs sits at base + arm from the hip
  axes' midpoint, and arm is the share of it that turns with the trunk joint (the mass above
  the waist times its COM's offset from the joint's axis, over the upper body's mass; zero
  on a robot without a trunk joint)."""
  d = mujoco.MjData(m)
  mujoco.mj_kinematics(m, d)
  mujoco.mj_comPos(m, d)
  sub = lambda b: (float(m.body_subtreemass[b]), m.body_subtreemass[b] * d.subtree_com[b])
  mass, moment = sub(m.body("pelvis").id)
  for side in "LR":
    mt, mo = sub(m.body(f"thigh_{side}").id)
    mass, moment = mass - mt, moment - mo
  hips = 0.5 * (d.xanchor[m.joint("hip_L").id] + d.xanchor[m.joint("hip_R").id])
  com = moment / max(mass, 1e-9) - hips
  arm = np.zeros(3)
  if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "trunk") >= 0:
    waist = m.joint("trunk")
    mt, mo = sub(int(waist.bodyid[0]))
    arm = (mo - mt * d.xanchor[waist.id]) / max(mass, 1e-9)
  return com[[0, 2]] - arm[[0, 2]], arm[[0, 2]]


def upper_body_lean(m: mujoco.MjModel) -> float:
  """The angle from vertical (forward positive) of the line from the hip axes' midpoint to the
  COM of everything but the legs, at the model's zero pose.  GH10's trunk carries its COM on its
  axis, so its lean is this line's; a robot whose upper-body COM sits off the pelvis's vertical
  (WALK-MAN: 69 mm ahead of the hips, 0.137 rad) leans by this much at a level pelvis."""
  base, arm = upper_body_com_line(m)
  (x, z) = base + arm
  return float(np.arctan2(x, z))


def _trailing_hfl(cfg, human, tq) -> float:
  """What the trailing leg's HFL gains in double support (model.md §5): robot.toml [model]
  trailing_hfl, else the thesis's S_MAX (also where the legacy variant replays its gaits, found with it)."""
  if cfg.trailing_hfl is None or tq.legacy_replay:
    return float(human.s_max)
  return float(cfg.trailing_hfl)


def _lean_waist(pm: physics.PhysicsModel, m: mujoco.MjModel, dof: dict) -> tuple:
  """(dof, sign, base, arm): the trunk joint's dof, the sign that makes its angle a forward
  pitch of the torso (the torso's pitch is the pelvis's plus sign q), and the COM line's
  vectors (upper_body_com_line)."""
  torso = _imu_dofs(pm, m, int(m.joint("trunk").bodyid[0]))
  (d, sign), = [(d, s) for d, s in torso if d == dof["trunk"]]
  base, arm = upper_body_com_line(m)
  return d, float(sign), tuple(float(v) for v in base), tuple(float(v) for v in arm)


def _imu_dofs(pm: physics.PhysicsModel, m: mujoco.MjModel, body: int) -> tuple:
  """The hinge dofs whose angles sum to the body's pitch, with their signs."""
  out, b = [], body
  while b > 0:
    for d in pm.planar.bodies[b].dofs:
      if pm.planar.dofs[d].hinge:
        out.append((d, pm.planar.dofs[d].sign))
    b = int(m.body_parentid[b])
  return tuple(reversed(out))


@functools.lru_cache(maxsize=None)
def _load(folder: str, torques: str) -> Robot:
  tq = torques_variant(torques)
  cfg = load_robot_config(folder)
  human = load_human_model()
  try:
    m = mujoco.MjModel.from_xml_path(str(cfg.mjcf))
  except ValueError as e:
    raise ConfigError(f"{cfg.mjcf}: MuJoCo cannot load it ({str(e).splitlines()[0]})") from None
  acts = actuated_joints(cfg)
  _check_model(m, cfg.mjcf, cfg, acts)
  dof = {m.joint(i).name: int(m.jnt_dofadr[i]) for i in range(m.njnt)}
  feet = [m.body(f"foot_{side}").id for side in "LR"]
  mass = float(m.body_subtreemass[1])
  r = scaling.ratios(cfg.leg_length, cfg.scaling_mass, human)
  tscale = r.time if human.scale_time else 1.0
  try:
    gains = scaling.controller_gains(load_controller_table(), r, cfg.overrides)
  except ValueError as e:
    raise ConfigError(f"{cfg.folder / 'robot.toml'} [overrides]: {e}") from None
  qpos0 = _standing_pose(m, cfg, dof, feet)

  # Muscles in muscle_names order, scaled (model.md §2).
  names = muscle_names(cfg)
  joints = muscle_joints(cfg)
  scaled = {k: scaling.scale_muscle(v, r) for k, v in human.muscles.items()}
  kinds = [n.rsplit("_", 1)[0] for n in names]
  f32 = lambda a: jnp.asarray(np.asarray(a, np.float64), jnp.float32)
  muscles = MuscleParams(
      F_max=f32([scaled[k].F_max for k in kinds]),
      v_max=f32([-scaled[k].v_max * scaled[k].l_opt for k in kinds]),
      l_opt=f32([scaled[k].l_opt for k in kinds]),
      l_slack=f32([scaled[k].l_slack for k in kinds]),
      mass=f32([scaled[k].mass for k in kinds]),
      lam=f32([scaled[k].lam for k in kinds]))
  geo = geometry.build(scaled, names, joints)

  act_kinds, sea_i, dc_i, torque_i, torque_limit, speed_limit, copper, sea, dc = \
      _actuators(cfg, acts, gains, r, tq)
  act_dof = np.array([dof[n] for n in acts])
  dof_actuator = np.full(m.nv, -1, np.int32)
  dof_actuator[act_dof] = np.arange(len(acts))
  # The hardware's ranges, as the generator wrote them from the robot's figures.
  limits = np.array([m.jnt_range[m.joint(n).id] for n in acts], np.float64)
  unlimited = ~m.jnt_limited[[m.joint(n).id for n in acts]].astype(bool)
  limits[unlimited] = (-np.pi, np.pi)

  soles = np.array([[(x, y, cfg.sole_z) for x in cfg.points_x for y in cfg.points_y] for _ in feet])
  pm = physics.physics_model(cfg.mjcf, m, feet, soles, m.body("pelvis").id, physics_engine(cfg.engine))
  imu_body = m.body("torso" if cfg.imu == "torso" else "pelvis").id
  com_lean = cfg.trunk_lean == "com" and not tq.legacy_replay

  dscale = r.time if cfg.scale_durations else 1.0
  gait = GaitParams(threshold=cfg.stance_threshold,
                    min_stance_steps=int(round(cfg.min_stance * dscale / cfg.dt)),
                    min_swing_steps=int(round(cfg.min_swing * dscale / cfg.dt)),
                    max_ankle=cfg.max_ankle_for_stance)
  weight = mass * GRAVITY
  from jaxwalk.sim import walker  # the sensor layout lives with the step that fills it
  delays = walker.sensor_delays(human, tscale, cfg.dt)
  g = gains
  pose = np.array([qpos0[[dof[f"hip_{s}"], dof[f"knee_{s}"], dof[f"ankle_{s}"]]] for s in "LR"])
  init = initiation.InitiationParams(
      pose=f32(pose), kp=f32([g["initiation.hip_kp"], g["initiation.knee_kp"]]),
      kd=f32([g["initiation.hip_kd"], g["initiation.knee_kd"]]),
      com_kp=g["initiation.com_kp"], com_kd=g["initiation.com_kd"], weight=weight,
      heel=-min(cfg.points_x), toe=max(cfg.points_x), support=g["initiation.support"],
      ramp=g["initiation.ramp"], duration=cfg.init_duration, blend=g["initiation.blend"])
  agonists = np.zeros((2, 3, 2), np.int32)   # pair of each initiation agonist (0 if none)
  n_leg = len(geometry.LEG_MUSCLES)
  for side in range(2):
    for j, pair in enumerate(initiation._AGONISTS):
      for a, idx in enumerate(pair):
        if idx >= 0:
          agonists[side, j, a] = geo.pair(side * n_leg + idx, side * 3 + j)
  upper = UpperBody(trunk_kp=g["trunk.kp"], trunk_kd=g["trunk.kd"], trunk_ref=g["trunk.ref"],
                    arm_kp=g["arms.kp"], lookahead=g["arms.lookahead"], arm_baseline=g["arms.baseline"],
                    shoulder_gain=g["arms.shoulder_gain"], elbow_ref=g["arms.elbow_ref"])
  return Robot(
      cfg=cfg, human=human, ratios=r, gains=types.MappingProxyType(dict(gains)), mj_model=m,
      physics=pm, space=space(cfg), qpos0=qpos0, dof=dof, actuators=acts, act_dof=act_dof,
      dof_actuator=dof_actuator, act_kinds=act_kinds, sea_index=sea_i, dc_index=dc_i,
      torque_index=torque_i, torque_limit=torque_limit, speed_limit=speed_limit,
      copper_coef=copper, muscle_names=names,
      muscle_dof=np.array([dof[n] for n in joints]),
      muscle_act=np.array([acts.index(n) for n in joints]), agonist_pairs=agonists,
      imu_dofs=_imu_dofs(pm, m, imu_body),
      lean_offset=upper_body_lean(m) if com_lean else 0.0,
      lean_waist=_lean_waist(pm, m, dof) if com_lean and cfg.trunk_joint else (),
      muscles=muscles, geometry=geo,
      hill=HillConstants(w=human.w, c=human.c, N=human.N, K=human.K, eps_ref=human.eps_ref),
      sea=sea, dc=dc, limits=limits, limit_stiffness=g[f"{tq.stops}.stiffness"],
      limit_damping=g[f"{tq.stops}.damping"], push_only_stops=tq.push_only_stops,
      soft_limits=np.array([human.soft_limits[_kind_of(j)] for j in joints], np.float64),
      soft_stiffness=g["soft_limits.stiffness"], soft_damping=g["soft_limits.damping"],
      soft_on_joint=tq.soft_limits == "joint", torques=tq, actuator_fitness=not tq.legacy_replay,
      upper=upper, gait=gait,
      reflex=ReflexConstants(s_min=human.s_min, s_max=human.s_max, k_phi=human.k_phi, weight=weight,
                             trailing_hfl=_trailing_hfl(cfg, human, tq)),
      contact=ContactParams(cfg.k_z, cfg.d_z, cfg.k_xy, cfg.d_xy, cfg.mu, cfg.stiction_speed),
      fall=FallParams(min_hip_height=g["fall.min_hip_height"] * cfg.leg_length,
                      max_pitch=g["fall.max_pitch"], max_speed=100.0),
      init=init, delays=delays, delay_length=int(delays.max()) + 1,
      tau_activation=human.tau_activation * tscale, perturbation_speed=g["search.perturbation_speed"],
      cot_sigma=g["fitness.cot_sigma"], mass=mass, weight=weight, dt=cfg.dt)


def physics_engine(engine: str) -> str:
  """The rigid-body engine behind a rollout engine: pallas and unroll step the planar one."""
  return "planar" if engine in ("pallas", "unroll") else engine


def with_engine(robot: Robot, engine: str) -> Robot:
  """The same robot stepped by another engine (a benchmark puts several side by side)."""
  from jaxwalk.assembly.config import ENGINES
  if engine not in ENGINES:
    raise ValueError(f"unknown engine {engine!r} (one of {', '.join(ENGINES)})")
  if physics_engine(engine) != robot.physics.engine:
    raise ValueError(f"engine {engine!r} needs the {physics_engine(engine)} physics, the robot "
                     f"was built with {robot.physics.engine}")
  return dataclasses.replace(robot, cfg=dataclasses.replace(robot.cfg, engine=engine))


def load_robot(robot: str | pathlib.Path, torques: str | None = None) -> Robot:
  """The robot named under robots/ or at a folder path, under the torque variant `torques`
  (config.TORQUES; None: the default) -- cached: loaded once per folder and variant."""
  from jaxwalk.assembly.config import resolve_robot_dir
  return _load(str(resolve_robot_dir(robot)), torques_variant(torques).name)
