"""How hard a robot's first steps are: the share of random parameter sets around Geyer &
Herr's values that are still walking after 4, 6 and 8 s (flat ground, no push).

    python tools/first_steps.py [--n 200] [--sigma 0.25] ROBOT_OR_FOLDER ...

Samples are gh10 plus a normal step of `sigma` in the unit box of the bounds (seed 0), all
walked in one batch of 8 s.  Used in docs/MODELLING.md ("Joint limits") to compare models.

Not a jaxwalk command: a model developer's diagnostic (how a model variant changes the
first steps), not a job a user or a shipped gait needs.
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk.sim import rollout as R  # noqa: E402
from jaxwalk.sim.robot import load_robot  # noqa: E402


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("robots", nargs="+")
  ap.add_argument("--n", type=int, default=200)
  ap.add_argument("--sigma", type=float, default=0.25)
  args = ap.parse_args(argv)
  for name in args.robots:
    robot = load_robot(name)
    lo, hi = robot.space.lower, robot.space.upper
    u = (robot.space.gh10 - lo) / (hi - lo)
    rng = np.random.default_rng(0)
    x = lo + np.clip(u + args.sigma * rng.standard_normal((args.n, len(lo))), 0, 1) * (hi - lo)
    t = np.asarray(R.rollout_batch(robot, x, duration=8.0).time_walked)
    print(f"{name}: median {np.median(t):.2f} s; walking after 4 s {np.mean(t > 4):.1%}, "
          f"6 s {np.mean(t > 6):.1%}, 8 s {np.mean(t > 7.9):.1%}", flush=True)


if __name__ == "__main__":
  main()
