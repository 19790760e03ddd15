"""When a walk has ended in a fall, and when a particle's state has diverged.

docs/model.md §11 leaves falling to the implementer.  jaxwalk calls it a fall when the hip
midpoint drops below a fraction of the leg length L_R (so the test scales with the robot)
or the pelvis pitches past a fixed angle either way.  A state with a non-finite or absurd
value counts as a fall too: that particle gets the fitness it had reached, never a NaN.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp


class FallParams(NamedTuple):
  min_hip_height: float   # [m] = fraction * L_R
  max_pitch: float        # [rad]
  max_speed: float        # [m/s or rad/s]; beyond it the state is treated as diverged


def has_fallen(hip_height, pitch, p: FallParams):
  return (hip_height < p.min_hip_height) | (jnp.abs(pitch) > p.max_pitch)


def has_diverged(qpos, qvel, p: FallParams):
  finite = jnp.all(jnp.isfinite(qpos)) & jnp.all(jnp.isfinite(qvel))
  return ~finite | jnp.any(jnp.abs(qvel) > p.max_speed)
