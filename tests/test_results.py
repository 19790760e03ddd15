"""jaxwalk results: the thesis's figures come from each robot's robot.toml (checked against
docs/model.md §12's table by hand), a bad [thesis] table is a one-line error, and --only keeps
the other robots' sections of an existing file (no simulation)."""

import pathlib
import shutil

import pytest

from jaxwalk.analysis import results as res
from jaxwalk.assembly.config import ROBOTS_DIR, ConfigError


@pytest.mark.parametrize("name, speed, cot, stride, period, target", [
    ("nao", "0.45", "~20", "-", "0.97", 20.0),
    ("coman", "~0.8", "~6", "-", "1.19", 6.0),
    ("walkman", "0.8 (0.95)", "~10", "1.4 (1.9)", "1.73 (1.87)", 10.0),
    ("atlas", "1.05 (0.95)", "~7", "1.65 (1.55)", "1.52 (1.64)", 7.0),
])
def test_thesis_figures_are_model_md_section_12(name, speed, cot, stride, period, target):
  t = res.thesis_figures(name)
  assert (t["speed"], t["cost_of_transport"], t["stride_length"], t["stride_period"]) == \
      (speed, cot, stride, period)
  assert t["cot_target"] == target


def _robot_copy(tmp_path, thesis: str) -> pathlib.Path:
  folder = tmp_path / "bot"
  shutil.copytree(ROBOTS_DIR / "coman", folder, ignore=shutil.ignore_patterns("params"))
  toml = folder / "robot.toml"
  text = toml.read_text()
  toml.write_text(text[:text.index("[thesis]")] + thesis)
  return folder


def test_a_robot_without_thesis_figures_prints_dashes(tmp_path):
  t = res.thesis_figures(str(_robot_copy(tmp_path, "")))
  assert t == {"speed": "-", "cost_of_transport": "-", "stride_length": "-", "stride_period": "-",
               "cot_target": None}


@pytest.mark.parametrize("table, message", [
    ('[thesis]\nspeed = 0.8\n', "speed: expected the thesis's figure as text"),
    ('[thesis]\ncot_target = -6\n', "cot_target: expected a positive number"),
    ('[thesis]\ncot_target = "six"\n', "cot_target: expected a positive number"),
])
def test_a_bad_thesis_table_names_the_key(tmp_path, table, message):
  with pytest.raises(ConfigError, match=message):
    res.thesis_figures(str(_robot_copy(tmp_path, table)))


def test_only_keeps_the_other_sections(tmp_path):
  out = tmp_path / "results.md"
  out.write_text("# Results\n\nheader\n\n## coman\n\nold coman\n\n## nao\n\nold nao\n| a | b |\n\n"
                 "## atlas\n\nold atlas\n")
  kept = res.existing_sections(out)
  assert set(kept) == {"coman", "nao", "atlas"}
  assert kept["nao"] == "## nao\n\nold nao\n| a | b |\n"
  # nothing to replay (`jaxwalk results --sweeps`): every robot's section and the file's first
  # lines are kept, in the file's robot order, and the sweeps' section is written anew
  res.write([], device="test", only=True, out=out, echo=lambda *_: None)
  text = out.read_text()
  assert text.startswith("# Results\n\nheader\n\n## coman") and "on test" not in text
  assert text.index("old coman") < text.index("old nao") < text.index("old atlas")
  assert text.count("## Speed sweeps") == 1 and text.index("old atlas") < text.index("## Speed sweeps")
  # the sweeps' section ends the last robot's, and a second write replaces it
  assert res.existing_sections(out)["atlas"] == "## atlas\n\nold atlas\n"
  res.write([], device="test", only=True, out=out, echo=lambda *_: None)
  assert out.read_text() == text


def test_the_sweeps_section_cli_replays_nothing(tmp_path):
  from typer.testing import CliRunner
  from jaxwalk import cli
  out = tmp_path / "results.md"
  out.write_text("# Results\n\nWritten on a machine, a day.\n\n## nao\n\nold nao\n")
  r = CliRunner().invoke(cli.app, ["results", "--sweeps", "--out", str(out)])
  assert r.exit_code == 0, r.output
  text = out.read_text()
  assert text.startswith("# Results\n\nWritten on a machine, a day.\n\n## nao\n\nold nao\n\n## Speed sweeps")
  assert "done" not in r.output          # no robot was replayed
  r = CliRunner().invoke(cli.app, ["results", "--sweeps", "--robots", "nao", "--out", str(out)])
  assert r.exit_code == 2 and "--sweeps replays no robot" in r.output, r.output
  fresh = tmp_path / "new.md"            # no file yet: no header that claims replays
  assert CliRunner().invoke(cli.app, ["results", "--sweeps", "--out", str(fresh)]).exit_code == 0
  assert "No gait replayed yet" in fresh.read_text() and "Written by" not in fresh.read_text()
