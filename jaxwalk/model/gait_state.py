"""Stance/swing state machine of each leg (docs/model.md section 5, thesis 4.3.2).

  stance --> swing   when the foot load < threshold and the stance lasted > min_stance
  swing  --> stance  when the load >= threshold, the swing lasted > min_swing and the ankle
                     pitch (plantarflexion positive) < max_ankle
Double support: both legs in stance; the trailing leg is the one whose stance began first.
Durations are counted in integer steps so they never drift in float32.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class GaitParams(NamedTuple):
  threshold: float       # [N]
  min_stance_steps: int
  min_swing_steps: int
  max_ankle: float       # [rad]


class GaitState(NamedTuple):
  stance: jax.Array        # (2,) bool, legs (L, R)
  phase_steps: jax.Array   # (2,) int32, steps since the current phase began
  stance_start: jax.Array  # (2,) int32, step at which the current stance began
  swings: jax.Array        # (2,) int32, number of swing phases entered so far


def init(trailing: int = 0) -> GaitState:
  """Both feet on the ground; leg `trailing` (0 = left) counts as having landed first."""
  start = jnp.zeros((2,), jnp.int32).at[1 - trailing].set(1)
  return GaitState(stance=jnp.ones((2,), bool), phase_steps=jnp.zeros((2,), jnp.int32),
                   stance_start=start, swings=jnp.zeros((2,), jnp.int32))


def step(p: GaitParams, s: GaitState, load, ankle, step_index) -> GaitState:
  """Advance one step given each foot's vertical load (2,) and ankle pitch (2,)."""
  to_swing = s.stance & (load < p.threshold) & (s.phase_steps > p.min_stance_steps)
  to_stance = (~s.stance) & (load >= p.threshold) & (s.phase_steps > p.min_swing_steps) \
      & (ankle < p.max_ankle)
  switch = to_swing | to_stance
  return GaitState(
      stance=jnp.where(switch, ~s.stance, s.stance),
      phase_steps=jnp.where(switch, 0, s.phase_steps + 1),
      stance_start=jnp.where(to_stance, step_index, s.stance_start),
      swings=s.swings + to_swing.astype(jnp.int32))


def trailing_double_support(s: GaitState):
  """(2,) bool: this leg is the trailing leg of a double support."""
  both = s.stance[0] & s.stance[1]
  first = jnp.stack([s.stance_start[0] < s.stance_start[1], s.stance_start[1] < s.stance_start[0]])
  return both & first
