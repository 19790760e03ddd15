"""Bad input: robot folders, config files, parameter files and speed ranges."""

import json
import pathlib
import shutil

import pytest
from typer.testing import CliRunner

from conftest import DURATION
from jaxwalk import cli
from jaxwalk.config import ROBOTS_DIR, ConfigError, load_robot_config
from jaxwalk.params import load_params_file, space

RUNNER = CliRunner()


def _copy_coman(tmp_path, edit=None):
  dst = tmp_path / "bot"
  shutil.copytree(ROBOTS_DIR / "coman", dst, ignore=shutil.ignore_patterns("params"))
  if edit:
    p = dst / "robot.toml"
    p.write_text(edit(p.read_text()))
  return dst


def test_robot_by_name_and_by_path(tmp_path):
  assert load_robot_config("coman").name == "coman"
  assert load_robot_config(_copy_coman(tmp_path)).name == "coman"


def test_unknown_robot():
  with pytest.raises(ConfigError, match="unknown robot 'nao'"):
    load_robot_config("nao")


def test_missing_field_is_named(tmp_path):
  folder = _copy_coman(tmp_path, lambda t: t.replace("k_z = 81500.0\n", ""))
  with pytest.raises(ConfigError, match=r"\[contact\]: k_z: missing field"):
    load_robot_config(folder)


def test_wrong_type_and_bad_interval(tmp_path):
  folder = _copy_coman(tmp_path, lambda t: t.replace("mu = 0.8", 'mu = "slippery"'))
  with pytest.raises(ConfigError, match="mu: must be a number"):
    load_robot_config(folder)
  folder = _copy_coman(tmp_path / "b", lambda t: t.replace("x_ref_end = [0.0, 0.08]", "x_ref_end = [0.08, 0.0]"))
  with pytest.raises(ConfigError, match="x_ref_end: lower bound"):
    load_robot_config(folder)


def test_broken_toml(tmp_path):
  folder = _copy_coman(tmp_path, lambda t: t + "\n[[[\n")
  with pytest.raises(ConfigError, match="not valid TOML"):
    load_robot_config(folder)


def test_params_files(tmp_path):
  ps = space(load_robot_config("coman"))
  good = tmp_path / "p.json"
  good.write_text(json.dumps({"params": dict(zip(ps.names, ps.mid.tolist()))}))
  assert list(load_params_file(good, ps)) == list(ps.mid)
  bad = tmp_path / "bad.json"
  bad.write_text("{not json")
  with pytest.raises(ConfigError, match="not valid JSON"):
    load_params_file(bad, ps)
  short = tmp_path / "short.json"
  short.write_text(json.dumps({"params": dict(zip(ps.names[:-1], ps.mid.tolist()))}))
  with pytest.raises(ConfigError, match="missing x_ref_end"):
    load_params_file(short, ps)
  with pytest.raises(ConfigError, match="cannot read"):
    load_params_file(tmp_path / "absent.json", ps)


@pytest.mark.parametrize("args, message", [
    (["rollout", "--robot", "nao"], "unknown robot 'nao'"),
    (["rollout", "--params", "__FILE__"], "not valid JSON"),
    (["rollout", "--params", "__SHORT__"], "expected 20 parameters"),
    (["rollout", "--params", "__OUTSIDE__"], "outside its bounds"),
    (["sweep", "--speeds", "0.9:0.5"], "runs backwards"),
    (["sweep", "--speeds", "0.5:0.9:0"], "step must be positive"),
    (["sweep", "--speeds", "fast"], "expected LOW:HIGH"),
    (["optimize", "--duration", "1"], "longer than"),
    (["optimize", "--resume", "__NOTARUN__"], "not a run folder"),
])
def test_cli_errors_are_one_line_with_exit_code_2(tmp_path, args, message):
  ps = space(load_robot_config("coman"))
  files = {"__FILE__": tmp_path / "x.json", "__SHORT__": tmp_path / "s.json",
           "__OUTSIDE__": tmp_path / "o.json", "__NOTARUN__": tmp_path / "empty"}
  files["__FILE__"].write_text("[1, 2,")
  files["__SHORT__"].write_text("[1, 2]")
  outside = ps.mid.copy()
  outside[0] = 5.0
  files["__OUTSIDE__"].write_text(json.dumps(outside.tolist()))
  files["__NOTARUN__"].mkdir()
  args = [str(files.get(a, a)) for a in args]
  result = RUNNER.invoke(cli.app, args)
  assert result.exit_code == 2, result.output
  lines = [l for l in result.output.strip().splitlines() if l]
  assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], result.output
  assert "Traceback" not in result.output


def test_speed_parser():
  assert cli.parse_speeds("0.5:0.9") == [0.5, 0.6, 0.7, 0.8, 0.9]
  assert cli.parse_speeds("0.6:1.1:0.25") == pytest.approx([0.6, 0.85, 1.1])
  assert cli.parse_speeds("0.8") == [0.8]
  with pytest.raises(ConfigError, match="not reached"):
    cli.parse_speeds("0.5:0.9:0.3")


def test_cli_rollout_json():
  result = RUNNER.invoke(cli.app, ["rollout", "--params", "mid", "--duration", str(DURATION), "--json"])
  assert result.exit_code == 0, result.output
  out = json.loads(result.output.strip().splitlines()[-1])
  assert set(out) == {"distance", "time_walked", "average_speed", "cost_of_transport", "fitness",
                      "stage", "steps", "fell"}
