"""Bad input: robot folders, config files, parameter files and speed ranges."""

import json
import pathlib
import shutil

import pytest
from typer.testing import CliRunner

from conftest import DURATION
from jaxwalk import cli
from jaxwalk.assembly.config import ROBOTS_DIR, ConfigError, load_robot_config
from jaxwalk.assembly.params import load_params_file, space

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
  with pytest.raises(ConfigError, match="unknown robot 'asimo'"):
    load_robot_config("asimo")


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


def test_trunk_lean_choice(tmp_path):
  assert load_robot_config("coman").trunk_lean == "imu"            # the default
  folder = _copy_coman(tmp_path, lambda t: t.replace('imu = "pelvis"', 'imu = "pelvis"\ntrunk_lean = "hips"'))
  with pytest.raises(ConfigError, match="trunk_lean: must be one of imu, com, got 'hips'"):
    load_robot_config(folder)


def test_trailing_hfl(tmp_path):
  """robot.toml [model] trailing_hfl: absent is the thesis's S_MAX (None here); a number in
  (0, 1] is kept; anything else is a clear error; the legacy variant keeps S_MAX."""
  from jaxwalk.sim.robot import load_robot
  assert load_robot_config("coman").trailing_hfl is None
  assert load_robot_config("walkman").trailing_hfl == 0.5
  put = lambda v: (lambda t: t.replace('imu = "pelvis"', f'imu = "pelvis"\ntrailing_hfl = {v}'))
  assert load_robot_config(_copy_coman(tmp_path / "a", put("0.3"))).trailing_hfl == 0.3
  with pytest.raises(ConfigError, match="trailing_hfl: is a stimulation, at most S_MAX = 1, got 1.5"):
    load_robot_config(_copy_coman(tmp_path / "b", put("1.5")))
  with pytest.raises(ConfigError, match="trailing_hfl: must be > 0, got 0"):
    load_robot_config(_copy_coman(tmp_path / "c", put("0")))
  with pytest.raises(ConfigError, match="trailing_hfl: must be a number"):
    load_robot_config(_copy_coman(tmp_path / "d", put('"half"')))
  assert load_robot("walkman").reflex.trailing_hfl == 0.5
  assert load_robot("walkman", torques="legacy").reflex.trailing_hfl == 1.0
  assert load_robot("coman").reflex.trailing_hfl == 1.0


def test_unknown_keys_are_named(tmp_path):
  """A misspelt optional key would fall back to its default silently; it is an error that
  names the file, the table and the likely key."""
  folder = _copy_coman(tmp_path / "a", lambda t: t.replace('imu = "pelvis"', 'imu = "pelvis"\ntrailing_hlf = 0.5'))
  with pytest.raises(ConfigError, match=r"robot.toml \[model\]: trailing_hlf: unknown key; did you mean 'trailing_hfl'\?"):
    load_robot_config(folder)
  # a series-elastic key on a plain DC motor would be ignored by the DC model
  folder = _copy_coman(tmp_path / "b", lambda t: t.replace('[actuators.types.type1]  # arms: ShoulderPitch, ElbowPitch\nkind = "sea"',
                                                           '[actuators.types.type1]\nkind = "dc"', 1))
  with pytest.raises(ConfigError, match=r"\[actuators\] \[types\] \[type1\]: J_m: unknown key"):
    load_robot_config(folder)
  folder = _copy_coman(tmp_path / "c", lambda t: t + "\n[contacts]\nmu = 0.5\n")
  with pytest.raises(ConfigError, match=r"robot.toml: contacts: unknown key; did you mean 'contact'\?"):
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
  result = tmp_path / "best.json"      # a finished run's best.json: one entry per instance
  result.write_text(json.dumps({"runs": [{"params": dict(zip(ps.names, ps.mid.tolist()))}] * 4}))
  with pytest.raises(ConfigError, match="4 runs; pick one with `jaxwalk best .* --run K"):
    load_params_file(result, ps)


