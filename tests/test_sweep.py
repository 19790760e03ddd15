"""Speed sweeps: independent instances at every (target speed, repeat) in one batched
optimization, the per-speed summary, the folder layout, resume and report --compare.

One tiny real sweep (3 speeds x 2 repeats x 4 particles, 2 generations of 3 s walks) is run
once for the module; a second, stopped and resumed, reuses its compiled functions."""

import csv
import json
import math
import shutil
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import DURATION
from jaxwalk import cli
from jaxwalk.search import sweep as S
from jaxwalk.assembly.params import load_params_file

RUNNER = CliRunner()
ARGS = ["sweep", "--speeds", "0.5,0.7", "--natural", "--repeats", "2", "--popsize", "4",
        "--duration", str(DURATION), "--reevaluations", "1", "--sigma", "0.05"]
TARGETS = [None, None, 0.5, 0.5, 0.7, 0.7]


def _log(folder):
  rows = [json.loads(l) for l in (folder / "log.jsonl").read_text().splitlines()]
  for r in rows:
    r.pop("wall_time")
    r.pop("compile_time")
  return rows


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
  out = tmp_path_factory.mktemp("sweep") / "sw"
  res = RUNNER.invoke(cli.app, ARGS + ["--generations", "2", "--out", str(out)])
  assert res.exit_code == 0, res.output
  return out, res.output


def test_every_instance_has_its_own_seed_in_one_batch(finished):
  folder, output = finished
  rows = _log(folder)
  assert [(r["generation"], r["target_speed"], r["seed"]) for r in rows] == \
      [(g, t, k) for g in (1, 2) for k, t in enumerate(TARGETS)]
  assert "6 instances (3 speeds x 2 repeats) x 4 particles in one batch over 1 device(s)" in output
  # From 5 instances on, one progress line per generation summarizes them all.
  lines = [l for l in output.splitlines() if l.startswith("gen ")]
  assert len(lines) == 2 and all("6 instances" in l and "at target 0/4" in l for l in lines), output


def test_summary_per_target_speed(finished, coman):
  folder, output = finished
  data = json.loads((folder / "summary.json").read_text())
  assert [r["target_speed"] for r in data["speeds"]] == [None, 0.5, 0.7]
  assert [r["repeats"] for r in data["speeds"]] == [2, 2, 2]
  assert [r["seeds"] for r in data["speeds"]] == [[0, 1], [2, 3], [4, 5]]
  assert data["speeds"][0]["reached"] is None
  best = json.loads((folder / "best.json").read_text())["runs"]
  for row in data["speeds"][1:]:
    group = [b for b in best if b["target_speed"] == row["target_speed"]]
    speeds = [b["metrics"]["average_speed"] for b in group]
    strides = {(i["target_speed"], i["seed"]): i["n_strides"] for i in data["instances"]}
    assert row["reached"] == sum(not b["metrics"]["fell"] and abs(v - row["target_speed"]) < 0.05
                                 and strides[b["target_speed"], b["seed"]] >= 1
                                 for b, v in zip(group, speeds))
    assert row["speed"]["mean"] == pytest.approx(np.mean(speeds))
    assert row["speed"]["sd"] == pytest.approx(np.std(speeds, ddof=1))
    # Human scale (model.md §12): V_H = V_R / sqrt(l), l = 0.52 m / 1 m.
    hs = row["human_scale"]
    assert hs["target_speed"] == pytest.approx(row["target_speed"] / math.sqrt(0.52))
    assert hs["speed"]["mean"] == pytest.approx(row["speed"]["mean"] / math.sqrt(0.52))
  assert len(data["instances"]) == 6
  with (folder / "summary.csv").open() as f:
    table = list(csv.DictReader(f))
  assert [r["target_speed"] for r in table] == ["natural", "0.5", "0.7"]
  assert set(S.SUMMARY_COLUMNS) == set(table[0])
  with (folder / "instances.csv").open() as f:
    assert len(list(csv.DictReader(f))) == 6
  assert "reached" in output and "0/2" in output       # the table printed at the end


