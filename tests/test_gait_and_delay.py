"""Stance/swing state machine (docs/model.md §5) and the sensory delay line."""

import jax.numpy as jnp
import numpy as np

from jaxwalk.model import delay
from jaxwalk.model import gait_state
from jaxwalk.model.gait_state import GaitParams

P = GaitParams(threshold=20.0, min_stance_steps=3, min_swing_steps=2, max_ankle=0.6)


def _run(loads, ankles=None):
  s = gait_state.init(0)
  out = []
  for i, load in enumerate(loads):
    ank = jnp.zeros(2) if ankles is None else jnp.asarray(ankles[i])
    s = gait_state.step(P, s, jnp.asarray(load, jnp.float32), ank, jnp.int32(i + 10))
    out.append(s)
  return out


def test_swing_needs_unloading_and_minimum_stance():
  # The left foot unloads at once, but the stance must have lasted more than 3 steps:
  # phase_steps is 0, 1, 2, 3 on the first four steps, 4 > 3 on the fifth.
  seq = _run([[0.0, 300.0]] * 6)
  stance_left = [bool(s.stance[0]) for s in seq]
  assert stance_left == [True, True, True, True, False, False]
  assert int(seq[-1].swings[0]) == 1 and int(seq[-1].swings[1]) == 0


def test_stance_needs_load_minimum_swing_and_ankle():
  loads = [[0.0, 300.0]] * 5 + [[100.0, 300.0]] * 6
  seq = _run(loads)
  left = [bool(s.stance[0]) for s in seq]
  # Swing from index 4; loaded from index 5, touchdown once the swing lasted > 2 steps
  # (phase_steps 0, 1, 2 at indices 5, 6, 7; 3 at index 8).
  assert left[4:8] == [False] * 4
  assert left[8] is True
  # A strongly plantarflexed ankle (>= 0.6 rad) blocks touchdown.
  ankles = [[0.0, 0.0]] * 5 + [[0.7, 0.0]] * 6
  seq = _run(loads, ankles)
  assert not any(bool(s.stance[0]) for s in seq[4:])


def test_load_at_threshold_counts_as_stance():
  seq = _run([[0.0, 300.0]] * 5 + [[20.0, 300.0]] * 5)
  assert bool(seq[-1].stance[0])


def test_trailing_leg_is_the_one_that_landed_first():
  s = gait_state.init(0)
  assert list(np.asarray(gait_state.trailing_double_support(s))) == [True, False]
  s = gait_state.init(1)
  assert list(np.asarray(gait_state.trailing_double_support(s))) == [False, True]
  s = s._replace(stance=jnp.asarray([True, False]))
  assert not np.any(np.asarray(gait_state.trailing_double_support(s)))


def test_delay_line_returns_samples_from_the_past():
  line = delay.init(jnp.zeros(3), length=5)
  for k in range(7):
    line = delay.push(line, jnp.asarray([k, 10 * k, 100 * k], jnp.float32), k)
  # At step 7 the newest sample is step 6's; delays 1, 2, 4 give steps 6, 5, 3.
  np.testing.assert_array_equal(np.asarray(delay.read(line, np.array([1, 2, 4]), 7)), [6, 50, 300])


def test_delay_line_starts_filled_with_initial_sample():
  line = delay.init(jnp.asarray([1.0, 2.0]), length=4)
  np.testing.assert_array_equal(np.asarray(delay.read(line, np.array([1, 3]), 0)), [1.0, 2.0])
  line = delay.push(line, jnp.asarray([5.0, 6.0]), 0)
  # Step 0's sample is one step old at step 1; three steps back is still the initial fill.
  np.testing.assert_array_equal(np.asarray(delay.read(line, np.array([1, 3]), 1)), [5.0, 2.0])


def test_split_delay_line_reads_what_the_whole_line_reads():
  delays = np.array([4, 1, 2, 4])
  line = delay.init(jnp.zeros(4), length=5)
  for k in range(7):
    line = delay.push(line, jnp.asarray([k, 10 * k, 100 * k, 1000 * k], jnp.float32), k)
  parts = delay.split(line, delays, 7)
  # One ring of d + 1 slots per delay d (d = 1, 2, 4; 4 x 5 floats is under 512 bytes).
  assert [p.shape for p in parts] == [(2, 1), (3, 1), (5, 2)]
  # At step 7: delays 4, 1, 2, 4 give steps 3, 6, 5, 3.
  np.testing.assert_array_equal(np.asarray(delay.read(parts, delays, 7)), [3, 60, 500, 3000])
  for k in (7, 8, 9):
    sample = jnp.asarray([k, 10 * k, 100 * k, 1000 * k], jnp.float32)
    parts, line = delay.push(parts, sample, k, delays), delay.push(line, sample, k)
    np.testing.assert_array_equal(np.asarray(delay.read(parts, delays, k + 1)),
                                  np.asarray(delay.read(line, delays, k + 1)))
  # Joined back at step 10, every value a later read asks for is the whole line's.
  back = delay.join(parts, delays, 5, 10)
  for k in (10, 11):
    np.testing.assert_array_equal(np.asarray(delay.read(back, delays, k)), np.asarray(delay.read(line, delays, k)))
    sample = jnp.full(4, -k, jnp.float32)
    back, line = delay.push(back, sample, k), delay.push(line, sample, k)


def test_split_delay_buffers_stay_small():
  # CoMan's sensors (robots/coman at dt 0.5 ms): 16 signals of 7 steps, 8 of 14, 12 of 29.
  # As split: 8 x 16, 15 x 8 and three 30 x 4 float32 rings, 512, 480 and 480 bytes.
  delays = np.array([7] * 16 + [14] * 8 + [29] * 12)
  groups = delay.groups(delays)
  assert [(d, len(idx)) for d, idx in groups] == [(7, 16), (14, 8), (29, 4), (29, 4), (29, 4)]
  assert all(4 * (d + 1) * len(idx) <= delay.SMALL_BYTES for d, idx in groups)
  assert sorted(np.concatenate([idx for _, idx in groups]).tolist()) == list(range(36))