@pytest.mark.parametrize("args, message", [
    (["rollout", "--robot", "asimo"], "unknown robot 'asimo'"),
    (["rollout", "--params", "__FILE__"], "not valid JSON"),
    (["rollout", "--params", "__SHORT__"], "expected 20 parameters"),
    (["rollout", "--params", "__OUTSIDE__"], "outside its bounds"),
    (["sweep", "--speeds", "0.9:0.5"], "runs backwards"),
    (["sweep", "--speeds", "0.5:0.9:0"], "step must be positive"),
    (["sweep", "--speeds", "fast"], "expected LOW:HIGH"),
    (["optimize", "--duration", "1"], "longer than"),
    (["optimize", "--resume", "__NOTARUN__"], "not a run folder"),
    (["repeats", "__NOTARUN__"], "not a readable run folder"),
    (["repeats", "__NOTARUN__", "--pushes", "-1"], "--pushes"),
    (["results", "--robots", "coman,asimo"], "unknown robot 'asimo'"),
    (["results", "--robots", ","], "name at least one robot"),
    (["results", "--pushes", "-1"], "--pushes"),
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
                      "stage", "steps", "fell", "time_on_stop", "peak_stop_torque", "stops",
                      "swing_knee_flexion", "electrical_cost_of_transport", "joints", "torques",
                      "off_actuator_share", "actuator_factor"}
  assert out["torques"] == "honest"
  assert set(out["joints"]["knee_L"]) == {
      "soft_share", "stop_share", "saturation_share", "torque_limit_share", "peak_stop_torque",
      "peak_soft_torque", "peak_speed", "off_actuator_share", "torque_limit",
      "peak_stop_over_rating", "speed_limit", "peak_speed_over_limit"}


# Every numeric option of every command, tried as a new user would: one line, exit code 2,
# nothing written (the commands run in an empty folder with their default outputs).
BAD_NUMBERS = [
    (["rollout", "--duration", "nan"], "--duration nan: must be a finite number"),
    (["rollout", "--duration", "inf"], "--duration inf: must be a finite number"),
    (["rollout", "--duration", "1e9"], "over the 3600 s limit"),
    (["rollout", "--duration", "2"], "longer than the 2 s initiation"),
    (["rollout", "--duration", "abc"], "Invalid value for '--duration'"),
    (["rollout", "--speed", "-1"], "--speed -1 is outside (0, 5) m/s"),
    (["rollout", "--speed", "nan"], "--speed nan: must be a finite number"),
    (["rollout", "--speed", "5"], "--speed 5 is outside (0, 5) m/s"),
    (["rollout", "--seed", "-1"], "--seed -1 is outside [0, 2.14748e+09]"),
    (["rollout", "--bogus", "1"], "No such option"),
    (["optimize", "--popsize", "3"], "--popsize 3 is outside [4, 100000]"),
    (["optimize", "--popsize", "1.5"], "Invalid value for '--popsize'"),
    (["optimize", "--generations", "0"], "--generations 0 is outside [1, 1e+06]"),
    (["optimize", "--sigma", "0"], "--sigma 0 is outside (0, 1]"),
    (["optimize", "--sigma", "1.5"], "--sigma 1.5 is outside (0, 1]"),
    (["optimize", "--sigma", "nan"], "--sigma nan: must be a finite number"),
    (["optimize", "--seed", "-2"], "--seed -2 is outside"),
    (["optimize", "--speed", "-1"], "--speed -1 is outside (0, 5) m/s"),
    (["optimize", "--speed", "inf"], "--speed inf: must be a finite number"),
    (["optimize", "--duration", "nan"], "--duration nan: must be a finite number"),
    (["optimize", "--duration", "1e9"], "over the 3600 s limit"),
    (["optimize", "--time-budget", "0"], "--time-budget 0 is outside (0, 1e+07] s"),
    (["optimize", "--time-budget", "nan"], "--time-budget nan: must be a finite number"),
    (["optimize", "--stop-after", "0"], "--stop-after 0 is outside"),
    (["optimize", "--checkpoint-every", "0"], "--checkpoint-every 0 is outside"),
    (["optimize", "--reevaluations", "-1"], "--reevaluations -1 is outside [0, 100]"),
    (["optimize", "--devices", "0"], "--devices 0 is outside [1, 1]"),
    (["optimize", "--devices", "2"], "--devices 2 is outside [1, 1]"),
    (["optimize", "--robot", "asimo"], "unknown robot 'asimo'"),
    (["optimize", "--instances", "0"], "--instances 0 is outside [1, 1000]"),
    (["optimize", "--trials", "0"], "--trials 0 is outside [1, 100]"),
    (["optimize", "--trials", "nan"], "Invalid value for '--trials'"),
    (["sweep", "--trials", "101"], "--trials 101 is outside [1, 100]"),
    (["optimize", "--patience", "-1"], "--patience -1 is outside [0, 1e+06] generations"),
    (["sweep", "--patience", "2.5"], "Invalid value for '--patience'"),
    (["optimize", "--init", "nowhere.json"], "cannot read parameter file"),
    (["optimize", "--trials", "2", "--flat", "--no-pushes"], "every trial is the same walk"),
    (["sweep", "--speeds", "0.9:0.5"], "runs backwards"),
    (["sweep", "--speeds", "abc"], "expected LOW:HIGH"),
    (["sweep", "--speeds", "-0.5:0.9"], "-0.5 m/s is not a walking speed"),
    (["sweep", "--speeds", "0.5,-0.7"], "-0.7 m/s is not a walking speed"),
    (["sweep", "--speeds", "0.5:0.9:0"], "step must be positive"),
    (["sweep", "--speeds", "0.5:nan"], "expected LOW:HIGH"),
    (["sweep", "--speeds", "0.5,0.5"], "names a speed twice"),
    (["sweep", "--speeds", "0.5:1000:0.1"], "at most 1001"),
    (["sweep", "--repeats", "0"], "--repeats 0 is outside [1, 1000]"),
    (["sweep", "--robot", "asimo"], "unknown robot 'asimo'"),
    (["sweep", "--popsize", "2"], "--popsize 2 is outside"),
    (["sweep", "--duration", "-3"], "longer than"),
    (["sweep", "--seed", "2147483647"], "the last instance's seed"),
    (["report", "mid", "--duration", "nan"], "--duration nan: must be a finite number"),
    (["report", "mid", "--duration", "4000"], "over the 3600 s limit"),
    (["demo", "--params", "mid", "--duration", "-1"], "longer than"),
    (["demo", "--params", "mid", "--duration", "inf"], "must be a finite number"),
    (["best", ".", "--run", "-1"], "not a readable run folder"),
    (["best", ".", "--run", "x"], "Invalid value for '--run'"),
]


@pytest.mark.parametrize("args, message", BAD_NUMBERS, ids=[" ".join(a) for a, _ in BAD_NUMBERS])
def test_bad_numbers_are_one_line_and_write_nothing(tmp_path, monkeypatch, args, message):
  monkeypatch.chdir(tmp_path)
  result = RUNNER.invoke(cli.app, args)
  assert result.exit_code == 2, result.output
  lines = [l for l in result.output.strip().splitlines() if l]
  assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], result.output
  assert "Traceback" not in result.output
  assert list(tmp_path.iterdir()) == []


