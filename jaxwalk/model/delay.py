"""Sensory delay line: a ring buffer of past sensor vectors (docs/model.md section 5).

Each signal has its own delay, a whole number of steps >= 1 fixed when the robot is built.
The slot of step k is k mod length, and k is the rollout's step counter, the same for every
walk of a batch: under vmap the write and the reads are then slices at one shared offset,
not a gather and a scatter per walk.  Signals share a handful of delay values, so a read
takes one slice per distinct delay and picks each signal from its own.

The same line can also be held split (`split`/`join`): one small ring buffer per group of
signals of one delay d, each d + 1 slots long and at most SMALL_BYTES, so that a program
stepping one walk touches no buffer above XLA:CPU's threshold for running its operations
one after another on the calling thread (see SMALL_BYTES).  push and read take either form.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


# XLA:CPU's ThunkExecutor runs a program's operations in order on the calling thread, with
# no hand-off to its worker pool, when every buffer each operation uses is at most 512
# bytes (ThunkExecutor::Options::execute_sequential_buffer_threshold; no flag sets it).
# One walk's step (rollout's "single" layout) is hundreds of tiny operations, for which
# the hand-offs cost more than the work: the (length, n_signals) line was its only buffer
# above the threshold besides the scan's step indices (BENCHMARKS.md, issue 18).
SMALL_BYTES = 512


def groups(delays: np.ndarray) -> tuple:
  """((d, signal indices), ...): the split line's buffers, static.  Signals of one delay
  d share buffers of d + 1 slots, as many to a buffer as SMALL_BYTES of float32 hold."""
  delays = np.asarray(delays)
  out = []
  for d in np.unique(delays):
    idx = np.flatnonzero(delays == d)
    per = max(1, SMALL_BYTES // (4 * (int(d) + 1)))
    out += [(int(d), idx[i:i + per]) for i in range(0, len(idx), per)]
  return tuple(out)


def _steps_held(k, slots: int):
  """Step held by each slot 0..slots-1 of a ring of `slots` before step k is written: the
  slot of step j is j mod slots, and the ring holds steps k - slots .. k - 1."""
  k = jnp.asarray(k, jnp.int32)
  return k - 1 - (k - 1 - jnp.arange(slots, dtype=jnp.int32)) % slots


def split(buffer, delays: np.ndarray, k) -> tuple:
  """The line held as groups(delays)'s small buffers, before step k is pushed: the same
  values at every (step, signal) any later read can ask for."""
  length = buffer.shape[0]
  out = []
  for d, idx in groups(delays):
    rows = _steps_held(k, d + 1) % length
    out.append(buffer[rows][:, idx])
  return tuple(out)


def join(parts: tuple, delays: np.ndarray, length: int, k):
  """split's inverse before step k is pushed, as a (length, n_signals) line.  A signal of
  delay d keeps only its last d + 1 steps; the older rows of its column, which no read
  asks for again, hold the oldest of them."""
  delays = np.asarray(delays)
  steps = _steps_held(k, length)
  cols = [None] * len(delays)
  for (d, idx), part in zip(groups(delays), parts):
    kept = jnp.maximum(steps, jnp.asarray(k, jnp.int32) - (d + 1))
    rows = part[kept % (d + 1)]
    for n, i in enumerate(idx):
      cols[i] = rows[:, n]
  return jnp.stack(cols, axis=1)


def init(sample, length: int):
  """(length, n_signals) buffer filled with `sample`, as if it had been held forever."""
  sample = jnp.asarray(sample, jnp.float32)
  return jnp.tile(sample[None, :], (length, 1))


def push(buffer, sample, k, delays: np.ndarray | None = None):
  """Store the sample of step k (a split line needs its `delays`)."""
  if isinstance(buffer, tuple):
    return tuple(push(part, sample[idx], k) for (_, idx), part in zip(groups(delays), buffer))
  slot = jnp.asarray(k, jnp.int32) % buffer.shape[0]
  return jax.lax.dynamic_update_index_in_dim(buffer, sample.astype(buffer.dtype), slot, 0)


def read(buffer, delays: np.ndarray, k):
  """Per-signal values (n_signals,) from `delays` steps before step k (static, 1 <= d < length)."""
  delays = np.asarray(delays)
  if isinstance(buffer, tuple):
    k = jnp.asarray(k, jnp.int32)
    split_groups = groups(delays)
    parts = [jax.lax.dynamic_index_in_dim(part, (k - d) % (d + 1), 0, keepdims=False)
             for (d, _), part in zip(split_groups, buffer)]
    order = np.concatenate([idx for _, idx in split_groups])
    return jnp.concatenate(parts)[np.argsort(order)]
  length = buffer.shape[0]
  out = jnp.zeros(buffer.shape[1], buffer.dtype)
  for d in np.unique(delays):
    row = jax.lax.dynamic_index_in_dim(buffer, (jnp.asarray(k, jnp.int32) - int(d)) % length, 0,
                                       keepdims=False)
    out = jnp.where(delays == d, row, out)
  return out
