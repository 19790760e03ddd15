"""Whole-system rollouts of CoMan on CPU: initiation, a swing phase, finite metrics."""

import jax
import numpy as np
import pytest

from conftest import DURATION
from jaxwalk.sim import rollout as R
from jaxwalk.assembly.config import ConfigError
from jaxwalk.sim.robot import load_robot


def test_mid_parameters_survive_initiation_and_take_a_swing(coman):
  s = R.simulate(coman, coman.space.mid[None], duration=DURATION)
  steps_alive = int(s.steps_alive[0])
  assert steps_alive * coman.dt >= coman.init.duration          # stood up through initiation
  assert int(np.asarray(s.gait.swings[0]).sum()) >= 1          # and the state machine swung a leg


def test_single_rollout_metrics_and_trajectory():
  # In the default (honest) torques: without back-EMF compensation CoMan's initiation
  # chattered (foot force 0 to 6.2 body weights) until the SEA loop's damping left the
  # back-EMF out (actuator.design_gains; docs/MODELLING.md "Torques").
  coman = load_robot("coman")
  out = R.rollout(coman, coman.space.mid, duration=DURATION, record=True)
  tr = out.pop("trajectory")
  assert set(out) == set(R.METRICS) | {"stops", "joints", "torques", "actuator_factor"}
  assert all(np.isfinite(v) for v in out.values() if isinstance(v, float))
  n = int(round(DURATION / coman.dt)) // R.RECORD_EVERY
  assert tr["qpos"].shape == (n, coman.mj_model.nq)
  assert tr["foot_force"].shape == (n, 2, 2) and tr["stim"].shape == (n, 22)
  alive = int(out["time_walked"] / tr["dt"])
  assert np.all(np.diff(tr["time"][:alive]) > 0)
  # After a fall the trajectory is frozen at the last alive state.
  assert np.all(tr["qpos"][alive + 1:] == tr["qpos"][-1])
  # During initiation the feet carry the robot's weight, M g, and stand still: every sample
  # from 0.25 s to the end of initiation within 2% of it (with the back-EMF counted in the
  # SEA loop's damping they ran from 0 to 6.2 M g).
  t = tr["time"]
  early = tr["foot_force"][(t > 0.25) & (t < coman.init.duration), :, 1].sum(axis=1)
  assert np.all(np.abs(early / coman.weight - 1.0) < 0.02), (early.min(), early.max())
  assert np.all(tr["metabolic_power"] > 0)
  # The per-muscle rates are the parts of that sum.
  assert tr["muscle_power"].shape == (n, 22)
  np.testing.assert_allclose(tr["muscle_power"].sum(axis=1), tr["metabolic_power"], rtol=1e-4)
  # Every actuator draws power (never below 0: no regeneration) and the soft limits are logged
  # per actuator (the trunk has none).
  assert np.all(tr["electrical_power"] >= 0) and tr["electrical_power"][:alive].max() > 0
  assert tr["soft_torque"].shape == (n, len(coman.actuators))
  assert np.all(tr["soft_torque"][:, coman.actuators.index("trunk")] == 0)


def test_batch_rows_are_independent_and_identical(coman):
  x = np.stack([coman.space.mid, coman.space.gh10, coman.space.mid, coman.space.gh10])
  m = R.rollout_batch(coman, x, duration=DURATION)
  for field in ("distance", "time_walked", "fitness"):
    a = np.asarray(getattr(m, field))
    assert a[0] == a[2] and a[1] == a[3]


def test_random_parameters_for_60_seconds_stay_finite(coman):
  """20 random vectors inside the bounds, full 60 s rollouts: falling is fine, NaN is not."""
  u = jax.random.uniform(jax.random.PRNGKey(7), (20, 20))
  x = coman.space.from_unit(np.asarray(u))
  m = R.rollout_batch(coman, x, duration=60.0, key=jax.random.PRNGKey(1))
  for field in R.Metrics._fields:
    a = np.asarray(getattr(m, field))
    assert np.all(np.isfinite(a)), field
  assert np.all(np.asarray(m.fitness) >= 0.0)
  assert np.all(np.asarray(m.time_walked) <= 60.0 + 1e-3)


def test_bad_parameter_vectors_are_refused(coman):
  with pytest.raises(ConfigError, match="expected 20 parameters"):
    R.rollout(coman, coman.space.mid[:19], duration=DURATION)
  x = coman.space.mid.copy()
  x[3] = 100.0
  with pytest.raises(ConfigError, match="G_VAS = 100 is outside its bounds"):
    R.rollout(coman, x, duration=DURATION)
  with pytest.raises(ValueError, match="longer than"):
    R.rollout(coman, coman.space.mid, duration=1.0)