def test_resume_refuses_bad_numbers_before_touching_the_run(tmp_path):
  run = tmp_path / "r"
  run.mkdir()
  (run / "config.json").write_text("{}")
  result = RUNNER.invoke(cli.app, ["sweep", "--resume", str(run), "--generations", "0"])
  assert result.exit_code == 2 and "--generations 0 is outside" in result.output, result.output
  assert (run / "config.json").read_text() == "{}"


def test_optimize_lists_and_resolves_the_search_options(coman):
  """The options every shipped gait's search used are `jaxwalk optimize` options, and a
  new run's configuration (search.launch.new_config) takes them: N instances with seeds
  seed..seed+N-1, K walks per particle, flat ground, no pushes; defaults otherwise."""
  help_text = RUNNER.invoke(cli.app, ["optimize", "--help"]).output
  for option in ("--instances", "--trials", "--flat", "--no-pushes"):
    assert option in help_text
  from jaxwalk.search import launch
  cfg = launch.new_config(coman, [None], repeats=4, seed=43, popsize=24, duration=15.0,
                          sigma=0.25, trials=2, flat=True, no_pushes=True)
  assert [(r.target_speed, r.seed) for r in cfg.runs] == [(None, 43), (None, 44), (None, 45), (None, 46)]
  assert (cfg.popsize, cfg.duration, cfg.sigma, cfg.trials) == (24, 15.0, 0.25, 2)
  assert cfg.obstacles is False and cfg.perturb is False
  plain = launch.new_config(coman, [0.8])
  assert (plain.popsize, plain.generations, plain.duration, plain.sigma, plain.init) == (100, 200, 60.0, 0.2, "gh10")
  assert plain.obstacles and plain.perturb and plain.trials == 1 and plain.runs[0].seed == 0
