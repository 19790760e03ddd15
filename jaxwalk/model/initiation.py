"""Walk initiation (docs/model.md section 7, thesis 4.2).

For the first `init_duration` seconds an impedance controller holds the hips and knees in
the standing pose while the ankles move the centre of mass (COM) forward until it stands
x_ref_end ahead of the ankles: the ankle torque is gravity compensation plus a PD law on
the COM offset, clamped to what the soles can carry without lifting heel or toe.  The
reflex controller runs from t = 0 so its muscles are warm, but its torques reach the legs
only from init_duration on, faded in over blend_duration.  The left leg counts as the
trailing leg of the first double support (gait_state.init), so its hip flexor fires first
and the left foot takes the first step.  (The thesis's inverse muscular model of its
ref. [10] is not reproduced; this is jaxwalk's documented choice.)
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp


class InitiationParams(NamedTuple):
  pose: jnp.ndarray      # (2, 3) each leg's standing hip, knee, ankle angles (soles flat)
  kp: jnp.ndarray        # (2,) hip, knee [Nm/rad]
  kd: jnp.ndarray        # (2,) [Nm s/rad]
  com_kp: float          # ankle torque per metre of COM offset error [Nm/m]
  com_kd: float          # per m/s of COM velocity [Nm s/m]
  weight: float          # M g [N]
  heel: float            # [m] sole's heel behind the ankle (positive)
  toe: float             # [m] sole's toe ahead of the ankle
  support: float         # fraction of the sole the centre of pressure may use
  ramp: float            # [s] to reach x_ref_end
  duration: float        # [s]
  blend: float           # [s]


def smoothstep(u):
  u = jnp.clip(u, 0.0, 1.0)
  return u * u * (3.0 - 2.0 * u)


def com_reference(t, x_ref_end, p: InitiationParams):
  return x_ref_end * smoothstep(t / p.ramp)


def ankle_torque(com_ahead, com_vel, t, x_ref_end, p: InitiationParams):
  """Total plantarflexion torque of both ankles [Nm] (positive pushes the COM back)."""
  gravity = p.weight * com_ahead
  tau = gravity + p.com_kp * (com_ahead - com_reference(t, x_ref_end, p)) + p.com_kd * com_vel
  return jnp.clip(tau, -p.support * p.heel * p.weight, p.support * p.toe * p.weight)


def leg_torques(q_leg, qdot_leg, com_ahead, com_vel, t, x_ref_end, p: InitiationParams):
  """(2, 3) hip, knee, ankle torques for both legs.

  q_leg, qdot_leg: (2, 3); com_ahead: COM x minus the mean ankle x [m]; com_vel: COM x
  velocity [m/s].
  """
  tau_hk = p.kp * (p.pose[:, :2] - q_leg[:, :2]) - p.kd * qdot_leg[:, :2]
  tau_a = 0.5 * ankle_torque(com_ahead, com_vel, t, x_ref_end, p)
  return jnp.concatenate([tau_hk, jnp.broadcast_to(tau_a, (2, 1))], axis=1)


def reflex_weight(t, p: InitiationParams):
  """Share of the muscle torques in the leg torques: 0 during initiation, then 1."""
  return jnp.clip((t - p.duration) / p.blend, 0.0, 1.0)


# Agonist per leg joint and torque direction for the inverse muscle model, as indices into
# geometry.LEG_MUSCLES: (muscle raising the GH angle, muscle lowering it); -1 = none.
# hip: GLU extends, HFL flexes; knee: VAS extends (no monoarticular flexor); ankle: TA
# dorsiflexes, SOL plantarflexes.
_AGONISTS = ((5, 6), (3, -1), (1, 0))


def inverse_stimulations(tau_leg, lever, f_l, F_max, angle_sign, s_min, s_max):
  """Stimulations (7,) making one leg's monoarticular muscles carry its joint torques.

  A static inverse muscle model: each joint's torque tau (MuJoCo sign) becomes a GH-sense
  torque, is assigned to the agonist for its direction, and that muscle gets
  S = |tau| / (r F_max f_l), as if isometric (f_v = 1).  The others rest at S_MIN.  Used
  only during initiation, so the muscles are already loaded when the reflexes take over.

  tau_leg (3,): hip, knee, ankle torques; lever (3, 2): lever arm of each joint's
  (raising, lowering) agonist of _AGONISTS over that joint (anything where there is none);
  f_l, F_max (7,) of LEG_MUSCLES; angle_sign (3,).
  """
  stim = [jnp.asarray(s_min, jnp.float32)] * 7
  tau_gh = angle_sign * tau_leg
  for j, pair in enumerate(_AGONISTS):
    for side, (idx, active) in enumerate(zip(pair, (tau_gh[j] > 0.0, tau_gh[j] < 0.0))):
      if idx < 0:
        continue
      r = jnp.maximum(jnp.abs(lever[j, side]), 1e-4)
      need = jnp.abs(tau_gh[j]) / (r * F_max[idx] * jnp.maximum(f_l[idx], 0.05))
      stim[idx] = jnp.where(active, s_min + need, stim[idx])
  return jnp.clip(jnp.stack(stim), s_min, s_max)
