"""jaxwalk progress: a run folder's state from its config, log and checkpoint names, checked
against folders written here by hand (no search runs)."""

import json

import pytest
from typer.testing import CliRunner

from jaxwalk import cli
from jaxwalk.assembly.config import ConfigError
from jaxwalk.search import progress as P


def _row(gen, run, wall, **kw):
  row = {"generation": gen, "run": run, "wall_time": wall, "best_so_far": 100.0 + gen + run,
         "best_so_far_stage": 2, "unimproved": gen - 1, "fallen": 0.25, "status": "running",
         "stopped_by": None, "best_speed": 0.7125, "best_time": 60.0}
  return {**row, **kw}


def _folder(path, rows, generations=10, checkpoint=3):
  path.mkdir(parents=True, exist_ok=True)
  cfg = {"config": {"robot": "coman", "generations": generations,
                    "runs": [{"target_speed": 0.5, "seed": 1}, {"target_speed": 0.6, "seed": 2}]}}
  (path / "config.json").write_text(json.dumps(cfg))
  (path / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
  (path / "checkpoints" / str(checkpoint)).mkdir(parents=True)
  return path


def _three(walls=(100.0, 200.0, 400.0)):
  return [_row(g, r, w) for g, w in enumerate(walls, 1) for r in (0, 1)]


def test_pace_is_the_median_of_recent_generations(tmp_path):
  p = P.read_progress(_folder(tmp_path, _three()))
  assert (p["logged"], p["checkpoint"], p["left"]) == (3, 3, 7)
  assert p["wall_time"] == pytest.approx(700.0)
  assert p["pace"] == pytest.approx(200.0) and p["eta"] == pytest.approx(1400.0)
  assert P.instance_rows(p) == [["0", "0.50", "running", "103.0", "2", "2", "25%", "0.713, 60.0"],
                                ["1", "0.60", "running", "104.0", "2", "2", "25%", "0.713, 60.0"]]
  assert "generation 3 of 10, checkpoint 3" in P.headline(p) and "7 left" in P.headline(p)


def test_a_line_cut_short_ends_the_log(tmp_path):
  folder = _folder(tmp_path, _three())
  (folder / "log.jsonl").write_text((folder / "log.jsonl").read_text() + '{"generation": 4, "ru')
  p = P.read_progress(folder)
  assert p["logged"] == 3 and p["cut_at_line"] == 7 and "cut short at line 7" in P.headline(p)


def test_a_kept_run_reads_its_gzipped_log_the_same(tmp_path):
  import gzip
  folder = _folder(tmp_path, _three())
  log = folder / "log.jsonl"
  (folder / "log.jsonl.gz").write_bytes(gzip.compress(log.read_bytes()))
  log.unlink()
  p = P.read_progress(folder)
  assert (p["logged"], p["left"]) == (3, 7) and p["pace"] == pytest.approx(200.0)


def test_a_kept_run_resumed_goes_on_with_its_gzipped_log_unpacked(tmp_path):
  # A run kept in docs/provenance/ given more generations: the rows its checkpoint covers
  # (generations 1-2 here) come back from LOG.gz, which becomes LOG again, not a second log.
  import gzip
  from jaxwalk.search.run import _truncate_log
  folder = _folder(tmp_path, _three())
  log = folder / "log.jsonl"
  (folder / "log.jsonl.gz").write_bytes(gzip.compress(log.read_bytes()))
  log.unlink()
  rows = _truncate_log(log, 2, 2)
  assert [[r["generation"] for r in run] for run in rows] == [[1, 2], [1, 2]]
  assert log.exists() and not (folder / "log.jsonl.gz").exists()
  assert P.read_progress(folder)["logged"] == 2


def test_every_instance_stopped_leaves_nothing(tmp_path):
  rows = [_row(1, r, 50.0, status="stopped", stopped_by="patience") for r in (0, 1)]
  p = P.read_progress(_folder(tmp_path, rows))
  assert p["left"] == 0 and P.instance_rows(p)[0][2] == "stopped (patience)"
  assert "left" not in P.headline(p)


def test_a_stopped_instance_shows_the_last_generation_it_walked(tmp_path):
  # Instance 0 stopped in generation 2; from generation 3 on it walks none (its rows' walk
  # fields are None, run._stats_rows), and the table shows generation 2's walks.
  walked = dict(fallen=0.5, best_speed=0.55, best_time=30.0)
  none = dict.fromkeys(("fallen", "best_speed", "best_time", "best_fitness"))
  rows = [_row(1, 0, 10.0), _row(1, 1, 10.0),
          _row(2, 0, 10.0, status="stopped", stopped_by="patience", **walked), _row(2, 1, 10.0),
          _row(3, 0, 10.0, status="stopped", stopped_by="patience", **none), _row(3, 1, 10.0)]
  p = P.read_progress(_folder(tmp_path, rows))
  assert P.instance_rows(p)[0][2:] == ["stopped (patience)", "103.0", "2", "2", "50%", "0.550, 30.0"]
  assert P.instance_rows(p)[1][6:] == ["25%", "0.713, 60.0"]


def test_finished_unless_resumed_past_its_end(tmp_path):
  folder = _folder(tmp_path, _three(), generations=3)
  (folder / "best.json").write_text(json.dumps({"runs": [{"generations": 3}, {"generations": 3}]}))
  p = P.read_progress(folder)
  assert p["finished"] == 3 and p["left"] == 0 and P.instance_rows(p)[1][2] == "finished"
  more = _folder(tmp_path / "more", _three() + [_row(4, r, 100.0) for r in (0, 1)],
                 generations=20, checkpoint=4)
  (more / "best.json").write_text((folder / "best.json").read_text())
  p = P.read_progress(more)                    # --resume --generations 20 after the end at 3
  assert p["finished"] is None and p["left"] == 16 and P.instance_rows(p)[0][2] == "running"


def test_markdown_table_has_a_row_per_instance(tmp_path):
  p = P.read_progress(_folder(tmp_path, [_row(1, r, 10.0) for r in (0, 1)]))
  lines = P.format_table(P.instance_rows(p), markdown=True).splitlines()
  assert len(lines) == 4 and lines[2] == "| 0 | 0.50 | running | 101.0 | 2 | 0 | 25% | 0.713, 60.0 |"


def test_bad_folders_are_named_and_the_others_still_printed(tmp_path):
  with pytest.raises(ConfigError, match="not a run folder"):
    P.read_progress(tmp_path)
  good = _folder(tmp_path / "good", _three())
  result = CliRunner().invoke(cli.app, ["progress", str(tmp_path / "nowhere"), str(good)])
  assert result.exit_code == 2
  assert "not a run folder" in result.output and "generation 3 of 10" in result.output