def test_layout_best_files_and_pruned_checkpoints(finished, coman):
  folder, _ = finished
  for name in ("config.json", "log.jsonl", "best.json", "summary.json", "summary.csv",
               "instances.csv", "speed.png", "cot.png", "stride.png"):
    assert (folder / name).is_file() and (folder / name).stat().st_size > 0, name
  names = sorted(p.name for p in (folder / "best").iterdir())
  assert names == sorted(["natural-s0.json", "natural-s1.json", "0.5-s2.json", "0.5-s3.json",
                          "0.7-s4.json", "0.7-s5.json"])
  runs = json.loads((folder / "best.json").read_text())["runs"]
  for run in runs:
    path = folder / "best" / f"{S.instance_name(run['target_speed'], run['seed'])}.json"
    entry = json.loads(path.read_text())
    assert entry["params"] == run["params"] and {"strides", "reached"} <= set(entry)
    assert list(load_params_file(path, coman.space)) == list(run["params"].values())
  assert not (folder / "checkpoints").exists() and not (folder / "checkpoints.pruning").exists()


def test_results_md_reads_the_finished_sweep(finished, tmp_path):
  """docs/results.md's sweeps section (analysis/results.py) from this sweep's summary.json:
  one row per speed with its repeats reached, human-scale target V_R / sqrt(0.52), and the
  robots without a finished sweep named."""
  import shutil
  from jaxwalk.analysis import results as res
  folder, _ = finished
  root = tmp_path / "sweeps"
  shutil.copytree(folder, root / "coman" / "sw")
  text = res.sweeps_section(["coman", "nao"], root, links_from=tmp_path / "docs")
  runs = json.loads((folder / "best.json").read_text())["runs"]
  rows = [l for l in text.splitlines() if l.startswith("| ") and not l.startswith("| target")]
  assert [r.split(" | ")[0] for r in rows] == \
      ["| natural", f"| 0.5 ({0.5 / math.sqrt(0.52):.2f})", f"| 0.7 ({0.7 / math.sqrt(0.52):.2f})"]
  strides = {(i["target_speed"], i["seed"]): i["n_strides"]
             for i in json.loads((folder / "summary.json").read_text())["instances"]}
  for row, target in zip(rows[1:], (0.5, 0.7)):
    hit = sum(not r["metrics"]["fell"] and abs(r["metrics"]["average_speed"] - target) < 0.05
              and strides[target, r["seed"]] >= 1 for r in runs if r["target_speed"] == target)
    assert row.split(" | ")[1] == f"{hit} of 2"
  assert "2 generations" in text and "No finished sweep yet of: nao " in text
  assert "target speeds reached in at least 2 of their repeats" in text     # 2 repeats here
  # plots linked from the markdown's own folder
  links = [l[l.index("](") + 2:-1] for l in text.splitlines() if l.startswith("![")]
  assert links == [f"../sweeps/coman/sw/{p}.png" for p in ("speed", "cot", "stride")]
  text = res.sweeps_section(["coman"], root, links_from=root / "coman" / "sw")
  assert [l[l.index("](") + 2:-1] for l in text.splitlines() if l.startswith("![")][0] == "speed.png"
  # the sweeps side by side on the human scale, once `report --compare` has written them
  (root / "human-scale").mkdir()
  (root / "human-scale" / "sweeps_human_scale.png").write_bytes(b"png")
  text = res.sweeps_section(["coman"], root, links_from=tmp_path / "docs")
  assert [l[l.index("](") + 2:-1] for l in text.splitlines() if l.startswith("![")][-1] == \
      "../sweeps/human-scale/sweeps_human_scale.png"


def test_finished_sweep_resume_says_so(finished):
  folder, _ = finished
  before = (folder / "config.json").read_text()
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(folder)])
  assert res.exit_code == 0 and "is finished (generation 2)" in res.output, res.output
  assert (folder / "config.json").read_text() == before
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(folder), "--generations", "5"])
  lines = res.output.strip().splitlines()
  assert res.exit_code == 2 and len(lines) == 1 and "kept no checkpoint" in lines[0], res.output



