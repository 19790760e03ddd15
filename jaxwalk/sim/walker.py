"""The whole walking system as one state pytree and one pure step.

One step, in order (PROTOTYPE-NOTES.md: the contact must see this step's kinematics):
 1. physics.observe: kinematics, sole points, contact forces, foot loads
 2. muscle outputs at the current state; the sensor sample goes into the delay line
 3. gait state machine from the loads (gait_state.py)
 4. stimulations: leg reflexes from delayed sensors (reflex.py), arm P control
    (upper_body.py); muscles advance (muscle.py)
 5. torque references: muscle torques on the legs (faded in after initiation.py's
    impedance phase), trunk PD, arm muscle torques
 6. SEA low-level control (actuator.py) gives the joint torques, plus the hardware stops
 7. physics.integrate, metabolic energy (energy.py), falling (fall.py), the joint log
    (joint_log.py)
A fallen particle's state is frozen, so it stays finite and its metrics stay put.

The step counter k is an argument, not part of the state: every walk of a batch takes the
same steps, so under vmap it stays one scalar, and the time, the gait phase clocks and the
delay line's ring offset are shared rather than gathered per walk.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk.model import actuator
from jaxwalk.model import contact
from jaxwalk.model import delay
from jaxwalk.model import energy
from jaxwalk.model import fall
from jaxwalk.model import gait_state
from jaxwalk.model import geometry
from jaxwalk.model import initiation
from jaxwalk.model import joint_log
from jaxwalk.model import muscle
from jaxwalk.sim import physics
from jaxwalk.sim import planar
from jaxwalk.model import reflex
from jaxwalk.model import upper_body
from jaxwalk.model.geometry import LEG_MUSCLES

# Sensor sample layout: per leg (L then R) 7 forces F/F_max, 7 lengths l_ce/l_opt, knee
# angle, knee rate, foot load; then pelvis pitch and pitch rate.
_PER_LEG = 2 * len(LEG_MUSCLES) + 3
N_SIGNALS = 2 * _PER_LEG + 2
# Delay class of each leg muscle (model.md §5): long SOL, TA, GAS; medium VAS; short HAM, GLU, HFL.
_MUSCLE_DELAY = {"SOL": "long", "TA": "long", "GAS": "long", "VAS": "medium",
                 "HAM": "short", "GLU": "short", "HFL": "short"}
RECENTER = 1.0   # [m] shift the world back by whole metres to keep float32 x small


def sensor_delays(human, time_scale: float, dt: float) -> np.ndarray:
  """Delay in steps of every signal of the sensor sample."""
  secs = {"long": human.delay_long, "medium": human.delay_medium, "short": human.delay_short}
  steps = {k: max(1, int(round(v * time_scale / dt))) for k, v in secs.items()}
  leg = [steps[_MUSCLE_DELAY[m]] for m in LEG_MUSCLES] * 2 + [steps["medium"]] * 2 + [steps["short"]]
  return np.array(leg * 2 + [steps["short"]] * 2, np.int32)


class WalkerState(NamedTuple):
  qpos: jax.Array
  qvel: jax.Array
  sea: actuator.SeaState
  muscle: muscle.MuscleState
  contact: contact.ContactState
  gait: gait_state.GaitState
  delay: jax.Array         # (length, N_SIGNALS) ring buffer of sensor samples
  x_shift: jax.Array       # int32 whole metres the world was shifted back
  alive: jax.Array         # bool: not fallen, not diverged, not past the end
  fell: jax.Array          # bool
  diverged: jax.Array      # bool
  steps_alive: jax.Array   # int32
  energy: jax.Array        # metabolic energy after initiation [J]
  x_start: jax.Array       # COM x at t = 0 (absolute) [m]
  x_init_end: jax.Array    # COM x at the end of initiation [m]
  x_last: jax.Array        # COM x at the last alive step [m]
  joints: joint_log.JointLog  # what every joint went through while walking
  swing_flex: jax.Array    # (2,) largest knee flexion of each leg's current swing [rad]
  swing_flex_sum: jax.Array  # sum over finished swings (after initiation) of their largest flexion
  swing_count: jax.Array   # int32 swings finished after initiation


class StepInfo(NamedTuple):
  """What one step exposes for recording (all for the state before the step)."""
  time: jax.Array
  qpos: jax.Array           # (nq,), x absolute
  qvel: jax.Array
  torque: jax.Array         # (A,) joint torques delivered by the actuators [Nm]
  torque_ref: jax.Array     # (A,) references sent to the low-level controllers
  limit_torque: jax.Array   # (A,) hardware-stop torques [Nm]
  soft_torque: jax.Array    # (A,) soft-limit torques (0 on joints without one) [Nm]
  electrical_power: jax.Array  # [W] drawn by all actuators (joint_log.py)
  foot_force: jax.Array     # (2, 2) per foot (Fx, Fz) [N]
  stim: jax.Array           # (M,)
  act: jax.Array            # (M,)
  muscle_force: jax.Array   # (M,)
  metabolic_power: jax.Array  # [W], all muscles
  muscle_power: jax.Array   # (M,) [W] per muscle (where the metabolic energy goes)
  stance: jax.Array         # (2,) bool
  com: jax.Array            # (3,) absolute x


def _muscle_lengths(robot, qpos):
  phi = geometry.muscle_angles(robot.geometry, qpos[robot.muscle_dof])
  return phi, geometry.mtu_lengths(robot.geometry, phi, robot.muscles.l_opt, robot.muscles.l_slack)


def init(robot, params, qvel0=None) -> WalkerState:
  """Standing still on the ground, muscles at rest at S_MIN, springs carrying nothing."""
  qpos = jnp.asarray(robot.qpos0, jnp.float32)
  qvel = jnp.zeros_like(qpos) if qvel0 is None else qvel0
  cstate = contact.init(robot.physics.sole_points.shape[:2])
  obs, _ = physics.observe(robot.physics, qpos, qvel, cstate, contact.flat_ground_height, robot.contact)
  _, l_mtu = _muscle_lengths(robot, qpos)
  mstate = muscle.init(l_mtu, robot.reflex.s_min, robot.muscles, robot.hill)
  q_sea = qpos[robot.act_dof[robot.sea_index]]
  sea = actuator.sea_init(q_sea, jnp.zeros_like(q_sea), robot.sea)
  sample = _sensor_sample(robot, qpos, qvel, mstate, l_mtu, obs.foot_load)
  x0 = obs.com[0]
  n_act = len(robot.actuators)
  return WalkerState(
      qpos=qpos, qvel=qvel, sea=sea, muscle=mstate, contact=cstate, gait=gait_state.init(0),
      delay=delay.init(sample, robot.delay_length), x_shift=jnp.int32(0),
      alive=jnp.bool_(True), fell=jnp.bool_(False), diverged=jnp.bool_(False),
      steps_alive=jnp.int32(0), energy=jnp.float32(0.0), x_start=x0, x_init_end=x0, x_last=x0,
      joints=joint_log.init(n_act),
      swing_flex=jnp.zeros((2,), jnp.float32), swing_flex_sum=jnp.float32(0.0),
      swing_count=jnp.int32(0))


def initial_states(robot, params, push, walking=None) -> WalkerState:
  """Batched initial states; push (B,) is each walk's initial forward pelvis speed.

  walking: (B,) bool, the walks that walk at all (default every one).  The others have ended
  before their first step (not alive, not fallen, 0 steps), so a batch's early stop and the
  "lanes" layout's compaction drop them: a sweep's stopped instances (optimizer.generation)."""
  def one(p, v):
    qvel = jnp.zeros((robot.mj_model.nv,), jnp.float32).at[robot.dof["root_x"]].set(v)
    return init(robot, p, qvel)
  states = jax.vmap(one)(params, push)
  return states if walking is None else states._replace(alive=states.alive & walking)


def trunk_lean(robot, qpos, qvel):
  """(theta, dtheta): the trunk's lean of the reflexes (model.md §5.1), forward positive, and
  its rate.  The pitch of the body that carries the IMU, plus the robot's lean_offset, or,
  with the COM line on a robot with a trunk joint (robot.toml [model] trunk_lean = "com"),
  plus that line's angle as the waist bends: a pelvis-only theta had the stance hip balance
  the light pelvis under a stiff waist rather than the whole upper body, and both shook at
  12 Hz (docs/MODELLING.md "Reflexes and upper body")."""
  theta = sum(sign * qpos[d] for d, sign in robot.imu_dofs)
  dtheta = sum(sign * qvel[d] for d, sign in robot.imu_dofs)
  if not robot.lean_waist:
    return theta + robot.lean_offset, dtheta
  d, sign, base, arm = robot.lean_waist
  lean, slope = upper_body.com_line_lean(sign * qpos[d], base, arm)
  return theta + lean, dtheta + slope * sign * qvel[d]


def _sensor_sample(robot, qpos, qvel, mstate, l_mtu, load, out=None):
  if out is None:
    out = muscle.output(mstate, l_mtu, robot.muscles, robot.hill)
  n = len(LEG_MUSCLES)
  f_norm = out.force / robot.muscles.F_max
  l_norm = mstate.l_ce / robot.muscles.l_opt
  knees = np.array([robot.dof["knee_L"], robot.dof["knee_R"]])
  legs = []
  for side in range(2):
    sl = slice(side * n, (side + 1) * n)
    legs += [f_norm[sl], l_norm[sl],
             jnp.stack([jnp.pi - qpos[knees[side]], -qvel[knees[side]], load[side]])]
  theta, dtheta = trunk_lean(robot, qpos, qvel)
  return jnp.concatenate(legs + [jnp.stack([theta, dtheta])])


def _overshoot(q, ranges):
  """How far each joint is beyond its range (negative below it), 0 inside."""
  return jnp.maximum(q - ranges[:, 1], 0.0) + jnp.minimum(q - ranges[:, 0], 0.0)


def _spring_limit(q, qd, ranges, stiffness, damping, push_only: bool = False):
  """tau = -k (q - q_lim) - d qdot beyond a range, 0 inside (model.md §4).

  push_only: a stop pushes, it never pulls: tau is clipped to the side that drives the
  joint back into its range (a damper would otherwise pull a joint that leaves the stop).
  """
  over = _overshoot(q, ranges)
  tau = -stiffness * over - damping * qd
  if push_only:
    tau = jnp.where(over > 0.0, jnp.minimum(tau, 0.0), jnp.maximum(tau, 0.0))
  return jnp.where(over != 0.0, tau, 0.0)


def _actuate(robot, sea_state, torque_ref, q_act, qd_act):
  """Each joint's delivered torque from its reference, through its own actuator kind.

  Returns (next SEA state, actuator.MotorOut of (A,) arrays).  The kinds are split by
  static index sets and put back in actuator order; an ideal torque source delivers its
  reference at the joint's speed and never saturates.
  """
  parts, order = [], []
  if robot.sea_index.size:
    i = robot.sea_index
    sea_state, out = actuator.sea_advance(sea_state, torque_ref[i], q_act[i], qd_act[i], robot.sea,
                                          robot.dt)
    parts.append(out)
    order += list(i)
  if robot.dc_index.size:
    i = robot.dc_index
    parts.append(actuator.dc_out(torque_ref[i], qd_act[i], robot.dc))
    order += list(i)
  if robot.torque_index.size:
    i = robot.torque_index
    parts.append(actuator.MotorOut(torque=torque_ref[i], motor_torque=torque_ref[i],
                                   motor_speed=qd_act[i], saturated=jnp.zeros(i.shape, bool)))
    order += list(i)
  perm = None if order == list(range(len(order))) else np.argsort(order)
  cat = lambda *a: jnp.concatenate(a) if perm is None else jnp.concatenate(a)[perm]
  return sea_state, jax.tree_util.tree_map(cat, *parts)


def _muscle_outputs(robot, mstate, l_mtu, zero):
  """muscle.output, fenced (planar.fence) where the fences' offset is shared (zero given):
  the sensors, the torques, the next muscle state and the energy each read these, and XLA
  recomputed the whole Hill model in every one of them."""
  out = muscle.output(mstate, l_mtu, robot.muscles, robot.hill)
  return planar.fence(out, zero, zero is not None and "muscles" in planar.fences())


def _total(x):
  """Sum of a short vector by explicit adds: one fused loop over the batch, where XLA CPU
  makes jnp.sum a reduction of its own that recomputes its whole producer chain."""
  return physics._sum([x[i] for i in range(x.shape[0])])


def _split_leg(sample):
  n = len(LEG_MUSCLES)
  return sample[:n], sample[n:2 * n], sample[2 * n], sample[2 * n + 1], sample[2 * n + 2]


def step(robot, params: reflex.ReflexParams, s: WalkerState, ground: contact.Ground, k,
         n_steps: int, shared_fences: bool = True):
  """Advance one step; k is the index of this step (int32, shared by the batch).

  shared_fences: the physics' fences take their offset from k, one for the batch (False:
  one per walk, the reference layout).  Returns (next state, StepInfo).
  """
  dt = robot.dt
  pm = robot.physics
  k = jnp.asarray(k, jnp.int32)
  zero = (k < 0).astype(jnp.int32) if shared_fences else None   # planar.fence's offset
  shift = s.x_shift.astype(jnp.float32) * RECENTER
  ground_fn = lambda x: contact.ground_height(x + shift, ground)
  obs, cstate = physics.observe(pm, s.qpos, s.qvel, s.contact, ground_fn, robot.contact, zero)
  t = k.astype(jnp.float32) * dt

  # Muscles at the current state, sensors into the delay line.
  phi, l_mtu = _muscle_lengths(robot, s.qpos)
  out = _muscle_outputs(robot, s.muscle, l_mtu, zero)
  sample = _sensor_sample(robot, s.qpos, s.qvel, s.muscle, l_mtu, obs.foot_load, out)
  # Written first, then read: every delay is >= 1 step, so the reads never see this step's
  # slot, and with the old buffer's only reader the write, XLA updates the line in place
  # (read first, it copied the whole buffer twice per step: a fifth of the step on the CPU).
  # The reference layout keeps the old order (the same values, but another program, which
  # rounds differently elsewhere).
  if shared_fences:
    line = delay.push(s.delay, sample, k, robot.delays)
    delayed = delay.read(line, robot.delays, k)
  else:
    delayed = delay.read(s.delay, robot.delays, k)
    line = delay.push(s.delay, sample, k, robot.delays)

  # Gait state from this step's loads and ankle angles.
  ankles = s.qpos[np.array([robot.dof["ankle_L"], robot.dof["ankle_R"]])]
  gait = gait_state.step(robot.gait, s.gait, obs.foot_load, ankles, k)
  trailing = gait_state.trailing_double_support(gait)

  # Initiation torques (impedance) for the legs.
  q = s.qpos
  leg_dofs = robot.act_dof[:6]
  q_leg = q[leg_dofs].reshape(2, 3)
  qd_leg = s.qvel[leg_dofs].reshape(2, 3)
  ankle_x = 0.5 * (obs.foot_origin[0, 0] + obs.foot_origin[1, 0])
  legs_init = initiation.leg_torques(q_leg, qd_leg, obs.com[0] - ankle_x, obs.com_vel[0], t,
                                     params.x_ref_end, robot.init)

  # Leg stimulations: reflexes on delayed sensors; during initiation an inverse muscle
  # model makes the muscles carry the impedance torques instead.
  theta, dtheta = delayed[-2], delayed[-1]
  lever = geometry.pair_lever_arms(robot.geometry, phi)
  f_l = muscle.force_length(s.muscle.l_ce, robot.muscles.l_opt, robot.hill)
  initiating = t < robot.init.duration
  n = len(LEG_MUSCLES)
  stims = []
  for side in range(2):
    f, l, phi_k, dphi_k, load = _split_leg(delayed[side * _PER_LEG:(side + 1) * _PER_LEG])
    sens = reflex.LegSensors(force=f, length=l, phi_k=phi_k, dphi_k=dphi_k, theta=theta,
                             dtheta=dtheta, load=load)
    reflexes = reflex.leg_stimulations(params, sens, robot.reflex, gait.stance[side], trailing[side])
    sl, jl = slice(side * n, (side + 1) * n), slice(side * 3, side * 3 + 3)
    inverse = initiation.inverse_stimulations(
        legs_init[side], lever[robot.agonist_pairs[side]], f_l[sl], robot.muscles.F_max[sl],
        robot.geometry.angle_sign[jl], robot.reflex.s_min, robot.reflex.s_max)
    stims.append(jnp.where(initiating, inverse, reflexes))
  # Arms: P control of the shoulder (against the hips) and the elbow.
  ub = robot.upper
  if robot.has_arms:
    sh_l, sh_r = upper_body.shoulder_references(q[robot.dof["hip_L"]], q[robot.dof["hip_R"]],
                                                ub.shoulder_gain)
    for side, sh_ref in (("L", sh_l), ("R", sh_r)):
      arm = np.array([robot.dof[f"shoulder_{side}"], robot.dof[f"elbow_{side}"]])
      q_arm = q[arm] + ub.lookahead * s.qvel[arm]   # predicted angle: damps the P loop
      ref = jnp.stack([sh_ref, jnp.float32(ub.elbow_ref)])
      stims.append(upper_body.arm_stimulations(q_arm, ref, ub.arm_kp, robot.reflex.s_min,
                                               robot.reflex.s_max, ub.arm_baseline))
  stim = jnp.concatenate(stims)
  mstate = muscle.advance(s.muscle, out, stim, robot.muscles, dt, robot.tau_activation,
                          robot.reflex.s_min, robot.reflex.s_max)

  # Torque references in the robot's actuator order: legs, trunk, arms.  The musculoskeletal
  # model's soft limits (model.md §4) join the references, so the actuator delivers them within
  # its ratings like any command; the torques variant "soft_on_joint"/"legacy" puts them on
  # the joint instead, like the ligaments they stand for (config.Torques).
  q_mus, qd_mus = q[robot.muscle_dof], s.qvel[robot.muscle_dof]
  t_soft = _spring_limit(q_mus, qd_mus, robot.soft_limits, robot.soft_stiffness, robot.soft_damping)
  tau_muscle = geometry.joint_torques(robot.geometry, lever, out.force)   # muscle-joint order
  legs_muscle = tau_muscle[:6].reshape(2, 3)
  w = initiation.reflex_weight(t, robot.init)
  legs = w * legs_muscle + (1.0 - w) * legs_init
  refs = [legs.reshape(6)]
  if robot.has_trunk:
    refs.append(upper_body.trunk_torque(q[robot.dof["trunk"]], s.qvel[robot.dof["trunk"]],
                                        ub.trunk_ref, ub.trunk_kp, ub.trunk_kd)[None])
  refs.append(tau_muscle[6:])
  demand = jnp.concatenate(refs)
  n_act = demand.shape[0]
  soft_act = jnp.zeros((n_act,), jnp.float32).at[robot.muscle_act].set(t_soft)
  if not robot.soft_on_joint:
    demand = demand + soft_act
  # The joint's torque limit saturates the command (the hardware's, or the scaled default).
  torque_ref = jnp.clip(demand, -robot.torque_limit, robot.torque_limit)

  # Actuators (SEA, DC motor or ideal, per joint) and passive limits.
  q_act, qd_act = q[robot.act_dof], s.qvel[robot.act_dof]
  sea, motor = _actuate(robot, s.sea, torque_ref, q_act, qd_act)
  t_load = motor.torque
  # The robot's mechanical stops, beyond the hardware's ranges, act on the joint directly.
  over = _overshoot(q_act, robot.limits)
  t_limit = _spring_limit(q_act, qd_act, robot.limits, robot.limit_stiffness, robot.limit_damping,
                          robot.push_only_stops)
  # Joint torques in dof order: the unactuated root dofs get none.
  t_act = t_load + t_limit
  t_passive = t_limit
  if robot.soft_on_joint:
    t_act = t_act.at[robot.muscle_act].add(t_soft)
    t_passive = t_limit + soft_act
  qfrc = jnp.where(robot.dof_actuator >= 0, t_act[np.maximum(robot.dof_actuator, 0)], 0.0)
  qpos, qvel = physics.integrate(pm, obs, s.qpos, s.qvel, qfrc, zero)

  # Energy (after initiation), falling, bookkeeping.
  muscle_power = energy.metabolic_rate(stim, s.muscle.act, s.muscle.l_ce / robot.muscles.l_opt,
                                       out.v_ce, out.f_ce, out.f_iso, robot.muscles.mass,
                                       robot.muscles.lam)
  total = _total if shared_fences else jnp.sum   # the reference layout keeps its sums
  power = total(muscle_power)
  com_x = obs.com[0] + shift
  fallen = fall.has_fallen(obs.pelvis[2], q[robot.dof["root_pitch"]], robot.fall)
  diverged = fall.has_diverged(qpos, qvel, robot.fall)
  alive = s.alive & ~fallen & ~diverged
  walking = t >= robot.init.duration
  # Electrical power per actuator, V I = R I^2 + T_m w_m (copper_coef = 1/(k^2/R), 0 for an
  # ideal source); a drive does not feed braking energy back (joint_log.py).
  p_elec = total(jnp.maximum(robot.copper_coef * motor.motor_torque ** 2
                             + motor.motor_torque * motor.motor_speed, 0.0))
  soft_over = jnp.zeros((n_act,), bool).at[robot.muscle_act].set(
      _overshoot(q_mus, robot.soft_limits) != 0.0)
  # The legacy variant does not count its steps at the torque limit: one more read of the
  # reference changes how XLA fuses the step, and its float32 rounding, so its walks would
  # no longer replay bit for bit.
  at_limit = (jnp.zeros((n_act,), bool) if robot.torques.legacy_replay
              else jnp.abs(torque_ref) >= robot.torque_limit)
  jstep = joint_log.JointStep(
      on_soft=soft_over, on_stop=over != 0.0, saturated=motor.saturated,
      at_limit=at_limit, soft_torque=soft_act, stop_torque=t_limit,
      passive_torque=t_passive, actuator_torque=t_load, speed=qd_act, power=p_elec)
  new_alive = alive & (k + 1 < n_steps)

  # Swing-knee flexion (a fitness option, fitness.py): the largest knee flexion of every
  # swing after initiation, summed when the swing ends at touchdown.
  knees = q[np.array([robot.dof["knee_L"], robot.dof["knee_R"]])]
  swinging = ~s.gait.stance
  landed = swinging & gait.stance
  peak = jnp.where(swinging, jnp.maximum(s.swing_flex, knees), 0.0)
  counted = landed & walking & alive

  # Re-centre by whole metres once the pelvis is a metre ahead.
  do_shift = qpos[0] > RECENTER
  qpos = qpos.at[0].add(jnp.where(do_shift, -RECENTER, 0.0))
  cstate = cstate._replace(anchor=cstate.anchor - jnp.where(do_shift, RECENTER, 0.0))

  new = WalkerState(
      qpos=qpos, qvel=qvel, sea=sea, muscle=mstate, contact=cstate, gait=gait, delay=line,
      x_shift=s.x_shift + do_shift.astype(jnp.int32), alive=new_alive,
      fell=s.fell | (s.alive & fallen), diverged=s.diverged | (s.alive & diverged),
      steps_alive=s.steps_alive + alive.astype(jnp.int32),
      energy=s.energy + jnp.where(alive & walking, power * dt, 0.0),
      x_start=s.x_start,
      x_init_end=jnp.where(k == robot.steps(robot.init.duration), com_x, s.x_init_end),
      x_last=jnp.where(alive, com_x, s.x_last),
      joints=joint_log.update(s.joints, jstep, alive & walking, dt),
      swing_flex=jnp.where(landed, 0.0, peak),
      swing_flex_sum=s.swing_flex_sum + jnp.sum(jnp.where(counted, peak, 0.0)),
      swing_count=s.swing_count + jnp.sum(counted.astype(jnp.int32)))
  # Freeze a particle that is no longer alive: keep its last state, finite and unchanged.
  # The delay line is left to run: nothing reads a frozen walk's sensors, and sparing the
  # select over the whole buffer is a large share of a step.
  frozen = jax.tree_util.tree_map(lambda a, b: jnp.where(s.alive, a, b),
                                  new._replace(delay=None), s._replace(delay=None))
  new = frozen._replace(delay=line)

  info = StepInfo(
      time=t, qpos=s.qpos.at[0].add(shift), qvel=s.qvel, torque=t_load, torque_ref=torque_ref,
      limit_torque=t_limit, soft_torque=soft_act, electrical_power=p_elec, foot_force=obs.wrench[:, :2], stim=stim, act=s.muscle.act, muscle_force=out.force,
      metabolic_power=power, muscle_power=muscle_power, stance=gait.stance, com=obs.com.at[0].add(shift))
  return new, info
