"""Several walks per particle (OptimizerConfig.trials): the particle's fitness is the mean of
its walks, each with its own push."""

import numpy as np
import pytest

from conftest import DURATION
from jaxwalk.search.optimizer import Optimizer, OptimizerConfig, RunSpec, particle_stage


def _cfg(robot, **kw):
  return OptimizerConfig(robot="coman", runs=(RunSpec(None, 0), RunSpec(None, 1)), popsize=4,
                         generations=1, duration=DURATION, sigma=0.05,
                         init_params=tuple(float(v) for v in robot.space.gh10), **kw)


def test_every_particle_walks_once_per_trial_with_its_own_push(coman):
  opt = Optimizer(coman, _cfg(coman, trials=3))
  _, u, x, push, *_ = opt._ask(opt.init())
  x, push = np.asarray(x), np.asarray(push)
  assert x.shape == (3 * 2 * 4, 20) and push.shape == (24,)
  # trial-major: rows k*8 .. k*8+7 are the same 8 particles (2 runs x 4) for every trial k
  for k in (1, 2):
    np.testing.assert_array_equal(x[8 * k:8 * k + 8], x[:8])
  assert len(np.unique(push)) == 24
  assert np.std(push) == pytest.approx(coman.perturbation_speed, rel=0.6)


def test_without_noise_two_trials_score_as_one(coman):
  # No pushes, flat ground: both walks of a particle are the same walk, so the mean of two
  # equals the single walk -- up to float32 rounding, which XLA does differently for a batch
  # of 16 than of 8 and which a walker's chaos can grow within 3 s (here it moved one
  # particle's fitness by 20%).  A wrong walk layout would move nearly all of them.
  one = Optimizer(coman, _cfg(coman, trials=1, perturb=False, obstacles=False))
  two = Optimizer(coman, _cfg(coman, trials=2, perturb=False, obstacles=False))
  _, s1 = one.generation(one.init())
  _, s2 = two.generation(two.init())
  f1, f2 = np.asarray(s1.fitness), np.asarray(s2.fitness)
  assert f1.shape == f2.shape == (2, 4) and np.all(np.isfinite(f2))
  close = np.abs(f2 - f1) <= 0.03 * np.maximum(np.abs(f1), 1.0)
  assert close.sum() >= 6, (f1, f2)


def test_zero_trials_are_refused(coman):
  with pytest.raises(ValueError, match="trials 0"):
    Optimizer(coman, _cfg(coman, trials=0))


def test_each_trial_meets_the_bumps_at_its_own_phase(coman):
  opt = Optimizer(coman, _cfg(coman, trials=3))
  g = opt.search_ground(opt.init())
  period = coman.gains["search.bump_period"]
  phase = np.asarray(g.phase)
  assert phase.shape == (24,) and np.asarray(g.height).shape == (24,)
  # trial-major like the walks: 8 walks (2 runs x 4 particles) per trial share one phase
  blocks = phase.reshape(3, 8)
  assert np.all(blocks == blocks[:, :1]) and len(np.unique(blocks[:, 0])) == 3
  assert np.all((blocks >= 0.0) & (blocks < period))
  np.testing.assert_allclose(np.asarray(g.height), coman.gains["search.bump_height"], rtol=1e-6)
  # one trial keeps one ground for the generation (runs made before this resume alike)
  one = Optimizer(coman, _cfg(coman, trials=1)).search_ground(opt.init())
  assert np.ndim(one.phase) == 0


def test_with_a_flat_trial_every_particles_first_walk_is_on_flat_ground(coman):
  # The WALK-MAN searches of 2026-12-17/18 found gaits that the bumps carried for 15 s and
  # that fell within 6 s on flat ground; with flat_trial the first of the K walks is flat.
  opt = Optimizer(coman, _cfg(coman, trials=3, flat_trial=True))
  g = opt.search_ground(opt.init())
  height = np.asarray(g.height).reshape(3, 8)
  assert np.all(height[0] == 0.0)
  np.testing.assert_allclose(height[1:], coman.gains["search.bump_height"], rtol=1e-6)
  # the bumped trials keep the phases they had without it
  plain = Optimizer(coman, _cfg(coman, trials=3)).search_ground(opt.init())
  np.testing.assert_array_equal(np.asarray(g.phase), np.asarray(plain.phase))


@pytest.mark.parametrize("kw, why", [(dict(trials=1), "one trial"),
                                     (dict(trials=2, obstacles=False), "flat ground")])
def test_a_flat_trial_without_bumps_or_a_second_trial_is_refused(coman, kw, why):
  with pytest.raises(ValueError, match=f"flat_trial needs .* with {why}"):
    Optimizer(coman, _cfg(coman, flat_trial=True, **kw))


def test_new_runs_get_the_flat_trial_where_it_applies_old_runs_do_not(coman):
  from jaxwalk.search import launch, run
  assert launch.new_config(coman, [None], trials=2).flat_trial is True
  assert launch.new_config(coman, [None], trials=1).flat_trial is False      # a sweep's default
  assert launch.new_config(coman, [None], trials=2, flat=True).flat_trial is False
  old = run.config_to_json(launch.new_config(coman, [None], trials=2))
  del old["flat_trial"]
  assert run.config_from_json(old).flat_trial is False


def test_a_generation_over_per_trial_bumps_scores_every_particle(coman):
  # One ground per walk goes through the device split with the walks (sharding.shard_batch).
  opt = Optimizer(coman, _cfg(coman, trials=2))
  s1, stats = opt.generation(opt.init())
  f = np.asarray(stats.fitness)
  assert f.shape == (2, 4) and np.all(np.isfinite(f)) and np.any(f > 0.0)
  assert int(s1.generation) == 1


def test_a_particle_is_as_far_as_its_worst_walk():
  # Two trials of four particles, trial-major: particle 1 survived once (3) and fell in stage 2
  # in the other walk, so it has not survived; the patience and target rules read this stage.
  stage = np.array([3, 3, 2, 1,
                    3, 2, 3, 1])
  np.testing.assert_array_equal(np.asarray(particle_stage(stage, 2)), [3, 2, 2, 1])