def test_plots_missing_where_the_sweep_finished_are_drawn_on_resume(finished, tmp_path, monkeypatch):
  # The GPU machine has no matplotlib: a sweep ending there writes its summary and best files
  # but no plots, and `jaxwalk sweep --resume` here draws them from summary.json.
  from jaxwalk.search import sweep as sweep_mod
  folder = tmp_path / "sw"
  shutil.copytree(finished[0], folder)
  data = json.loads((folder / "summary.json").read_text())
  for name in sweep_mod.PLOTS:
    (folder / name).unlink()
  with monkeypatch.context() as m:
    m.setitem(sys.modules, "matplotlib", None)
    m.setitem(sys.modules, "matplotlib.pyplot", None)
    assert sweep_mod.draw_plots(folder, data) is False
  assert sweep_mod.missing_plots(folder) == list(sweep_mod.PLOTS)
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(folder)])
  assert res.exit_code == 0 and "drew speed.png" in res.output, res.output
  assert sweep_mod.missing_plots(folder) == []
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(folder)])
  assert res.exit_code == 0 and "drew" not in res.output and "is finished" in res.output

def test_best_of_a_finished_sweep(finished, tmp_path):
  folder, _ = finished
  res = RUNNER.invoke(cli.app, ["best", str(folder), "--run", "3", "--out", str(tmp_path / "b.json")])
  assert res.exit_code == 0, res.output
  snap = json.loads((tmp_path / "b.json").read_text())
  entry = json.loads((folder / "best" / "0.5-s3.json").read_text())
  assert snap["params"] == entry["params"] and snap["generation"] == 2
  res = RUNNER.invoke(cli.app, ["best", str(folder), "--run", "3", "--mean"])
  assert res.exit_code == 0 and json.loads(res.output)["params"] == entry["candidates"]["cma_mean"]


def test_report_compare_takes_a_sweep(finished, tmp_path):
  folder, _ = finished
  rows = cli._compare_entries(str(folder))
  assert [label.split(": ")[1].split(" (")[0] for label, _, _ in rows] == \
      ["coman natural", "coman v=0.5", "coman v=0.7"]
  res = RUNNER.invoke(cli.app, ["report", str(folder)])
  assert res.exit_code == 2 and "is a sweep" in res.output, res.output
  res = RUNNER.invoke(cli.app, ["report", "mid", "--compare", str(folder), "--duration", str(DURATION),
                                "--no-video", "--out", str(tmp_path / "r")])
  assert res.exit_code == 0, res.output
  entries = json.loads((tmp_path / "r" / "comparison.json").read_text())
  assert [e["title"] for e in entries] == ["mid"] + [label for label, _, _ in rows]
  # the sweep itself on the human scale (Fig. 5.26b/d/f), drawn from its summary
  assert (tmp_path / "r" / "sweeps_human_scale.png").stat().st_size > 0
  assert "sweeps_human_scale.png" in (tmp_path / "r" / "index.html").read_text()


def test_human_series_by_hand(finished):
  """Human scale (model.md §12): V_H = V_R / sqrt(l), L_H = L_R / l, T_H = T_R / sqrt(l), l = 0.52."""
  folder, _ = finished
  data = json.loads((folder / "summary.json").read_text())
  t, mean, sd = S.human_series(data, "speed")
  assert t == pytest.approx([0.5 / math.sqrt(0.52), 0.7 / math.sqrt(0.52)])
  rows = data["speeds"][1:]
  assert mean == pytest.approx([r["speed"]["mean"] / math.sqrt(0.52) for r in rows])
  for key, f in (("stride_length", 1 / 0.52), ("stride_period", 1 / math.sqrt(0.52))):
    _, mean, _ = S.human_series(data, key)
    want = [np.nan if r[key]["mean"] is None else r[key]["mean"] * f for r in rows]
    np.testing.assert_allclose(mean, want, rtol=1e-9)


