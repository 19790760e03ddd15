"""Wall time of one sweep generation against the number of CMA-ES instances in the batch.

    python bench/bench_sweep.py [--instances 1,2,4,8,17,34,68] [--popsize 8] [--duration 2.5]
                                [--generations 2] [--devices N] [--robot coman]

For each instance count R it builds the optimizer exactly as `jaxwalk sweep` does (GH10
start, sigma 0.2, random pushes; targets 0.5, 0.6, ..., 0.9 m/s in turn, seed k for
instance k), runs one generation to compile, then times `--generations` more and takes the
median: ask, the R x popsize rollouts over the mesh, tell, as one jitted call.

A generation stops once every walk has ended, checked every rollout.CHUNK steps, and every
walk of the batch is stepped until then, so the cost is about R x popsize x (steps of the
longest walk, rounded up to a chunk).  The table gives that, the measured time per particle
and step, and the time a thesis-size generation (100 particles, 60 s = 120,000 steps, every
chunk run) would take at that rate.  Prints a Markdown table last.
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import sys
import time

import jax

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk.search.optimizer import Optimizer, OptimizerConfig, RunSpec  # noqa: E402
from jaxwalk.sim.robot import load_robot  # noqa: E402
from jaxwalk.sim.rollout import CHUNK  # noqa: E402
from jaxwalk.search.run import device_description  # noqa: E402

TARGETS = (0.5, 0.6, 0.7, 0.8, 0.9)


def measure(robot, n_instances: int, popsize: int, duration: float, generations: int, devices):
  runs = tuple(RunSpec(TARGETS[k % len(TARGETS)], k) for k in range(n_instances))
  cfg = OptimizerConfig(robot=str(robot.cfg.folder), runs=runs, popsize=popsize,
                        duration=duration, init_params=tuple(float(v) for v in robot.space.gh10))
  opt = Optimizer(robot, cfg, devices=devices)
  state = opt.init()
  t = time.perf_counter()
  state, stats = opt.generation(state)
  jax.block_until_ready(state)
  first = time.perf_counter() - t
  walls, steps = [], []
  for _ in range(generations):
    t = time.perf_counter()
    state, stats = opt.generation(state)
    jax.block_until_ready(state)
    walls.append(time.perf_counter() - t)
    steps.append(int(stats.steps))
  wall = statistics.median(walls)
  stepped = -(-max(steps) // CHUNK) * CHUNK
  return {"instances": n_instances, "walks": n_instances * popsize, "first": first, "wall": wall,
          "walls": walls, "steps": steps, "us": 1e6 * wall / (n_instances * popsize * stepped),
          "devices": opt.n_devices}


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--instances", default="1,2,4,8,17,34,68")
  ap.add_argument("--popsize", type=int, default=8)
  ap.add_argument("--duration", type=float, default=2.5)
  ap.add_argument("--generations", type=int, default=2, help="timed generations after the compile")
  ap.add_argument("--devices", type=int, default=None)
  args = ap.parse_args(argv)
  robot = load_robot(args.robot)
  full = robot.steps(60.0)
  rows = []
  for n in (int(v) for v in args.instances.split(",")):
    row = measure(robot, n, args.popsize, args.duration, args.generations, args.devices)
    rows.append(row)
    print(f"{n} instances x {args.popsize}: first {row['first']:.1f} s, then "
          f"{', '.join(f'{w:.2f}' for w in row['walls'])} s, longest walks {row['steps']} steps",
          flush=True)
  print()
  print(f"device: {device_description(rows[0]['devices'])}; XLA_FLAGS: "
        f"{os.environ.get('XLA_FLAGS') or '(none)'}; jax {jax.__version__}; "
        f"{datetime.date.today().isoformat()}; robot {robot.name}, popsize {args.popsize}, "
        f"duration {args.duration:g} s ({robot.steps(args.duration)} steps), median of "
        f"{args.generations} generations after the compile")
  print("| instances | walks | first generation (compile) [s] | generation [s] | longest walk [steps] "
        "| per walk and step [us] | 100 x 60 s generation at that rate [s] |")
  print("|---:|---:|---:|---:|---:|---:|---:|")
  for r in rows:
    print(f"| {r['instances']} | {r['walks']} | {r['first']:.1f} | {r['wall']:.2f} | {max(r['steps'])} "
          f"| {r['us']:.1f} | {r['us'] * 1e-6 * r['instances'] * 100 * full:.0f} |")


if __name__ == "__main__":
  main()
