"""Patience (search/patience.py, issue 21 item 2): an instance at its final stage whose best so
far has not improved for N generations stops; the run ends when all have stopped.

The rule is tested on synthetic histories.  The run's machinery (a stopped instance frozen,
the early end, the log and best.json saying which rule stopped each, an exact resume) on one
tiny real sweep: test_sweep.py's sweep (its compiled functions, when both files run in one
session), where 3 s walks never leave stage 1, so the final-stage test is replaced by one that
always holds, and the natural-speed instances count as improving through generation FORCED
(always_final says why)."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from test_sweep import ARGS as SWEEP_ARGS, _log
from jaxwalk import cli
from jaxwalk.assembly.config import ConfigError
from jaxwalk.model import fitness
from jaxwalk.search import patience as P
from jaxwalk.search.checks import check_run_options

RUNNER = CliRunner()


def _replay(best, stages, *, has_target=True, patience=3):
  """Progress after each generation of a history of best-so-far values and stages."""
  p, before, out = P.Progress(), -math.inf, []
  for g, (b, s) in enumerate(zip(best, stages), start=1):
    p = P.update(p, improved=b > before, stage=s, generation=g, has_target=has_target,
                 patience=patience)
    before = b
    out.append(p)
  return out


def test_at_target_and_flat_for_n_generations_stops():
  best = [1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
  out = _replay(best, [4] * 7, patience=3)
  assert [p.unimproved for p in out[:5]] == [0, 0, 1, 2, 3]
  assert [p.stopped_at for p in out] == [None] * 4 + [5] * 3     # and stays stopped
  assert P.status(out[3], 4, 200) == ("running", None)
  assert P.status(out[4], 5, 200) == ("stopped", "patience")
  assert P.status(out[-1], 200, 200) == ("stopped", "patience")   # patience came first


def test_improving_or_short_of_the_final_stage_runs_on():
  rising = [float(g) for g in range(40)]
  assert all(p.stopped_at is None for p in _replay(rising, [4] * 40, patience=3))
  flat = [5.0] * 40
  # At speed stage 3 (not at its target) a flat target run goes on; a natural run's stage 3
  # is its final (CoT) stage, its stage 2 is not.
  assert _replay(flat, [3] * 40, patience=3)[-1].stopped_at is None
  assert _replay(flat, [3] * 40, has_target=False, patience=3)[-1].stopped_at == 4
  assert _replay(flat, [2] * 40, has_target=False, patience=3)[-1].stopped_at is None
  assert _replay(flat, [4] * 40, patience=0)[-1].stopped_at is None      # 0: off
  # Flat short of the target, then it reaches it: N more flat generations from there.
  best = [1.0] * 6 + [3.0] * 10
  out = _replay(best, [3] * 6 + [4] * 10, patience=3)
  assert out[-1].stopped_at == 10
  # Still running at the end of the budget: stopped by "generations".
  assert P.status(_replay(rising, [4] * 40)[-1], 40, 40) == ("stopped", "generations")


def test_final_stage_and_log_replay():
  assert fitness.at_final_stage(fitness.TARGET_STAGE, True) and not fitness.at_final_stage(3, True)
  assert fitness.at_final_stage(fitness.NATURAL_FINAL_STAGE, False)
  assert not fitness.at_final_stage(2, False)
  best, stages = [1.0, 2.0, 2.0, 3.0, 3.0, 3.0, 3.0], [2, 3, 3, 4, 4, 4, 4]
  rows = [{"generation": g, "best_so_far": b, "best_so_far_stage": s}
          for g, (b, s) in enumerate(zip(best, stages), start=1)]
  assert P.from_log(rows, True, 2) == _replay(best, stages, patience=2)[-1] == P.Progress(4, 2, 6)
  assert P.from_json(json.loads(json.dumps(P.to_json([P.Progress(4, 2, 6)])))) == [P.Progress(4, 2, 6)]


def test_option_is_checked_and_old_runs_resume_with_it_off():
  for bad in (-1, 2.5, True):
    with pytest.raises(ConfigError, match="--patience"):
      check_run_options(patience=bad)
  check_run_options(patience=0)
  res = RUNNER.invoke(cli.app, ["sweep", "--patience", "-1"])
  assert res.exit_code == 2 and "--patience -1" in res.output, res.output
  from jaxwalk.search.run import config_from_json
  old = {"robot": "coman", "runs": [{"target_speed": None, "seed": 0}]}
  assert config_from_json(old).patience == 0


# --- a real sweep ---------------------------------------------------------------------------

# test_sweep.py's sweep (6 instances: natural, 0.5, 0.7 x 2 repeats, of 4 particles), so both
# files share its compiled functions.
ARGS = SWEEP_ARGS + ["--generations", "12", "--patience", "1"]


FORCED = 4


@pytest.fixture(scope="module")
def always_final(request):
  """Every stage counts as final (3 s walks stay in stage 1), and the two natural-speed
  instances count as improving through generation FORCED.  Whether an instance of 4
  particles on 3 s walks improves in a given generation is float rounding, which differs
  between CPUs (on one with AVX-512 no instance improved in generation 2, so every one
  stopped there); with the schedule some instances run while the others stop, on any CPU."""
  mp = pytest.MonkeyPatch()
  mp.setattr(fitness, "at_final_stage", lambda stage, has_target: True)
  update = P.update

  def scheduled(p, *, improved, generation, has_target, **kw):
    improved = improved or (not has_target and generation <= FORCED)
    return update(p, improved=improved, generation=generation, has_target=has_target, **kw)

  mp.setattr(P, "update", scheduled)
  request.addfinalizer(mp.undo)


@pytest.fixture(scope="module")
def stopped(tmp_path_factory, always_final):
  out = tmp_path_factory.mktemp("patience") / "sw"
  res = RUNNER.invoke(cli.app, ARGS + ["--out", str(out)])
  assert res.exit_code == 0, res.output
  return out, res.output


def test_flat_instances_stop_and_the_run_ends_when_all_have(stopped):
  folder, output = stopped
  rows = _log(folder)
  last = rows[-1]["generation"]
  assert last < 12 and "every instance stopped by patience" in output, output
  for run in range(6):
    mine = [r for r in rows if r["run"] == run]
    stop = next(r["generation"] for r in mine if r["status"] == "stopped")
    for r in mine:
      improved = r["unimproved"] == 0
      # Running while it improves; stopped after its first flat generation (patience 1);
      # from then on its best so far is frozen.
      assert (r["status"], r["stopped_by"]) == (("running", None) if r["generation"] < stop
                                                else ("stopped", "patience"))
      assert improved == (r["generation"] < stop)
      if r["generation"] >= stop:
        assert r["best_so_far"] == mine[stop - 2]["best_so_far"]
      # It walked the generation it stopped in, none after (optimizer.generation).
      walked = r["generation"] <= stop
      assert all((r[k] is not None) == walked for k in ("best_fitness", "fallen", "best_time")), r
  # The natural instances improved (by the schedule) through generation FORCED and ran on
  # past it: the rule is not a timer.
  for run in (0, 1):
    mine = [r for r in rows if r["run"] == run]
    assert mine[0]["target_speed"] is None
    assert all(r["status"] == "running" for r in mine if r["generation"] <= FORCED)
  best = json.loads((folder / "best.json").read_text())["runs"]
  by_run = {r: next(x["generation"] for x in rows if x["run"] == r and x["status"] == "stopped")
            for r in range(6)}
  assert [(b["stopped_by"], b["stopped_at"], b["generations"]) for b in best] == \
      [("patience", by_run[r], last) for r in range(6)]
  summary = json.loads((folder / "summary.json").read_text())
  assert summary["patience"] == 1
  assert [i["stopped_by"] for i in summary["instances"]] == ["patience"] * 6


def test_a_stopped_instance_is_frozen(stopped, coman):
  from jaxwalk.search.optimizer import Optimizer
  from jaxwalk.search.run import config_from_json
  folder, _ = stopped
  cfg = config_from_json(json.loads((folder / "config.json").read_text())["config"])
  opt = Optimizer.shared(coman, cfg)         # the sweep's compiled functions
  s0 = opt.init()
  active = np.array([False, True, True, True, True, False])
  s1, stats = opt.generation(s0, active)
  # A stopped instance's particles do not walk: their walks end before the first step.
  t = np.asarray(stats.best_time)
  assert np.all(t[~active] == 0.0) and np.all(t[active] > 0.0), t
  for a, b in zip(jax_leaves(s0.es) + [s0.key, s0.best_u, s0.best_fitness],
                  jax_leaves(s1.es) + [s1.key, s1.best_u, s1.best_fitness]):
    a, b = np.asarray(a), np.asarray(b)
    assert np.array_equal(a[~active], b[~active], equal_nan=True)   # (evosax starts some at nan)
  assert not np.array_equal(np.asarray(s0.es.mean)[active], np.asarray(s1.es.mean)[active])
  assert np.all(np.isfinite(np.asarray(s1.best_fitness)[active]))


def jax_leaves(tree):
  import jax
  return jax.tree_util.tree_leaves(tree)


def test_stopped_then_resumed_is_bit_identical(stopped, tmp_path):
  folder, _ = stopped
  other = tmp_path / "sw"
  # Stop after the generation in which the first target instance stopped, while the
  # natural ones (improving by the schedule) still run.
  first = min(r["generation"] for r in _log(folder) if r["status"] == "stopped")
  assert first <= FORCED
  res = RUNNER.invoke(cli.app, ARGS + ["--stop-after", str(first), "--out", str(other)])
  assert res.exit_code == 0 and "continue with --resume" in res.output, res.output
  assert {r["status"] for r in _log(other) if r["generation"] == first} == {"running", "stopped"}
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(other), "--patience", "2"])
  assert res.exit_code == 2 and "--patience" in res.output          # the run keeps its own
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(other)])
  assert res.exit_code == 0, res.output
  assert _log(other) == _log(folder)
  a = json.loads((folder / "best.json").read_text())["runs"]
  b = json.loads((other / "best.json").read_text())["runs"]
  assert [(r["params"], r["stopped_by"], r["stopped_at"]) for r in a] == \
      [(r["params"], r["stopped_by"], r["stopped_at"]) for r in b]
