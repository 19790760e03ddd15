"""Every shipped gait replayed alone for its duration, its metrics written as exact float
bits (float.hex), to check that a change leaves the walks bit for bit as they were.

    python bench/replay_bits.py OUT.json            # in this tree
    python bench/replay_bits.py OUT.json --compare OLD.json

Run it in a checkout of the old revision and in this one (each with its own tree first on
PYTHONPATH), then compare: "identical" per file, or the metrics that moved.
"""

import argparse
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("out")
  ap.add_argument("--compare")
  args = ap.parse_args()
  from jaxwalk.sim import rollout as R
  from jaxwalk.sim.robot import load_robot
  out = {}
  for path in sorted((ROOT / "robots").glob("*/params/*.json")):
    f = json.loads(path.read_text())
    if "commands" not in f:
      continue
    robot = load_robot(path.parents[1].name, torques=f.get("torques", "legacy"))
    m = R.rollout(robot, [f["params"][n] for n in robot.space.names],
                  target_speed=f["target_speed"], duration=f["duration"])
    key = f"{path.parents[1].name}/{path.name}"
    out[key] = {k: float(v).hex() for k, v in m.items() if isinstance(v, float)}
    print(key, out[key], flush=True)
  pathlib.Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
  if args.compare:
    old = json.loads(pathlib.Path(args.compare).read_text())
    for key, new in out.items():
      moved = {k: (old[key][k], v) for k, v in new.items() if key in old and old[key].get(k) != v}
      print(key, "absent before" if key not in old else "identical" if not moved else moved)


if __name__ == "__main__":
  main()
