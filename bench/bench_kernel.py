"""The engines side by side in one process: XLA (planar), the one-kernel engine (pallas) and
the unrolled scan (unroll), on the same card.

    python bench/bench_kernel.py rollout --engines planar,pallas --batches 100,6800 [--duration 2.5]
    python bench/bench_kernel.py generation --engines planar,pallas [--popsize 100 --duration 60]
    python bench/bench_kernel.py sweep --engines planar,pallas [--speeds 5 --repeats 4]
    python bench/bench_kernel.py table results.jsonl          # the Markdown tables

rollout: `rollout._simulate_fn` (the jitted batched rollout, early stop included) on B copies
of robots/<robot>/params/natural.json, which walks the whole duration; compile = first call
minus the median of --repeats timed calls.  generation: one real CMA-ES generation (ask,
rollouts, tell) started at the natural gait with sigma --sigma (small, so nearly every walk
lasts the minute: close to the worst case), the first with the compile, then --generations
timed.  sweep: the same with --speeds x --repeats CMA-ES instances (targets 0.5 .. 0.9 m/s)
in one batch, the thesis's sweep of one robot (5 x 4 x 100 walks).  Every measurement
appends one JSON line to --json as soon as it is done (a stage cut short keeps the earlier
lines) and records the error text of an engine that fails to lower or compile.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import statistics
import sys
import time
import traceback

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

TARGETS = (0.5, 0.6, 0.7, 0.8, 0.9)


def _common(robot_name: str):
  import jax
  from jaxwalk.search.run import device_description
  from jaxwalk.sim import kernel
  return {"device": device_description(), "jax": jax.__version__, "robot": robot_name,
          "kernel": dict(vars(kernel.kernel_config())), "unroll": kernel.UNROLL,
          "date": datetime.date.today().isoformat(), "xla_flags": os.environ.get("XLA_FLAGS", "")}


def _natural(robot):
  path = pathlib.Path(robot.cfg.folder) / "params" / "natural.json"
  import numpy as np
  return np.asarray([json.loads(path.read_text())["params"][n] for n in robot.space.names])


def _emit(args, row: dict):
  print(json.dumps(row), flush=True)
  if args.json:
    with open(args.json, "a") as f:
      f.write(json.dumps(row) + "\n")


def _guard(args, base: dict, fn):
  try:
    base.update(fn())
  except Exception as e:   # the GPU run must go on and bring the message back
    base["error"] = f"{type(e).__name__}: {e}"[:20000]
    base["traceback"] = traceback.format_exc()[-4000:]
  _emit(args, base)


def rollout_stage(args):
  import jax
  import jax.numpy as jnp
  import numpy as np
  from jaxwalk.sim import rollout
  from jaxwalk.sim.robot import load_robot, with_engine
  base_robot = load_robot(args.robot)
  x = _natural(base_robot)
  for b in [int(v) for v in args.batches.split(",")]:
    for engine in args.engines.split(","):
      def measure():
        robot = with_engine(base_robot, engine)
        n = robot.steps(args.duration)
        fn = rollout._simulate_fn(robot, n)
        params = jnp.asarray(np.tile(x[None], (b, 1)), jnp.float32)
        push = jnp.zeros((b,), jnp.float32)
        ground = rollout.flat_ground()
        t = time.perf_counter()
        states = jax.block_until_ready(fn(params, ground, push))
        first = time.perf_counter() - t
        runs = []
        for _ in range(args.repeats):
          t = time.perf_counter()
          jax.block_until_ready(fn(params, ground, push))
          runs.append(time.perf_counter() - t)
        wall = statistics.median(runs)
        walked = int(np.min(np.asarray(states.steps_alive)))
        return {"compile_s": max(first - wall, 0.0), "runs": runs, "steps": n,
                "per_step_us": 1e6 * wall / n, "min_steps_walked": walked,
                "walked_all": walked >= n - 1, "x_last_mean": float(np.mean(np.asarray(states.x_last)))}

      print(f"rollout {engine} batch {b} ...", file=sys.stderr, flush=True)
      _guard(args, {"stage": "rollout", "engine": engine, "batch": b, **_common(args.robot)}, measure)


def _generation(args, stage: str, runs_spec, engine: str):
  import jax
  from jaxwalk.search.optimizer import Optimizer, OptimizerConfig
  from jaxwalk.sim.robot import load_robot, with_engine
  def measure():
    robot = with_engine(load_robot(args.robot), engine)
    cfg = OptimizerConfig(robot=str(robot.cfg.folder), runs=runs_spec, popsize=args.popsize,
                          duration=args.duration, sigma=args.sigma,
                          init_params=tuple(float(v) for v in _natural(robot)))
    opt = Optimizer(robot, cfg)
    state = opt.init()
    walls, steps = [], []
    for _ in range(1 + args.generations):
      t = time.perf_counter()
      state, stats = opt.generation(state)
      jax.block_until_ready(state)
      walls.append(time.perf_counter() - t)
      steps.append(int(stats.steps))
    timed = walls[1:] or walls
    return {"walls": walls, "steps": steps, "first_s": walls[0], "wall_s": statistics.median(timed),
            "us_per_step": 1e6 * statistics.median(timed) / max(max(steps[1:] or steps), 1),
            "full_steps": robot.steps(args.duration)}

  walks = len(runs_spec) * args.popsize
  print(f"{stage} {engine} ({walks} walks) ...", file=sys.stderr, flush=True)
  _guard(args, {"stage": stage, "engine": engine, "batch": walks, "sigma": args.sigma,
                **_common(args.robot)}, measure)


def generation_stage(args):
  from jaxwalk.search.optimizer import RunSpec
  for engine in args.engines.split(","):
    _generation(args, "generation", (RunSpec(None, 0),), engine)


def sweep_stage(args):
  from jaxwalk.search.optimizer import RunSpec
  runs = tuple(RunSpec(TARGETS[i % len(TARGETS)], i) for i in range(args.speeds * args.repeats_per_speed))
  for engine in args.engines.split(","):
    _generation(args, "sweep", runs, engine)


def table(path: str) -> str:
  rows = [json.loads(l) for l in pathlib.Path(path).read_text().splitlines() if l.strip()]
  if not rows:
    return "(no measurements)"
  first = next((r for r in rows if "device" in r), None)
  if first is None:
    return "(no measurements)\n\n" + "\n".join(r.get("error", "") for r in rows)
  out = [f"device: {first['device']}; jax {first['jax']}; {first['date']}; robot {first['robot']}; "
         f"kernel {first['kernel']}; unroll {first['unroll']}", ""]
  roll = [r for r in rows if r["stage"] == "rollout" and "device" in r]
  if roll:
    engines = list(dict.fromkeys(r["engine"] for r in roll))
    batches = list(dict.fromkeys(r["batch"] for r in roll))
    others = [e for e in engines if e != "planar"]
    out += ["**rollout** (us per step, median of the timed runs; compile in brackets; planar / "
            "engine = speed-up)", "",
            "| batch | " + " | ".join(engines + [f"planar / {e}" for e in others]) + " |",
            "|---:|" + "---:|" * (len(engines) + len(others))]
    for b in batches:
      cell, us = [], {}
      for e in engines:
        r = next((r for r in roll if r["batch"] == b and r["engine"] == e), None)
        if r is None:
          cell.append("-")
        elif "error" in r:
          cell.append("error")
        else:
          us[e] = r["per_step_us"]
          flag = "" if r["walked_all"] else " (fell)"
          cell.append(f"{r['per_step_us']:.1f} [{r['compile_s']:.0f} s]{flag}")
      ratios = [f"{us['planar'] / us[e]:.2f}x" if "planar" in us and e in us else "-" for e in others]
      out.append(f"| {b} | " + " | ".join(cell + ratios) + " |")
    out.append("")
  for stage in ("generation", "sweep"):
    gen = [r for r in rows if r["stage"] == stage and "device" in r]
    if not gen:
      continue
    out += [f"**{stage}** ({gen[0]['batch']} walks, sigma {gen[0]['sigma']})", "",
            "| engine | first (compile) [s] | timed generations [s] | longest walks [steps] | us per step |",
            "|---|---:|---:|---:|---:|"]
    for r in gen:
      if "error" in r:
        out.append(f"| {r['engine']} | error | | | |")
        continue
      out.append(f"| {r['engine']} | {r['first_s']:.1f} | {', '.join(f'{w:.2f}' for w in r['walls'][1:])} "
                 f"| {', '.join(str(s) for s in r['steps'])} | {r['us_per_step']:.1f} |")
    out.append("")
  errors = [r for r in rows if "error" in r]
  for r in errors:
    out += [f"**error** {r['stage']} {r['engine']} batch {r['batch']}:", "", "```",
            r["error"][:3000], "```", ""]
  return "\n".join(out)


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("stage", choices=("rollout", "generation", "sweep", "table"))
  ap.add_argument("path", nargs="?", help="table: the JSON lines file")
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--engines", default="planar,pallas")
  ap.add_argument("--batches", default="100,6800")
  ap.add_argument("--duration", type=float, default=None,
                  help="simulated seconds per walk (rollout 2.5, generation and sweep 60)")
  ap.add_argument("--repeats", type=int, default=3)
  ap.add_argument("--popsize", type=int, default=100)
  ap.add_argument("--generations", type=int, default=1, help="timed generations after the first")
  ap.add_argument("--sigma", type=float, default=0.02)
  ap.add_argument("--speeds", type=int, default=5)
  ap.add_argument("--repeats-per-speed", type=int, default=4)
  ap.add_argument("--json", metavar="FILE", help="append every measurement to FILE")
  args = ap.parse_args(argv)
  if args.stage == "table":
    print(table(args.path or args.json))
    return
  if args.duration is None:
    args.duration = 2.5 if args.stage == "rollout" else 60.0
  {"rollout": rollout_stage, "generation": generation_stage, "sweep": sweep_stage}[args.stage](args)


if __name__ == "__main__":
  main()