def test_stopped_sweep_resumes_to_the_same_result(finished, tmp_path):
  folder, _ = finished
  other = tmp_path / "sw"
  res = RUNNER.invoke(cli.app, ARGS + ["--generations", "2", "--stop-after", "1", "--out", str(other)])
  assert res.exit_code == 0 and "continue with --resume" in res.output, res.output
  assert (other / "checkpoints" / "1").is_dir() and not (other / "summary.json").exists()
  res = RUNNER.invoke(cli.app, ["sweep", "--resume", str(other)])
  assert res.exit_code == 0, res.output
  assert _log(other) == _log(folder)
  a = json.loads((folder / "best.json").read_text())["runs"]
  b = json.loads((other / "best.json").read_text())["runs"]
  assert [r["params"] for r in a] == [r["params"] for r in b]
  assert not (other / "checkpoints").exists()


# --- without rollouts ---------------------------------------------------------------------

def _result(target, seed, speed, fell=False, cot=8.0, score=250.0):
  metrics = {"distance": 10.0, "time_walked": 60.0, "average_speed": speed,
             "cost_of_transport": cot, "fitness": score, "stage": 4, "steps": 0, "fell": fell}
  return {"robot": "coman", "params": {}, "metrics": metrics, "reevaluations": [metrics],
          "selection": {"chosen": "cma_mean", "scores": {"cma_mean": score, "best_so_far": 0.0}},
          "target_speed": target, "seed": seed, "generations": 200, "popsize": 100,
          "duration": 60.0}


def test_summary_statistics_and_plots(coman, tmp_path):
  results = [_result(0.5, 0, 0.52), _result(0.5, 1, 0.56), _result(0.5, 2, 0.47, fell=True),
             _result(0.6, 3, 0.61, cot=None), _result(None, 4, 0.9), _result(0.6, 5, 0.6, cot=None, score=300.0)]
  no_stride = {"stride_length": None, "stride_period": None, "n_strides": 0}
  strides = [{"stride_length": 1.0, "stride_period": 1.2, "n_strides": 9},
             {"stride_length": 1.2, "stride_period": 1.4, "n_strides": 9},
             no_stride,
             {"stride_length": 1.1, "stride_period": 1.3, "n_strides": 9},
             {"stride_length": 1.3, "stride_period": 1.2, "n_strides": 9},
             no_stride]
  data = S.summarize(coman, results, strides)
  by = {r["target_speed"]: r for r in data["speeds"]}
  assert list(by) == [0.5, 0.6, None]
  # 0.52 is within v_margin 0.05 of 0.5; 0.56 is not; 0.47 fell.  Seed 5 walks 0.6 m/s at
  # 0.6 without a stride: not reached.
  assert by[0.5]["reached"] == 1 and by[0.5]["fell"] == 1 and by[0.6]["reached"] == 1
  assert [i["reached"] for i in data["instances"]] == [True, False, False, True, None, False]
  assert by[0.5]["stride_length"] == {"mean": pytest.approx(1.1), "n": 2,
                                      "sd": pytest.approx(np.std([1.0, 1.2], ddof=1))}
  assert by[0.6]["cost_of_transport"] == {"mean": None, "sd": None, "n": 0}
  assert by[0.6]["speed"]["sd"] == pytest.approx(np.std([0.61, 0.6], ddof=1))
  l = 0.52
  assert by[0.5]["human_scale"]["stride_length"]["mean"] == pytest.approx(1.1 / l)
  assert by[0.5]["human_scale"]["stride_period"]["mean"] == pytest.approx(1.3 / math.sqrt(l))
  assert by[None]["reached"] is None
  S.plot_summary(tmp_path, data)
  for name in ("speed.png", "cot.png", "stride.png"):
    assert (tmp_path / name).stat().st_size > 0
  # report --compare's pick per speed: the repeat that reached its target, then the best score
  # (seed 5's 300 loses to seed 3's 250: no stride).
  (tmp_path / "best.json").write_text(json.dumps({"runs": results}))
  (tmp_path / "summary.json").write_text(json.dumps(data))
  picks = S.representatives(tmp_path)
  assert [(p["target_speed"], p["seed"]) for _, p in picks] == [(0.5, 0), (0.6, 3), (None, 4)]


