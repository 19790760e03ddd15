"""Sensory delay line: a ring buffer of past sensor vectors (MODEL.md section 5).

Each signal has its own delay, a whole number of steps fixed when the robot is built.
`push` stores the newest sample; `read` returns, per signal, the sample from `delay` steps
ago (0 = the newest).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class DelayLine(NamedTuple):
  buffer: jax.Array   # (length, n_signals)
  head: jax.Array     # int32 index of the newest sample


def init(sample, length: int) -> DelayLine:
  """A line of `length` slots filled with `sample` (n_signals,), as if held forever."""
  sample = jnp.asarray(sample, jnp.float32)
  return DelayLine(buffer=jnp.tile(sample[None, :], (length, 1)), head=jnp.int32(0))


def push(line: DelayLine, sample) -> DelayLine:
  length = line.buffer.shape[0]
  head = (line.head + 1) % length
  buffer = jax.lax.dynamic_update_slice(line.buffer, sample[None, :].astype(line.buffer.dtype),
                                        (head, jnp.int32(0)))
  return DelayLine(buffer=buffer, head=head)


def read(line: DelayLine, delays: np.ndarray):
  """Per-signal delayed values (n_signals,); `delays` is a static int array, each < length."""
  length = line.buffer.shape[0]
  rows = (line.head - jnp.asarray(delays, jnp.int32)) % length
  return line.buffer[rows, jnp.arange(line.buffer.shape[1])]
