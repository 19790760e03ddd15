"""Exact resume: a run killed with SIGKILL mid-run and resumed ends bit-identical to an
uninterrupted run with the same seed (CPU, tiny population, short rollouts)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import DURATION

ARGS = ["optimize", "--robot", "coman", "--popsize", "6", "--generations", "5",
        "--duration", str(DURATION), "--seed", "3", "--sigma", "0.3", "--reevaluations", "0"]


def _cli(*args):
  # One host device: the kill-and-resume is what is checked here, and a sharded compile in
  # each of the three processes would cost CI minutes (host devices: test_sweep_sharding).
  env = dict(os.environ, PYTHONUNBUFFERED="1", JAXWALK_CPU_DEVICES="1")
  return subprocess.Popen([sys.executable, "-m", "jaxwalk.cli", *args], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _log(run_dir):
  path = run_dir / "log.jsonl"
  if not path.exists():
    return []
  rows = []
  for line in path.read_text().splitlines():
    row = json.loads(line)
    row.pop("wall_time")
    row.pop("compile_time")
    rows.append(row)
  return rows


def test_sigkill_then_resume_is_bit_identical(tmp_path):
  full, killed = tmp_path / "full", tmp_path / "killed"
  a = _cli(*ARGS, "--out", str(full))
  b = _cli(*ARGS, "--out", str(killed))
  deadline = time.time() + 600
  # Generation 2's log line is written just before its checkpoint: the kill may land between
  # the two, and then the resume drops that line and walks generation 2 again.
  while len(_log(killed)) < 2:
    assert b.poll() is None, b.stdout.read()
    assert time.time() < deadline
    time.sleep(0.05)
  b.send_signal(signal.SIGKILL)
  b.wait()
  assert len(_log(killed)) < 5
  c = _cli("optimize", "--resume", str(killed))
  out_c, _ = c.communicate(timeout=600)
  out_a, _ = a.communicate(timeout=600)
  assert a.returncode == 0, out_a
  assert c.returncode == 0, out_c
  assert _log(full) == _log(killed)
  best_a = json.loads((full / "best.json").read_text())
  best_c = json.loads((killed / "best.json").read_text())
  assert best_a["params"] == best_c["params"]
  assert best_a["metrics"] == best_c["metrics"]
  assert best_a["best_fitness_during_search"] == best_c["best_fitness_during_search"]
  assert len(best_c["commands"]) == 2    # the resume is recorded, from where and with what
  first, again = best_c["commands"]
  assert first["from_generation"] == 0 and 1 <= again["from_generation"] <= 4
  assert {"jax", "evosax", "mujoco"} <= set(again["versions"])


def test_resume_refuses_other_settings_and_corrupt_checkpoints(tmp_path):
  from typer.testing import CliRunner
  from jaxwalk import cli
  run = tmp_path / "r"
  args = [a for a in ARGS]
  args[args.index("--generations") + 1] = "1"
  res = CliRunner().invoke(cli.app, args + ["--out", str(run)])
  assert res.exit_code == 0, res.output
  res = CliRunner().invoke(cli.app, ["optimize", "--resume", str(run), "--popsize", "8"])
  assert res.exit_code == 2 and "--popsize" in res.output
  # Starting a new run into an existing folder is refused too.
  res = CliRunner().invoke(cli.app, args + ["--out", str(run)])
  assert res.exit_code == 2 and "already holds a run" in res.output
  # Corrupt the checkpoint's files: the resume names it and stops.
  ckpt = run / "checkpoints" / "1"
  for path in ckpt.rglob("*"):
    if path.is_file():
      path.write_bytes(b"garbage")
  res = CliRunner().invoke(cli.app, ["optimize", "--resume", str(run), "--generations", "2"])
  assert res.exit_code == 2 and "unreadable" in res.output, res.output


def test_damaged_latest_checkpoint_resumes_from_the_previous_one(tmp_path):
  """Overwriting the newest checkpoint's files costs one generation, not the run: the
  resume warns, moves it aside and continues from the previous generation, exactly as a
  resume from a folder that never had the damaged checkpoint."""
  import shutil
  from typer.testing import CliRunner
  from jaxwalk import cli
  args = list(ARGS)
  args[args.index("--generations") + 1] = "4"
  damaged, reference = tmp_path / "damaged", tmp_path / "reference"
  res = CliRunner().invoke(cli.app, args + ["--out", str(damaged), "--stop-after", "3"])
  assert res.exit_code == 0, res.output
  assert sorted(p.name for p in (damaged / "checkpoints").iterdir()) == ["2", "3"]
  shutil.copytree(damaged, reference)
  shutil.rmtree(reference / "checkpoints" / "3")
  arrays = [p for p in (damaged / "checkpoints" / "3" / "state").rglob("*")
            if p.is_file() and p.parent.name == "d"]
  assert arrays
  for path in arrays:
    path.write_bytes(b"cut short")
  res_d = CliRunner().invoke(cli.app, ["optimize", "--resume", str(damaged), "--stop-after", "1"])
  res_r = CliRunner().invoke(cli.app, ["optimize", "--resume", str(reference), "--stop-after", "1"])
  assert res_d.exit_code == 0, res_d.output
  assert res_r.exit_code == 0, res_r.output
  assert "warning: checkpoint" in res_d.output and "/checkpoints/3 is unreadable" in res_d.output
  assert (damaged / "checkpoints.damaged" / "3").is_dir()
  assert len(_log(damaged)) == 3
  assert _log(damaged) == _log(reference)


def test_resume_warns_when_the_robot_files_changed(tmp_path):
  """A run records a digest of its robot's files at every start; resuming after robot.toml
  changed says so (the run would walk another robot from then on)."""
  import shutil
  from jaxwalk.assembly.config import ROBOTS_DIR
  from jaxwalk.search import launch
  from jaxwalk.search.run import Run
  from jaxwalk.sim.robot import load_robot
  bot = tmp_path / "bot"
  shutil.copytree(ROBOTS_DIR / "coman", bot, ignore=shutil.ignore_patterns("params"))
  cfg = launch.new_config(load_robot(str(bot)), [None], popsize=6, generations=1, duration=DURATION)
  first = Run(tmp_path / "r", cfg, command="test")
  assert first.warnings == []
  again = Run(tmp_path / "r", resume=True, command="test")      # the same files: no warning
  assert again.warnings == []
  toml = bot / "robot.toml"
  toml.write_text(toml.read_text().replace("mu = 0.8", "mu = 0.7"))
  changed = Run(tmp_path / "r", resume=True, command="test")
  assert any("changed since this run last started" in w for w in changed.warnings)
  digests = [c["robot_digest"] for c in json.loads((tmp_path / "r" / "config.json").read_text())["commands"]]
  assert len(digests) == 3 and digests[0] == digests[1] != digests[2]


def test_time_budget_guess_drops_the_compile():
  # The numbers of the GPU call of 2026-12-21: a 200 s first generation (the compile in it)
  # and a 35 s second; 1.5x the slowest of all had stopped a 522 s budget at 235 s.
  from jaxwalk.search.run import next_generation_guess
  assert next_generation_guess([]) == 0.0
  assert next_generation_guess([200.0]) == 200.0
  assert next_generation_guess([200.0, 35.0]) == pytest.approx(42.0)
  assert next_generation_guess([200.0, 35.0, 40.0, 30.0]) == pytest.approx(48.0)
  assert 235.0 + next_generation_guess([200.0, 35.0]) < 522.0


def test_time_budget_guess_takes_the_compile_out_of_a_lone_first_generation():
  # nao-sweep on an H200, 2026-12-24: 268 s for its first generation, compile included; with
  # the whole wall as the guess a 532 s budget stopped it after that one generation.
  from jaxwalk.search.run import next_generation_guess
  assert next_generation_guess([267.6], [190.0]) == pytest.approx(1.2 * 77.6)
  assert next_generation_guess([267.6], [0.0]) == 267.6        # no compile seen: its own bound
  assert next_generation_guess([200.0, 35.0], [165.0, 0.0]) == pytest.approx(42.0)
  assert next_generation_guess([200.0, 40.0, 30.0], [165.0, 5.0, 0.0]) == pytest.approx(42.0)
  assert 268.0 + next_generation_guess([267.6], [190.0]) < 532.0


def test_compile_seconds_sees_a_compile_and_only_inside_its_block():
  import jax
  import jax.numpy as jnp
  from jaxwalk.search.run import compile_seconds
  f = jax.jit(lambda x: jnp.sin(x) * 3.0 + jnp.cumsum(x))   # a new function: it compiles here
  x = jnp.arange(5.0)
  with compile_seconds() as first:
    f(x).block_until_ready()
  with compile_seconds() as again:
    f(x).block_until_ready()                                  # already compiled: nothing
  assert first[0] > 0.0 and again[0] == 0.0
  seen = first[0]
  jax.jit(lambda x: x * 7.0)(x).block_until_ready()          # outside any block
  assert first[0] == seen