def test_resummarize_a_summary_of_an_older_definition(coman, tmp_path):
  """A finished sweep whose summary counted a stride-less walk as reached is summarized anew
  from its own files, with the v_margin and scale it recorded (not today's robot)."""
  results = [_result(0.5, 0, 0.51), _result(0.5, 1, 0.505), _result(0.7, 2, 0.67)]
  strides = [{"stride_length": 1.0, "stride_period": 1.2, "n_strides": 9},
             {"stride_length": None, "stride_period": None, "n_strides": 0},
             {"stride_length": 1.2, "stride_period": 1.1, "n_strides": 12}]
  data = S.summarize(coman, results, strides)
  data["v_margin"] = 0.02      # as if judged with another margin: 0.67 is off 0.7 (CoMan's 0.05 not)
  data["scale"]["speed"] = 0.5
  data["reached_definition"] = "nominal walk did not fall and |average speed - target| < v_margin"
  for inst in data["instances"]:
    inst["reached"] = True
  (tmp_path / "best").mkdir()
  for res, st, inst in zip(results, strides, data["instances"]):
    (tmp_path / inst["best_file"]).write_text(json.dumps(dict(res, strides=st, reached=True)))
  (tmp_path / "best.json").write_text(json.dumps({"runs": results}))
  (tmp_path / "summary.json").write_text(json.dumps(data))
  new = S.resummarize(tmp_path)
  assert [i["reached"] for i in new["instances"]] == [True, False, False]
  assert new["v_margin"] == 0.02 and new["reached_definition"] == S.REACHED_DEFINITION
  assert new["speeds"][0]["human_scale"]["speed"]["mean"] == pytest.approx(0.5075 / 0.5)
  assert json.loads((tmp_path / "summary.json").read_text())["speeds"][0]["reached"] == 1
  assert json.loads((tmp_path / "best" / "0.5-s1.json").read_text())["reached"] is False
  assert (tmp_path / "instances.csv").read_text().count("false") >= 1
  assert S.resummarize(tmp_path) is None          # up to date: nothing rewritten


def test_default_names():
  assert S.default_name([0.5, 0.6, 0.7, 0.8, 0.9], natural=False, repeats=4, seed=0) == "v0.5-0.9-r4"
  assert S.default_name([0.6, 0.85, 1.1], natural=False, repeats=4, seed=0) == "v0.6-1.1-step0.25-r4"
  assert S.default_name([0.5, 0.7], natural=True, repeats=2, seed=3) == "natural+v0.5_0.7-r2-s3"
  assert S.default_name([0.8], natural=False, repeats=1, seed=0) == "v0.8-r1"
  assert S.instance_name(None, 4) == "natural-s4" and S.instance_name(0.55, 1) == "0.55-s1"


def test_generation_summary_counts_instances_at_target():
  row = lambda t, so_far, best, stage: {"generation": 7, "target_speed": t, "best_so_far": so_far,
                                        "best_so_far_stage": stage, "best_fitness": best,
                                        "fallen": 0.5, "wall_time": 1.0}
  # At target is the best so far's stage (4), not a fitness threshold: NAO's swing-knee
  # factor halves a stage-4 fitness at worst (the last row).
  s = S.generation_summary([row(None, 350.0, 350.0, 3), row(0.5, 310.0, 305.0, 4),
                            row(0.5, 290.0, 250.0, 3), row(0.6, 180.0, 120.0, 4)])
  assert (s["at_target"], s["with_target"], s["instances"]) == (2, 3, 4)
  assert s["best"] == 350.0 and s["median"] == pytest.approx(277.5) and s["best_so_far"] == 350.0
