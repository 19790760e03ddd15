"""A robot, loaded once: its config, MJCF, scaled muscles and every index the step needs.

`load_robot("coman")` reads robots/coman/robot.toml and coman.xml, scales the human
muscles (scaling.py), designs the SEA controller gains (actuator.py), places the robot on
the ground in its standing pose and resolves joint and site names to index arrays.
Everything here is static: jitted code only indexes into it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from jaxwalk import actuator, geometry, initiation, physics, scaling
from jaxwalk.config import (ACTUATED_JOINTS, ConfigError, HumanModel, RobotConfig,
                            load_human_model, load_robot_config)
from jaxwalk.contact import ContactParams
from jaxwalk.fall import FallParams
from jaxwalk.gait_state import GaitParams
from jaxwalk.muscle import HillConstants, MuscleParams
from jaxwalk.params import ParamSpace, space
from jaxwalk.reflex import ReflexConstants

GRAVITY = 9.81
# Actuated joints in the order of every per-actuator array.
ACTUATORS = ("hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R", "trunk",
             "shoulder_L", "elbow_L", "shoulder_R", "elbow_R")
ROOT_JOINTS = ("root_x", "root_z", "root_pitch")


@dataclasses.dataclass(frozen=True, eq=False)
class Robot:
  cfg: RobotConfig
  human: HumanModel
  ratios: scaling.Ratios
  mj_model: mujoco.MjModel
  physics: physics.PhysicsModel
  space: ParamSpace
  qpos0: np.ndarray           # standing pose on the ground
  dof: dict                   # joint name -> dof (= qpos) index
  act_dof: np.ndarray         # (11,) dofs of ACTUATORS
  dof_actuator: np.ndarray    # (nv,) index into ACTUATORS of each dof, -1 if unactuated
  agonist_pairs: np.ndarray   # (2, 3, 2) geometry pair of each leg joint's initiation agonists
  muscle_dof: np.ndarray      # (10,) dofs of geometry.MUSCLE_JOINTS
  muscles: MuscleParams       # (22,) scaled, in geometry.MUSCLES order
  geometry: geometry.Geometry
  hill: HillConstants
  sea: actuator.SeaParams     # (11,)
  limits: np.ndarray          # (11, 2) soft joint limits
  gait: GaitParams
  reflex: ReflexConstants
  contact: ContactParams
  fall: FallParams
  init: initiation.InitiationParams
  delays: np.ndarray          # (n_signals,) steps, see walker.sensor_delays
  delay_length: int
  tau_activation: float       # [s], scaled
  mass: float                 # [kg], from the MJCF
  weight: float               # [N]
  dt: float

  @property
  def name(self) -> str:
    return self.cfg.name

  def steps(self, seconds: float) -> int:
    return int(round(seconds / self.dt))


def _standing_pose(m: mujoco.MjModel, cfg: RobotConfig, dof: dict) -> np.ndarray:
  """qpos of the standing pose with the soles on the ground."""
  pose = cfg.init_pose
  hip, knee = pose["hip"], pose["knee"]
  q = np.zeros(m.nq)
  for side in "LR":
    q[dof[f"hip_{side}"]] = hip
    q[dof[f"knee_{side}"]] = knee
    q[dof[f"ankle_{side}"]] = -(hip + knee)   # sole flat with the pelvis upright
    q[dof[f"shoulder_{side}"]] = pose["shoulder"]
    q[dof[f"elbow_{side}"]] = pose["elbow"]
  q[dof["trunk"]] = pose["trunk"]
  d = mujoco.MjData(m)
  d.qpos[:] = q
  mujoco.mj_forward(m, d)
  sites = [i for i in range(m.nsite) if m.site(i).name.startswith("contact_")]
  lowest = min(d.site_xpos[i][2] for i in sites)
  # Start at the static penetration of double stance so the first steps see no drop.
  sink = m.body_subtreemass[1] * GRAVITY / (cfg.k_z * len(sites))
  q[dof["root_z"]] = -lowest - sink
  d.qpos[:] = q
  mujoco.mj_forward(m, d)
  return q


def _check_model(m: mujoco.MjModel, path: pathlib.Path, cfg: RobotConfig):
  names = [m.joint(i).name for i in range(m.njnt)]
  needed = list(ROOT_JOINTS) + list(ACTUATORS)
  missing = [n for n in needed if n not in names]
  if missing:
    raise ConfigError(f"{path}: missing joints {', '.join(missing)}")
  extra = [n for n in names if n not in needed]
  if extra:
    raise ConfigError(f"{path}: unexpected joints {', '.join(extra)} (the model is planar)")
  for i in range(m.njnt):
    if int(m.jnt_type[i]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
      raise ConfigError(f"{path}: joint {m.joint(i).name} must be a hinge or slide")
  n_sites = sum(m.site(i).name.startswith("contact_") for i in range(m.nsite))
  if n_sites != 2 * len(cfg.points_x) * len(cfg.points_y):
    raise ConfigError(f"{path}: has {n_sites} contact sites, robot.toml's mesh needs "
                      f"{2 * len(cfg.points_x) * len(cfg.points_y)} (regenerate the MJCF)")
  if not abs(m.opt.timestep - cfg.dt) < 1e-12:
    raise ConfigError(f"{path}: timestep {m.opt.timestep} differs from robot.toml dt {cfg.dt}")


@functools.lru_cache(maxsize=None)
def _load(folder: str) -> Robot:
  cfg = load_robot_config(folder)
  human = load_human_model()
  try:
    m = mujoco.MjModel.from_xml_path(str(cfg.mjcf))
  except ValueError as e:
    raise ConfigError(f"{cfg.mjcf}: MuJoCo cannot load it ({str(e).splitlines()[0]})") from None
  _check_model(m, cfg.mjcf, cfg)
  dof = {m.joint(i).name: int(m.jnt_dofadr[i]) for i in range(m.njnt)}
  qpos0 = _standing_pose(m, cfg, dof)
  mass = float(m.body_subtreemass[1])
  r = scaling.ratios(cfg.leg_length, cfg.scaling_mass, human)
  tscale = r.time if human.scale_time else 1.0

  # Muscles in geometry.MUSCLES order, scaled (MODEL §2).
  scaled = {k: scaling.scale_muscle(v, r) for k, v in human.muscles.items()}
  kinds = [n.rsplit("_", 1)[0] for n in geometry.MUSCLES]
  f32 = lambda a: jnp.asarray(np.asarray(a, np.float64), jnp.float32)
  muscles = MuscleParams(
      F_max=f32([scaled[k].F_max for k in kinds]),
      v_max=f32([-scaled[k].v_max * scaled[k].l_opt for k in kinds]),
      l_opt=f32([scaled[k].l_opt for k in kinds]),
      l_slack=f32([scaled[k].l_slack for k in kinds]),
      mass=f32([scaled[k].mass for k in kinds]),
      lam=f32([scaled[k].lam for k in kinds]))

  # SEA per actuated joint, with designed controller gains (actuator.design_gains).
  cols = {k: [] for k in actuator.SeaParams._fields}
  for name in ACTUATORS:
    t = cfg.actuator_types[cfg.actuator_of_joint[name.split("_")[0]]]
    kp, kd = actuator.design_gains(t.J_m, t.k_over_R, t.bemf, t.K_s, t.D_s, t.bandwidth_hz,
                                   t.damping_ratio, cfg.bemf_compensation)
    for k, v in (("J_m", t.J_m), ("k_over_R", t.k_over_R), ("bemf", t.bemf), ("K_s", t.K_s),
                 ("D_s", t.D_s), ("kp", kp), ("kd", kd),
                 ("compensate", 1.0 if cfg.bemf_compensation else 0.0)):
      cols[k].append(v)
  sea = actuator.SeaParams(**{k: f32(v) for k, v in cols.items()})
  limits = np.array([cfg.joint_limits[n.split("_")[0]] for n in ACTUATORS])

  # Sole points of each foot in its body frame, as the MJCF's contact sites place them.
  feet = [m.body(f"foot_{side}").id for side in "LR"]
  soles = np.array([[(x, y, cfg.sole_z) for x in cfg.points_x for y in cfg.points_y]
                    for _ in feet])
  pm = physics.physics_model(cfg.mjcf, m, feet, soles, m.body("pelvis").id, cfg.engine)
  if abs(pm.dt - cfg.dt) > 1e-12:
    raise ConfigError(f"{cfg.mjcf}: timestep {pm.dt} differs from robot.toml dt {cfg.dt}")

  dscale = r.time if cfg.scale_durations else 1.0
  gait = GaitParams(threshold=cfg.stance_threshold,
                    min_stance_steps=int(round(cfg.min_stance * dscale / cfg.dt)),
                    min_swing_steps=int(round(cfg.min_swing * dscale / cfg.dt)),
                    max_ankle=cfg.max_ankle_for_stance)
  weight = mass * GRAVITY
  from jaxwalk import walker  # the sensor layout lives with the step that fills it
  delays = walker.sensor_delays(human, tscale, cfg.dt)
  init = initiation.InitiationParams(
      pose=f32([cfg.init_pose["hip"], cfg.init_pose["knee"],
                -(cfg.init_pose["hip"] + cfg.init_pose["knee"])]),
      kp=f32([cfg.init_kp["hip"], cfg.init_kp["knee"]]),
      kd=f32([cfg.init_kd["hip"], cfg.init_kd["knee"]]),
      com_kp=cfg.init_com_kp, com_kd=cfg.init_com_kd, weight=weight,
      heel=-min(cfg.points_x), toe=max(cfg.points_x), support=cfg.init_support,
      ramp=cfg.init_ramp, duration=cfg.init_duration, blend=cfg.blend_duration)
  act_dof = np.array([dof[n] for n in ACTUATORS])
  dof_actuator = np.full(m.nv, -1, np.int32)
  dof_actuator[act_dof] = np.arange(len(ACTUATORS))
  geo = geometry.build(scaled)
  agonists = np.zeros((2, 3, 2), np.int32)   # pair of each initiation agonist (0 if none)
  n_leg = len(geometry.LEG_MUSCLES)
  for side in range(2):
    for j, pair in enumerate(initiation._AGONISTS):
      for a, idx in enumerate(pair):
        if idx >= 0:
          agonists[side, j, a] = geo.pair(side * n_leg + idx, side * 3 + j)
  return Robot(
      cfg=cfg, human=human, ratios=r, mj_model=m, physics=pm, space=space(cfg), qpos0=qpos0,
      dof=dof, act_dof=act_dof, dof_actuator=dof_actuator, agonist_pairs=agonists,
      muscle_dof=np.array([dof[n] for n in geometry.MUSCLE_JOINTS]),
      muscles=muscles, geometry=geo,
      hill=HillConstants(w=human.w, c=human.c, N=human.N, K=human.K, eps_ref=human.eps_ref),
      sea=sea, limits=limits, gait=gait,
      reflex=ReflexConstants(s_min=human.s_min, s_max=human.s_max, k_phi=human.k_phi, weight=weight),
      contact=ContactParams(cfg.k_z, cfg.d_z, cfg.k_xy, cfg.d_xy, cfg.mu, cfg.stiction_speed),
      fall=FallParams(min_hip_height=cfg.fall_min_hip_height * cfg.leg_length,
                      max_pitch=cfg.fall_max_pitch, max_speed=100.0),
      init=init, delays=delays, delay_length=int(delays.max()) + 1,
      tau_activation=human.tau_activation * tscale, mass=mass, weight=weight, dt=cfg.dt)


def load_robot(robot: str | pathlib.Path) -> Robot:
  """The robot named under robots/ or at a folder path (cached: loaded once per folder)."""
  from jaxwalk.config import resolve_robot_dir
  return _load(str(resolve_robot_dir(robot)))
