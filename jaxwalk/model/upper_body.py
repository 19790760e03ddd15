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


def com_line_lean(q_waist, base, arm):
  """The lean, from the pelvis's vertical, of the line from the hips to the upper body's COM
  when the part above the waist is pitched forward by q_waist (model.md §5.1's theta is the
  trunk's lean; GH10's trunk carries its COM on its axis).  In the pelvis's sagittal (x, z)
  plane that COM sits at base + R(q_waist) arm from the hips (robot.upper_body_com_line).
  Returns (lean, d lean / d q_waist): the reflexes' theta adds the pelvis pitch to the first
  and their dtheta the pelvis rate to the second times the waist's rate."""
  c, s = jnp.cos(q_waist), jnp.sin(q_waist)
  rx, rz = c * arm[0] + s * arm[1], c * arm[1] - s * arm[0]
  x, z = base[0] + rx, base[1] + rz
  # |base| > |arm| on every robot (WALK-MAN: 0.36 and 0.15 m), so r2 >= (|base| - |arm|)^2
  # stays far from 0 at any waist angle; the floor is the codebase's convention for every
  # division, not a case that occurs.
  r2 = jnp.maximum(x * x + z * z, 1e-9)
  return jnp.arctan2(x, z), (z * rz + x * rx) / r2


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
