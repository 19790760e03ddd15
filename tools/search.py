"""Several independent CMA-ES instances at natural speed in one batched run (a restart
strategy): the search of a robot's first gait, where one instance may stall.

    python tools/search.py ROBOT RUN_DIR --instances 4 --popsize 24 --duration 15 \
        --sigma 0.25 [--init FILE] [--seed 0] [--generations 300] [--time-budget S]
        [--flat] [--no-pushes] [--trials K] [--resume]

The same Run folder as `jaxwalk optimize` (config.json, log.jsonl, checkpoints, best.json),
so `jaxwalk best RUN_DIR --run K` and `--resume` work on it.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk.search.optimizer import OptimizerConfig, RunSpec  # noqa: E402
from jaxwalk.assembly.params import load_params_file  # noqa: E402
from jaxwalk.sim.robot import load_robot  # noqa: E402
from jaxwalk.search.run import Run  # noqa: E402


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("robot")
  ap.add_argument("run_dir")
  ap.add_argument("--instances", type=int, default=4)
  ap.add_argument("--popsize", type=int, default=24)
  ap.add_argument("--duration", type=float, default=15.0)
  ap.add_argument("--sigma", type=float, default=0.25)
  ap.add_argument("--init", default="gh10")
  ap.add_argument("--seed", type=int, default=0)
  ap.add_argument("--generations", type=int, default=None,
                  help="generation budget [300]; with --resume, a new budget (a smaller one "
                       "finishes the run now: re-evaluation and best.json)")
  ap.add_argument("--time-budget", type=float, default=None)
  ap.add_argument("--flat", action="store_true", help="search on flat ground (no bumps)")
  ap.add_argument("--no-pushes", action="store_true")
  ap.add_argument("--reevaluations", type=int, default=3)
  ap.add_argument("--trials", type=int, default=1, help="walks per particle (mean fitness)")
  ap.add_argument("--resume", action="store_true")
  args = ap.parse_args(argv)
  robot = load_robot(args.robot)
  if args.resume:
    cfg = None
    if args.generations is not None:
      import dataclasses, json, pathlib
      from jaxwalk.search.run import config_from_json
      saved = json.loads((pathlib.Path(args.run_dir) / "config.json").read_text())["config"]
      cfg = dataclasses.replace(config_from_json(saved), generations=args.generations)
    run = Run(args.run_dir, cfg, resume=True)
  else:
    x = load_params_file(args.init, robot.space)
    cfg = OptimizerConfig(robot=robot.name if robot.cfg.folder.parent.name == "robots" else str(robot.cfg.folder),
                          runs=tuple(RunSpec(None, args.seed + k) for k in range(args.instances)),
                          popsize=args.popsize, generations=args.generations or 300, duration=args.duration,
                          sigma=args.sigma, init=args.init, init_params=tuple(float(v) for v in x),
                          reevaluations=args.reevaluations, obstacles=not args.flat,
                          perturb=not args.no_pushes, trials=args.trials)
    run = Run(args.run_dir, cfg)

  def show(rows):
    best = max(rows, key=lambda r: r["best_so_far"])
    print(f"gen {rows[0]['generation']:4d}  best so far {best['best_so_far']:7.2f} (instance "
          f"{rows.index(best)})  this gen {max(r['best_fitness'] for r in rows):7.2f}  "
          f"longest {max(r['best_time'] for r in rows):5.1f} s  {rows[0]['wall_time']:.1f} s", flush=True)
  finished = run.loop(on_generation=show, time_budget=args.time_budget)
  if finished:
    for res in run.finish():
      m = res["metrics"]
      print(f"instance seed {res['seed']}: fitness {m['fitness']:.2f}, {m['distance']:.2f} m, "
            f"{m['average_speed']:.3f} m/s, fell {m['fell']}")
  run.close()


if __name__ == "__main__":
  main()
