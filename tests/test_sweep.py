"""Speed sweeps: all target speeds in one batched optimization, and the summary files."""

import csv
import json

from typer.testing import CliRunner

from conftest import DURATION
from jaxwalk import cli


def test_sweep_runs_every_speed_in_one_batch(tmp_path):
  out = tmp_path / "sw"
  res = CliRunner().invoke(cli.app, [
      "sweep", "--speeds", "0.5,0.7", "--natural", "--popsize", "4", "--generations", "1",
      "--duration", str(DURATION), "--reevaluations", "0", "--out", str(out)])
  assert res.exit_code == 0, res.output
  rows = [json.loads(l) for l in (out / "log.jsonl").read_text().splitlines()]
  assert [(r["generation"], r["target_speed"]) for r in rows] == [(1, None), (1, 0.5), (1, 0.7)]
  best = json.loads((out / "best.json").read_text())
  assert [r["target_speed"] for r in best["runs"]] == [None, 0.5, 0.7]
  with (out / "sweep.csv").open() as f:
    table = list(csv.DictReader(f))
  assert [row["target_speed"] for row in table] == ["natural", "0.5", "0.7"]
  assert (out / "sweep.png").stat().st_size > 0
