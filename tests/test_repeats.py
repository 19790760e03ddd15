"""jaxwalk repeats: which instance ships, and the mean and SD over instances (no simulation)."""

import math

import pytest

from jaxwalk.analysis import repeats as rp


def _row(k, targets, survived, cot, fell=False, speed=1.0):
  r = {key: None for key, *_ in rp.COLUMNS}
  r.update(instance=k, targets_survived=targets, survived=survived, cot=cot, fell=fell, speed=speed,
           walks=16, targets=12, failed=[], finished=True)
  return r


def test_target_conditions_are_the_issues():
  assert rp.is_target("flat 60 s") and rp.is_target("flat 90 s")
  assert rp.is_target("push +0.102 m/s") and rp.is_target("slope -2%")
  assert rp.is_target("bumps 2.2 cm (0.02 L_R)")
  assert not rp.is_target("bumps 4.4 cm (0.04 L_R)")
  assert not rp.is_target("bumps 6.6 cm (0.06 L_R)")


def test_choose_prefers_targets_then_walks_then_cot():
  rows = [_row(0, 11, 14, 8.0), _row(1, 12, 12, 12.0), _row(2, 12, 13, 15.0), _row(3, 12, 13, 9.0)]
  assert rp.choose(rows) == 3
  rows[3]["fell"] = True          # a fallen nominal walk loses the CoT tie-break
  assert rp.choose(rows) == 2
  for k, t in enumerate([4.5, 4.7, 4.6, 4.6]):   # all fall: the longest walk
    rows[k].update(fell=True, targets_survived=0, survived=0, time_walked=t)
  assert rp.choose(rows) == 1


def test_choose_passes_over_a_walk_without_strides():
  # walkman-natural-e, 2026-12-18: instances 1 and 3 both walked 60 s (11 of 15 walks, CoT
  # 9.53 and 9.56); instance 1's right foot never left the ground after 3.8 s (no strides).
  rows = [_row(1, 10, 11, 9.53), _row(3, 10, 11, 9.56)]
  rows[1]["stride_length"] = 1.408
  assert rp.choose(rows) == 1
  rows[0]["stride_length"] = 1.2      # both stride: the lower CoT again
  assert rp.choose(rows) == 0


def test_summary_is_mean_and_sample_sd():
  rows = [_row(k, 12, 16, c, speed=v) for k, (c, v) in enumerate([(6.0, 0.5), (8.0, 0.7),
                                                                   (7.0, 0.6), (9.0, 0.8)])]
  s = rp.summarize(rows)
  assert s["cot"]["mean"] == pytest.approx(7.5)
  # sample SD of 6, 7, 8, 9: sqrt(5/3)
  assert s["cot"]["sd"] == pytest.approx(math.sqrt(5.0 / 3.0))
  assert s["speed"]["mean"] == pytest.approx(0.65) and s["speed"]["n"] == 4
  assert s["hip_r"] == {"mean": None, "sd": None, "n": 0}
  text = rp.table({"instances": rows, "summary": s, "chosen": rp.choose(rows), "pushes": 8, "seed": 0})
  assert "7.50 +- 1.29" in text and "| 0 (best) |" in text


def test_a_finished_run_gives_its_reevaluated_result_despite_its_kept_checkpoint(tmp_path):
  """optimize keeps its final checkpoint; `jaxwalk best` and `repeats` must still read
  best.json (a bogus checkpoint folder here would fail any restore)."""
  import json
  import shutil
  from jaxwalk.assembly.config import ROBOTS_DIR
  from jaxwalk.search.run import snapshot_best
  src = ROBOTS_DIR.parent / "docs" / "provenance" / "atlas" / "atlas-natural"
  run = tmp_path / "run"
  run.mkdir()
  for name in ("config.json", "best.json"):
    shutil.copy(src / name, run / name)
  (run / "checkpoints" / "200").mkdir(parents=True)
  snaps = snapshot_best(run)
  best = json.loads((run / "best.json").read_text())["runs"]
  assert len(snaps) == 4
  assert [s["params"] for s in snaps] == [b["params"] for b in best]
  assert all("unfinished" not in s["note"] for s in snaps)
  assert rp.entries_of(run)[2]["seed"] == 3002


def test_choose_passes_over_an_instance_that_leans_on_a_hardware_stop():
  # WALK-MAN's walkman-natural-c, 2026-12-18: the one instance that walks took 28.9% of an
  # ankle's torque impulse from its hardware stop.
  rows = [_row(0, 12, 13, 8.0), _row(1, 11, 12, 9.0)]
  rows[0]["off_actuator"], rows[1]["off_actuator"] = 28.7, 0.0
  assert rp.leans_on_stops(rows[0]) and not rp.leans_on_stops(rows[1])
  assert rp.choose(rows) == 1
  text = rp.table({"instances": rows, "chosen": 0, "pushes": 8, "seed": 0})
  assert "| 1 (best) |" in text and "| 0 |" in text
  rows[1]["off_actuator"] = 6.0       # both lean: the better walker, marked as not shipped
  assert rp.choose(rows) == 0
  assert "| 0 (best; on a hardware stop, so not shipped) |" in rp.table(
      {"instances": rows, "pushes": 8, "seed": 0})
  rows[0]["off_actuator"] = 0.9       # under OFF_ACTUATOR_MAX (1%): a touch, not a lean
  assert rp.choose(rows) == 0


def test_off_actuator_of_a_kept_result_comes_from_its_flat_walk():
  joints = {"ankle_L": {"off_actuator_share": 0.2764}, "knee_R": {"off_actuator_share": 0.0007}}
  rows = [{"condition": "flat 60 s", "joints": joints},
          {"condition": "push +0.1 m/s", "joints": {"hip_L": {"off_actuator_share": 0.9}}}]
  assert rp.off_actuator(rows) == pytest.approx(27.64)
  kept = _row(0, 12, 13, 8.0)
  del kept["off_actuator"]
  kept["evaluate"] = rows
  assert rp.leans_on_stops(kept)
  assert rp.off_actuator([{"condition": "flat 60 s"}]) is None
