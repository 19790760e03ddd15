"""jaxwalk progress: a run folder's state from its config, log and checkpoint names, checked
against a folder written here by hand (no search runs)."""

import json

import pytest
from typer.testing import CliRunner

from jaxwalk import cli
from jaxwalk.assembly.config import ConfigError
from jaxwalk.search import progress as P


def _row(gen, run, wall, **kw):
  row = {"generation": gen, "run": run, "wall_time": wall, "best_so_far": 100.0 + gen + run,
         "best_so_far_stage": 2, "unimproved": gen - 1, "fallen": 0.25, "status": "running",
         "stopped_by": None}
  return {**row, **kw}


def _folder(tmp_path, rows, generations=10):
  cfg = {"config": {"robot": "coman", "generations": generations,
                    "runs": [{"target_speed": 0.5, "seed": 1}, {"target_speed": 0.6, "seed": 2}]}}
  (tmp_path / "config.json").write_text(json.dumps(cfg))
  (tmp_path / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
  (tmp_path / "checkpoints" / "3").mkdir(parents=True)
  return tmp_path


def test_pace_is_the_median_of_recent_generations_and_a_resumed_generation_counts_once(tmp_path):
  rows = [_row(g, r, w) for g, w in ((1, 100.0), (2, 200.0), (3, 900.0)) for r in (0, 1)]
  rows += [_row(3, r, 300.0) for r in (0, 1)]          # generation 3 again after a resume
  p = P.read_progress(_folder(tmp_path, rows))
  assert (p["logged"], p["checkpoint"], p["left"]) == (3, 3, 7)
  assert p["wall_time"] == pytest.approx(600.0)        # 100 + 200 + 300, not the lost 900
  assert p["pace"] == pytest.approx(200.0) and p["eta"] == pytest.approx(1400.0)
  assert P.instance_rows(p) == [["0", "0.50", "running", "103.0", "2", "2", "25%"],
                                ["1", "0.60", "running", "104.0", "2", "2", "25%"]]
  assert "generation 3 of 10, checkpoint 3" in P.headline(p) and "7 left" in P.headline(p)


def test_every_instance_stopped_leaves_nothing(tmp_path):
  rows = [_row(1, r, 50.0, status="stopped", stopped_by="patience") for r in (0, 1)]
  p = P.read_progress(_folder(tmp_path, rows))
  assert p["left"] == 0 and P.instance_rows(p)[0][2] == "stopped (patience)"
  assert "left" not in P.headline(p)


def test_markdown_table_has_a_row_per_instance(tmp_path):
  p = P.read_progress(_folder(tmp_path, [_row(1, r, 10.0) for r in (0, 1)]))
  lines = P.format_table(P.instance_rows(p), markdown=True).splitlines()
  assert len(lines) == 4 and lines[2] == "| 0 | 0.50 | running | 101.0 | 2 | 0 | 25% |"


def test_bad_folders_are_named(tmp_path):
  with pytest.raises(ConfigError, match="not a run folder"):
    P.read_progress(tmp_path)
  folder = _folder(tmp_path, [_row(1, 0, 10.0)])
  (folder / "log.jsonl").write_text((folder / "log.jsonl").read_text() + "{oops\n")
  with pytest.raises(ConfigError, match="log.jsonl:2"):
    P.read_progress(folder)
  result = CliRunner().invoke(cli.app, ["progress", str(tmp_path / "nowhere")])
  assert result.exit_code != 0 and "not a run folder" in result.output
