"""Trunk and arm control (docs/model.md section 7, thesis 4.4).

The trunk joint tracks a constant angle with a PD torque reference (the thesis
position-controls it).  Each arm has two virtual Hill muscles per joint (SET/SFL at the
shoulder, EFL/EET at the elbow) whose stimulations come from P controllers: the elbow holds
a constant angle, and each shoulder's reference is proportional to the difference of the
hip angles with opposite signs left and right, so an arm swings against its leg.
"""

from __future__ import annotations

import jax.numpy as jnp


def trunk_torque(q, qdot, ref, kp, kd):
  return kp * (ref - q) - kd * qdot


def shoulder_references(hip_l, hip_r, gain):
  """(left, right): the left arm goes back (+) when the left hip flexes (-) ahead of the right."""
  diff = hip_l - hip_r
  return -gain * diff, gain * diff


def arm_stimulations(q_arm, ref_arm, kp, s_min=0.01, s_max=1.0, baseline=None):
  """Stimulations of [SET, SFL, EFL, EET] for one arm.

  q_arm, ref_arm: (shoulder, elbow) MuJoCo angles.  SET and EET pull their joint angle up
  (+), SFL and EFL pull it down (-); each gets a co-contraction baseline (S_MIN by default)
  plus kp times the tracking error in its own direction.
  """
  base = s_min if baseline is None else baseline
  e_sh = ref_arm[0] - q_arm[0]
  e_el = ref_arm[1] - q_arm[1]
  up = lambda e: base + kp * jnp.maximum(e, 0.0)
  down = lambda e: base + kp * jnp.maximum(-e, 0.0)
  stim = jnp.stack([up(e_sh), down(e_sh), down(e_el), up(e_el)])
  return jnp.clip(stim, s_min, s_max)
