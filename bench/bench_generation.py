"""One real CMA-ES generation, timed end to end (ask, every rollout, tell).

    python bench/bench_generation.py [--robot coman] [--popsize 100] [--duration 60] [--generations 3]

Builds the optimizer exactly as `jaxwalk optimize` does (GH10 start, sigma 0.2, random
pushes), then times each generation: the first includes the compile.  Early generations
stop once every particle has fallen, so the table also prints how many steps the longest
walk of each generation took, and the worst-case time a full 60 s generation would take
at the measured per-step rate.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import time

import jax

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk.search.optimizer import Optimizer, OptimizerConfig, RunSpec  # noqa: E402
from jaxwalk.sim.robot import load_robot  # noqa: E402
from jaxwalk.search.run import device_description  # noqa: E402


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--popsize", type=int, default=100)
  ap.add_argument("--duration", type=float, default=60.0)
  ap.add_argument("--generations", type=int, default=3)
  ap.add_argument("--speed", type=float, default=None)
  args = ap.parse_args(argv)
  robot = load_robot(args.robot)
  cfg = OptimizerConfig(robot=str(robot.cfg.folder), runs=(RunSpec(args.speed, 0),),
                        popsize=args.popsize, duration=args.duration,
                        init_params=tuple(float(v) for v in robot.space.gh10))
  opt = Optimizer(robot, cfg)
  state = opt.init()
  rows = []
  for g in range(args.generations):
    t = time.perf_counter()
    state, stats = opt.generation(state)
    jax.block_until_ready(state)
    wall = time.perf_counter() - t
    steps = int(stats.steps)
    rows.append((g + 1, wall, steps, float(stats.best_fitness[0]), float(stats.fallen[0])))
    print(f"generation {g + 1}: {wall:.2f} s, longest walk {steps} steps", flush=True)
  print()
  print(f"device: {device_description()}; XLA_FLAGS: {os.environ.get('XLA_FLAGS') or '(none)'}; "
        f"jax {jax.__version__}; {datetime.date.today().isoformat()}; robot {robot.name}, "
        f"popsize {args.popsize}, duration {args.duration:g} s")
  print("| generation | wall [s] | longest walk [steps] | us per step | best fitness | fell |")
  print("|---:|---:|---:|---:|---:|---:|")
  for g, wall, steps, best, fell in rows:
    print(f"| {g} | {wall:.2f} | {steps} | {1e6 * wall / max(steps, 1):.1f} | {best:.2f} | {100 * fell:.0f}% |")


if __name__ == "__main__":
  main()
