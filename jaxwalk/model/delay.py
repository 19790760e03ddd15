"""Sensory delay line: a ring buffer of past sensor vectors (docs/model.md section 5).

Each signal has its own delay, a whole number of steps >= 1 fixed when the robot is built.
The slot of step k is k mod length, and k is the rollout's step counter, the same for every
walk of a batch: under vmap the write and the reads are then slices at one shared offset,
not a gather and a scatter per walk.  Signals share a handful of delay values, so a read
takes one slice per distinct delay and picks each signal from its own.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def init(sample, length: int):
  """(length, n_signals) buffer filled with `sample`, as if it had been held forever."""
  sample = jnp.asarray(sample, jnp.float32)
  return jnp.tile(sample[None, :], (length, 1))


def push(buffer, sample, k):
  """Store the sample of step k."""
  slot = jnp.asarray(k, jnp.int32) % buffer.shape[0]
  return jax.lax.dynamic_update_index_in_dim(buffer, sample.astype(buffer.dtype), slot, 0)


def read(buffer, delays: np.ndarray, k):
  """Per-signal values (n_signals,) from `delays` steps before step k (static, 1 <= d < length)."""
  length = buffer.shape[0]
  delays = np.asarray(delays)
  out = jnp.zeros(buffer.shape[1], buffer.dtype)
  for d in np.unique(delays):
    row = jax.lax.dynamic_index_in_dim(buffer, (jnp.asarray(k, jnp.int32) - int(d)) % length, 0,
                                       keepdims=False)
    out = jnp.where(delays == d, row, out)
  return out
