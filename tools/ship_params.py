"""Copy one run's result out of a finished run folder's best.json into a params file, after
checking that a plain replay (`jaxwalk.sim.rollout.rollout`, one walk, as tests/test_shipped_params.py
does it) gives the walk best.json recorded.

    python tools/ship_params.py RUN_DIR INDEX robots/<robot>/params/natural.json [--replay-metrics]

The params file keeps everything best.json says of that run (parameters, nominal metrics,
re-evaluations, selection, seed, generations, the commands and devices that made it) and
names the run folder it came from.  A float32 gait can be chaotic: the same parameters
walked in a batch of 8 and alone may take different courses.  If the replay differs from the
recorded walk by more than 1% in distance, time or cost of transport, or falls where it did
not, nothing is written and the exit code is 1 -- unless --replay-metrics is given and both
walks survive: then the file's "metrics" are the replay's (what a replay on this kind of
machine gives, and what the test checks) and the run's own nominal walk is kept beside them
as "metrics_in_run".
"""

import json
import os
import pathlib
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

KEYS = ("time_walked", "distance", "average_speed", "cost_of_transport", "fitness")


def main(argv):
  replay_metrics = "--replay-metrics" in argv
  argv = [a for a in argv if a != "--replay-metrics"]
  if len(argv) != 4:
    print(__doc__.splitlines()[3].strip())
    return 2
  from jaxwalk.sim import rollout as R
  from jaxwalk.sim.robot import load_robot
  run_dir, index, out = pathlib.Path(argv[1]), int(argv[2]), pathlib.Path(argv[3])
  best = json.loads((run_dir / "best.json").read_text())
  runs = best["runs"] if "runs" in best else [best]
  entry = dict(runs[index])
  robot = load_robot(entry["robot"], torques=entry.get("torques"))
  x = [entry["params"][n] for n in robot.space.names]
  replay = R.rollout(robot, x, target_speed=entry["target_speed"], duration=entry["duration"])
  stored = entry["metrics"]
  bad = [k for k in KEYS if stored[k] is not None and abs(replay[k] - stored[k]) > 0.01 * abs(stored[k])]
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
    print(f"not shipped: the replay differs from the run's nominal walk "
          f"(fell {bool(replay['fell'])} vs {bool(stored['fell'])}; "
          + ", ".join(f"{k} {replay[k]:.3f} vs {stored[k]:.3f}" for k in KEYS) + ")")
    return 1
  entry["source"] = f"{run_dir}/best.json, run {index}"
  out.write_text(json.dumps(entry, indent=1) + "\n")
  print(f"wrote {out}: {entry['metrics']}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
