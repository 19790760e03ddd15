"""Metabolic energy (docs/model.md §10), staged fitness (§11) and falling."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.model import energy
from jaxwalk.model import fall
from jaxwalk.model.fitness import FitnessParams, staged_fitness

FP = FitnessParams(d_min=15.0, duration=60.0, speed_sigma=0.1, v_margin=0.05, cot_sigma=10.0)


def test_length_factor_knots():
  g = energy.length_factor(jnp.asarray([0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0]))
  np.testing.assert_allclose(np.asarray(g), [0.5, 0.5, 0.5, 0.75, 1.0, 0.5, 0.0, 0.0], atol=1e-7)


def test_heat_rates_by_hand():
  m, lam = 0.26, 0.81
  assert float(energy.activation_heat(1.0, m, lam)) == pytest.approx(m * (40 * lam + 133 * (1 - lam)), rel=1e-6)
  assert float(energy.activation_heat(0.0, m, lam)) == pytest.approx(0.0, abs=1e-9)
  assert float(energy.maintenance_heat(1.0, 1.0, m, lam)) == pytest.approx(m * (74 * lam + 111 * (1 - lam)), rel=1e-6)
  assert float(energy.maintenance_heat(1.0, 1.5, m, lam)) == pytest.approx(0.0, abs=1e-9)
  # Shortening at 0.1 m/s with F_iso 500 N and F_ce 300 N: (0.16*500 + 0.18*300) * 0.1.
  assert float(energy.shortening_heat(-0.1, 300.0, 500.0)) == pytest.approx(13.4, rel=1e-6)
  # Lengthening: -0.157 F_ce v.
  assert float(energy.shortening_heat(0.1, 300.0, 500.0)) == pytest.approx(-4.71, rel=1e-6)
  assert float(energy.work_rate(-0.1, 300.0)) == pytest.approx(30.0)
  assert float(energy.work_rate(0.1, 300.0)) == 0.0
  assert float(energy.basal_rate(2.0)) == pytest.approx(0.045)


def test_rate_never_below_basal():
  key = jax.random.PRNGKey(0)
  k = jax.random.split(key, 6)
  n = 10000
  stim = jax.random.uniform(k[0], (n,), minval=0.01, maxval=1.0)
  act = jax.random.uniform(k[1], (n,), minval=0.01, maxval=1.0)
  l_norm = jax.random.uniform(k[2], (n,), minval=0.2, maxval=2.0)
  v = jax.random.uniform(k[3], (n,), minval=-1.0, maxval=3.0)
  f_iso = jax.random.uniform(k[4], (n,), minval=0.0, maxval=2000.0)
  f_ce = f_iso * jax.random.uniform(k[5], (n,), minval=0.0, maxval=1.5)
  mass = jnp.full((n,), 0.3)
  rate = energy.metabolic_rate(stim, act, l_norm, v, f_ce, f_iso, mass, jnp.full((n,), 0.5))
  assert float(jnp.min(rate)) >= float(energy.basal_rate(0.3)) - 1e-7
  assert np.all(np.isfinite(np.asarray(rate)))


def _fit(d, t, v, cot, fell, target=None):
  return [float(x) for x in staged_fitness(jnp.float32(d), jnp.float32(t), jnp.float32(v),
                                           jnp.float32(cot), jnp.bool_(fell), FP,
                                           0.0 if target is None else target, target is not None)]


def test_stage_one_distance():
  assert _fit(7.5, 20.0, 0.3, 5.0, True) == [50.0, 1]
  assert _fit(-1.0, 3.0, 0.0, 5.0, True) == [0.0, 1]
  # Standing still for the whole minute is still stage 1.
  assert _fit(0.1, 60.0, 0.0, 5.0, False)[1] == 1


def test_stage_two_survival():
  assert _fit(15.0, 30.0, 0.5, 5.0, True) == [150.0, 2]     # d_min reached, fell at 30 s
  assert _fit(20.0, 59.0, 0.5, 5.0, True)[1] == 2


def test_stage_three_cot_without_target():
  f, stage = _fit(40.0, 60.0, 0.7, 0.0, False)
  assert stage == 3 and f == pytest.approx(300.0)
  f, _ = _fit(40.0, 60.0, 0.7, 10.0, False)
  assert f == pytest.approx(200.0 + 100.0 * np.exp(-0.5), rel=1e-6)


def test_stages_three_and_four_with_target():
  f, stage = _fit(40.0, 60.0, 0.6, 5.0, False, target=0.8)      # 0.2 m/s off: stage 3
  assert stage == 3 and f == pytest.approx(200.0 + 100.0 * np.exp(-0.5 * 4.0), rel=1e-5)
  f, stage = _fit(48.0, 60.0, 0.78, 0.0, False, target=0.8)     # within v_margin: stage 4
  assert stage == 4 and f == pytest.approx(400.0)
  f, stage = _fit(48.0, 60.0, 0.8499, 10.0, False, target=0.8)
  assert stage == 4 and f == pytest.approx(300.0 + 100.0 * np.exp(-0.5), rel=1e-5)


def test_stage_boundaries_are_ordered():
  # Any walk that survives beats any that falls; any that reaches d_min beats any that does not.
  assert _fit(15.0, 1.0, 0.1, 100.0, True)[0] >= _fit(14.99, 60.0, 0.2, 0.0, False)[0]
  assert _fit(15.0, 60.0, 0.25, 1e6, False)[0] >= _fit(100.0, 59.9, 1.0, 0.0, True)[0]


def test_falling_thresholds():
  p = fall.FallParams(min_hip_height=0.6 * 0.52, max_pitch=1.0, max_speed=100.0)
  assert not bool(fall.has_fallen(0.5, 0.2, p))
  assert bool(fall.has_fallen(0.3, 0.0, p))
  assert bool(fall.has_fallen(0.5, -1.2, p))
  q = jnp.zeros(3)
  assert not bool(fall.has_diverged(q, q, p))
  assert bool(fall.has_diverged(q.at[1].set(jnp.nan), q, p))
  assert bool(fall.has_diverged(q, q.at[0].set(1e3), p))


def test_swing_knee_flexion_factor_by_hand():
  from jaxwalk.model.fitness import FitnessParams, knee_factor
  p = FitnessParams(d_min=15.0, duration=60.0, speed_sigma=0.1, v_margin=0.05, cot_sigma=10.0,
                    swing_knee_flexion=0.8)
  assert float(knee_factor(0.4, p)) == pytest.approx(0.75)      # half the target: 0.5 + 0.25
  assert float(knee_factor(1.2, p)) == pytest.approx(1.0)       # beyond the target: full fitness
  assert float(knee_factor(0.0, p)) == pytest.approx(0.5)       # straight knees keep half
  assert knee_factor(0.0, p._replace(swing_knee_flexion=0.0)) == 1.0   # off


def test_nao_searches_with_the_knee_term_and_the_others_without():
  """The thesis proposed the swing-knee term for NAO only; robot.toml carries it to the fitness."""
  from jaxwalk.model.fitness import params_for
  from jaxwalk.sim.robot import load_robot
  assert params_for(load_robot("nao"), 15.0).swing_knee_flexion == pytest.approx(1.0)
  assert params_for(load_robot("coman"), 15.0).swing_knee_flexion == 0.0


def test_actuator_factor_by_hand():
  """docs/model.md 11.6: 1 up to the 1% allowance, then down 0.5 over ten points to 0.5."""
  from jaxwalk.model.fitness import FitnessParams, actuator_factor
  p = FitnessParams(d_min=15.0, duration=60.0, speed_sigma=0.1, v_margin=0.05, cot_sigma=10.0,
                    off_actuator_max=0.01)
  assert float(actuator_factor(0.0, p)) == pytest.approx(1.0)     # every torque the motor's
  assert float(actuator_factor(0.01, p)) == pytest.approx(1.0)    # a brush of a stop: free
  assert float(actuator_factor(0.06, p)) == pytest.approx(0.75)   # 1 - 0.5 (0.05 / 0.1)
  assert float(actuator_factor(0.11, p)) == pytest.approx(0.5)
  assert float(actuator_factor(0.29, p)) == pytest.approx(0.5)    # walkman-natural-c run 3's ankles
  assert actuator_factor(0.29, p._replace(off_actuator_max=0.0)) == 1.0   # off


def test_the_actuator_factor_is_on_for_honest_torques_only():
  """A walk on its stops scores less in the honest torques; the legacy gaits' fitness is
  replayed as it was found."""
  from jaxwalk.model.fitness import params_for
  from jaxwalk.model.joint_log import OFF_ACTUATOR_MAX
  from jaxwalk.sim.robot import load_robot
  assert params_for(load_robot("coman"), 15.0).off_actuator_max == OFF_ACTUATOR_MAX == 0.01
  assert params_for(load_robot("coman", torques="legacy"), 15.0).off_actuator_max == 0.0


def test_runs_keep_the_fitness_they_were_started_with():
  """A run started before the actuator factor resumes without it (one fitness per run); a
  new run has it."""
  from jaxwalk.search.launch import new_config
  from jaxwalk.search.run import config_from_json, robot_for_run
  from jaxwalk.sim.robot import load_robot
  old = config_from_json({"robot": "coman", "runs": [{"target_speed": 0.5, "seed": 0}],
                          "torques": "honest"})
  assert old.actuator_fitness is False
  assert robot_for_run(old).actuator_fitness is False
  assert robot_for_run(old) is robot_for_run(old)          # one robot, one compile
  new = config_from_json({"robot": "coman", "runs": [{"target_speed": 0.5, "seed": 0}],
                          "torques": "honest", "actuator_fitness": True})
  assert robot_for_run(new).actuator_fitness is True
  assert new_config(load_robot("coman"), [0.5]).actuator_fitness is True
  assert new_config(load_robot("coman", torques="legacy"), [0.5]).actuator_fitness is False


def test_a_walk_on_its_stops_keeps_part_of_its_fitness():
  """rollout.metrics applies the factor: the same 60 s walk (20 m, survived) with one joint
  taking 6% of its torque impulse from its stop scores 0.75 of what it would score without
  the factor, and the same as an honest walk once the factor is off."""
  from jaxwalk.assembly.params import load_params_file
  from jaxwalk.search.run import config_from_json, robot_for_run
  from jaxwalk.sim import rollout, walker
  from jaxwalk.sim.robot import load_robot
  on = load_robot("coman")
  off = robot_for_run(config_from_json({"robot": "coman", "runs": [{"target_speed": None, "seed": 0}],
                                        "torques": "honest"}))
  x = load_params_file("robots/coman/params/natural.json", on.space)
  s = walker.initial_states(on, jnp.asarray(x, jnp.float32)[None], jnp.zeros((1,)))
  n = len(on.actuators)
  passive = jnp.zeros((1, n)).at[0, 2].set(6.0)           # 6 / (6 + 94) = 6% on joint 2
  s = s._replace(steps_alive=jnp.full((1,), on.steps(60.0), jnp.int32),
                 x_last=s.x_start + 20.0, x_init_end=s.x_start + 1.0,
                 energy=jnp.full((1,), 31.0 * 19.0 * 5.0),   # CoT about 5
                 joints=s.joints._replace(passive_impulse=passive,
                                          actuator_impulse=jnp.full((1, n), 94.0)))
  fit = lambda r: float(rollout.metrics(r, s, 60.0, 0.0, False).fitness[0])
  assert 200.0 < fit(off) <= 300.0                     # survived: the cost-of-transport stage
  assert fit(on) == pytest.approx(0.75 * fit(off), rel=1e-5)
  shown = rollout.metrics_dict(rollout.metrics(on, s, 60.0, 0.0, False), 0, on)
  assert shown["off_actuator_share"] == pytest.approx(0.06) and shown["actuator_factor"] == 0.75
  honest = s._replace(joints=s.joints._replace(passive_impulse=jnp.zeros((1, n))))
  assert float(rollout.metrics(on, honest, 60.0, 0.0, False).fitness[0]) == pytest.approx(fit(off))
