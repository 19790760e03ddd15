"""Shipping a gait: one run's result out of a finished run folder into a params file, after
checking that a plain one-walk replay gives the walk the run recorded.

A float32 gait can be chaotic: the same parameters walked in a batch of 8 and alone may take
different courses.  If the replay differs from the recorded walk by more than 1% in
distance, time, speed, cost of transport or fitness, or falls where it did not, nothing is
written (ShipRefused) -- unless `replay_metrics` and both walks survive: then the file's
"metrics" are the replay's (what a replay on this kind of machine gives, and what
tests/test_shipped_params.py checks) and the run's own nominal walk is kept beside them as
"metrics_in_run".

A gait whose replay takes more than joint_log.OFF_ACTUATOR_MAX of any joint's torque impulse
from something other than the joint's actuator (a hardware stop) is refused too: a robot could
not walk it on its motors (issue 20).  The legacy torques are exempt: their kept files record
that physics for comparison.

A gait whose replay survives without striding (a foot that never leaves the ground, slid
along it: walkman-natural-e's instance 1) is refused as well: it is not a walk, and its gait
has no strides to analyse.  Each foot must strike the ground MIN_HEEL_STRIKES times.
"""

from __future__ import annotations

import json
import pathlib

from jaxwalk.assembly.config import ConfigError
from jaxwalk.model.joint_log import OFF_ACTUATOR_MAX, worst_off_actuator

KEYS = ("time_walked", "distance", "average_speed", "cost_of_transport", "fitness")
TOLERANCE = 0.01
# A 60 s walk of any of the robots strikes each heel 30 times or more; three leaves room for a
# short replay and none for a foot that slides.
MIN_HEEL_STRIKES = 3


class ShipRefused(Exception):
  """The replay does not give the run's walk; the message says how it differs."""


def run_entry(run_dir: pathlib.Path, index: int) -> dict:
  try:
    best = json.loads((run_dir / "best.json").read_text())
  except (OSError, json.JSONDecodeError) as e:
    raise ConfigError(f"{run_dir}: no readable best.json (is the run finished? {e})") from None
  runs = best["runs"] if "runs" in best else [best]
  if not 0 <= index < len(runs):
    raise ConfigError(f"--run {index}: {run_dir} holds runs 0..{len(runs) - 1}")
  return dict(runs[index])


def check_actuators(replay: dict, robot) -> None:
  """ShipRefused if the replay leans on a joint's hardware stop (module docstring)."""
  worst = worst_off_actuator(replay.get("joints"))
  if robot.torques.legacy_replay or worst is None or worst[1] <= OFF_ACTUATOR_MAX:
    return
  name, share = worst
  stop = replay["joints"][name]
  raise ShipRefused(
      f"{name} takes {share:.1%} of its torque impulse from outside its actuator (on its "
      f"hardware stop {stop['stop_share']:.1%} of the walk, up to {stop['peak_stop_torque']:.1f} Nm); "
      f"a shipped gait takes at most {OFF_ACTUATOR_MAX:.0%} (issue 20: every torque from the robot's actuators)")


def check_strides(analysis: dict) -> None:
  """ShipRefused if a surviving walk's feet do not both strike the ground (module docstring).
  analysis: gait.analyze's result of the replay."""
  strikes = {side: len(t) for side, t in analysis["heel_strikes"].items()}
  short = [f"{side} {n}" for side, n in sorted(strikes.items()) if n < MIN_HEEL_STRIKES]
  if short or not len(analysis["strides"]):
    raise ShipRefused(
        f"the walk does not stride: heel strikes {', '.join(f'{s} {n}' for s, n in sorted(strikes.items()))}"
        f", {len(analysis['strides'])} strides analysed (a foot that never leaves the ground is "
        f"not a walk; a shipped gait strikes each heel at least {MIN_HEEL_STRIKES} times)")


def ship(run_dir, index: int, out, *, replay_metrics: bool = False, provenance: str = "") -> dict:
  """Write run `index` of `run_dir` to `out`; returns the written entry.

  provenance: where the run folder is kept, if anywhere (the file names no folder that is
  not in the repository: `run_dir` is recorded only as the run's name).
  """
  from jaxwalk.sim import rollout as R
  from jaxwalk.sim.robot import load_robot
  run_dir, out = pathlib.Path(run_dir), pathlib.Path(out)
  entry = run_entry(run_dir, index)
  robot = load_robot(entry["robot"], torques=entry.get("torques"))
  x = [entry["params"][n] for n in robot.space.names]
  # Recorded: the same walk as an unrecorded replay (rollout's record path steps as its
  # one-walk layout does), and its trajectory gives the strides below.
  replay = R.rollout(robot, x, target_speed=entry["target_speed"], duration=entry["duration"],
                     record=True)
  # First, as it is the rule a replay of a run from before the fitness's actuator factor can
  # also fail on its fitness (the replay's has the factor), and this says why.
  check_actuators(replay, robot)
  stored = entry["metrics"]
  bad = [k for k in KEYS if stored[k] is not None
         and abs(replay[k] - stored[k]) > TOLERANCE * abs(stored[k])]
  if replay_metrics and bad and not replay["fell"] and not stored["fell"]:
    entry["metrics_in_run"] = stored
    entry["metrics"] = {k: (v.item() if hasattr(v, "item") else v) for k, v in replay.items()
                        if k in stored}
    entry["metrics_note"] = ("metrics: a one-walk replay (jaxwalk.sim.rollout.rollout) on "
                             + entry.get("device", "?") + "; metrics_in_run: the same parameters "
                             "walked in the run's batch of re-evaluations, which float32 rounding "
                             "sent a slightly different way")
    bad = []
  if bool(replay["fell"]) != bool(stored["fell"]) or bad:
    raise ShipRefused(
        f"the replay differs from the run's nominal walk (fell {bool(replay['fell'])} vs "
        f"{bool(stored['fell'])}; " + ", ".join(f"{k} {replay[k]:.3f} vs {stored[k]:.3f}"
                                               for k in KEYS if stored[k] is not None) + ")")
  if not replay["fell"]:
    from jaxwalk.analysis.report import analyze_walk
    check_strides(analyze_walk(robot, replay, x, duration=entry["duration"])["analysis"])
  entry["run_dir"] = run_dir.name
  entry["source"] = (f"run {run_dir.name}, result {index}" + (f" ({provenance})" if provenance else
                     " (the run folder is not kept; its commands are in 'commands')"))
  out.parent.mkdir(parents=True, exist_ok=True)
  out.write_text(json.dumps(entry, indent=1) + "\n")
  return entry
