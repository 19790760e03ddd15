"""Wall time of one jitted CoMan rollout through jaxwalk.sim.rollout, compile included and not.

    python bench/bench_single_rollout.py [--params robots/coman/params/natural.json] [--duration 60]

Times the first call (trace, compile and run) and a second call (run only) of the same
parameters, and prints the per-step cost.  The shipped natural gait walks the whole duration,
so no early stop shortens the second call.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk.sim import rollout as R  # noqa: E402
from jaxwalk.assembly.params import load_params_file  # noqa: E402
from jaxwalk.sim.robot import load_robot  # noqa: E402
from jaxwalk.search.run import device_description  # noqa: E402


def main(argv=None):
  ap = argparse.ArgumentParser()
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--params", default="robots/coman/params/natural.json")
  ap.add_argument("--duration", type=float, default=60.0)
  a = ap.parse_args(argv)
  robot = load_robot(a.robot)
  x = load_params_file(a.params, robot.space)
  t = time.perf_counter()
  R.rollout(robot, x, duration=a.duration)
  first = time.perf_counter() - t
  t = time.perf_counter()
  m = R.rollout(robot, x, duration=a.duration)
  second = time.perf_counter() - t
  print(f"{datetime.date.today()}  {device_description()}  {a.params}, {a.duration:g} s")
  print(f"first call (compile + run) {first:.1f} s; second call {second:.2f} s; "
        f"{m['steps']} steps, {second / max(m['steps'], 1) * 1e6:.1f} us per step; "
        f"walked {m['distance']:.2f} m")


if __name__ == "__main__":
  main()
