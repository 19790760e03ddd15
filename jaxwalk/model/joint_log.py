"""What every joint went through during a walk: a running log, one update per step (issue 20).

Per actuated joint (arrays (A,)), counted over the walking steps (after initiation):
  soft_steps      steps beyond the musculoskeletal model's soft limit (model.md §4)
  stop_steps      steps beyond the hardware's range, on its mechanical stop
  sat_steps       steps whose low-level controller asked for more than the supply voltage
  limit_steps     steps whose torque reference reached the joint's torque limit
  soft_peak       largest |soft-limit torque| [Nm]
  stop_peak       largest |hardware-stop torque| [Nm]
  speed_peak      largest |joint speed| [rad/s]
  passive_impulse sum of |torque on the joint not from its actuator| dt [Nm s]: the stops
                  (and the soft limits where they act on the joint)
  actuator_impulse sum of |torque the actuator delivered| dt [Nm s]
and electrical_energy [J], the energy every actuator drew from its supply: per actuator
max(V I, 0) dt with V I = R I^2 + T_m w_m (actuator.electrical_power); a drive is taken not
to feed braking energy back into the supply.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


# What each cost of transport counts (the lines that print them say so).
COT_COUNTS = "muscles' metabolic energy after initiation"
ECOT_COUNTS = "every actuator's copper losses + mechanical power after initiation"


class JointLog(NamedTuple):
  soft_steps: jax.Array
  stop_steps: jax.Array
  sat_steps: jax.Array
  limit_steps: jax.Array
  soft_peak: jax.Array
  stop_peak: jax.Array
  speed_peak: jax.Array
  passive_impulse: jax.Array
  actuator_impulse: jax.Array
  electrical_energy: jax.Array


def init(n: int) -> JointLog:
  zi, zf = jnp.zeros((n,), jnp.int32), jnp.zeros((n,), jnp.float32)
  return JointLog(soft_steps=zi, stop_steps=zi, sat_steps=zi, limit_steps=zi, soft_peak=zf,
                  stop_peak=zf, speed_peak=zf, passive_impulse=zf, actuator_impulse=zf,
                  electrical_energy=jnp.float32(0.0))


class JointStep(NamedTuple):
  """One step's per-joint quantities (A,) (power a scalar)."""
  on_soft: jax.Array        # bool
  on_stop: jax.Array        # bool
  saturated: jax.Array      # bool
  at_limit: jax.Array       # bool
  soft_torque: jax.Array    # [Nm]
  stop_torque: jax.Array    # [Nm]
  passive_torque: jax.Array # [Nm] on the joint, not through the actuator
  actuator_torque: jax.Array  # [Nm]
  speed: jax.Array          # joint speed [rad/s]
  power: jax.Array          # () electrical power drawn, all actuators [W], >= 0


def update(log: JointLog, x: JointStep, count, dt) -> JointLog:
  """Add one step (count: a bool scalar, False leaves the log as it is)."""
  n = lambda b: (count & b).astype(jnp.int32)
  peak = lambda old, v: jnp.where(count, jnp.maximum(old, jnp.abs(v)), old)
  add = lambda old, v: old + jnp.where(count, jnp.abs(v) * dt, 0.0)
  return JointLog(
      soft_steps=log.soft_steps + n(x.on_soft), stop_steps=log.stop_steps + n(x.on_stop),
      sat_steps=log.sat_steps + n(x.saturated), limit_steps=log.limit_steps + n(x.at_limit),
      soft_peak=peak(log.soft_peak, x.soft_torque), stop_peak=peak(log.stop_peak, x.stop_torque),
      speed_peak=peak(log.speed_peak, x.speed),
      passive_impulse=add(log.passive_impulse, x.passive_torque),
      actuator_impulse=add(log.actuator_impulse, x.actuator_torque),
      electrical_energy=log.electrical_energy + jnp.where(count, x.power * dt, 0.0))


# A gait ships only if its torques are its actuators' (issue 20; the brief: no passive torque
# that no motor makes): over its nominal walk, no joint may take more than this share of its
# torque impulse from a hardware stop (or a soft limit acting on the joint).  Not zero, so a
# brief touch of a stop in a stumble is not a refusal; the gaits shipped by 2026-12-18 take
# 0.0, and no instance of NAO's, CoMan's or Atlas's thesis-scale experiment more than 0.0004
# (docs/provenance/*/natural-repeats.json).
OFF_ACTUATOR_MAX = 0.01


def worst_off_actuator(joints: dict | None):
  """(joint, share) of the joint with the largest off_actuator_share in a `joints` dict of
  rollout's metrics (rollout.joint_dict); None where there is none."""
  if not joints:
    return None
  name = max(joints, key=lambda j: joints[j]["off_actuator_share"])
  return name, float(joints[name]["off_actuator_share"])


def off_actuator_share(log: JointLog):
  """Share of each joint's torque impulse that did not come from its actuator (0 if none)."""
  total = log.passive_impulse + log.actuator_impulse
  return jnp.where(total > 0.0, log.passive_impulse / jnp.maximum(total, 1e-12), 0.0)
