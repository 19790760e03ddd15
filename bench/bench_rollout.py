"""Rollout throughput against batch size, optionally side by side with an older revision.

    python bench/bench_rollout.py [--batches 1,100] [--duration 3] [--repeats 5]
                                  [--compare REV | --compare-tree PATH] [--breakdown]
                                  [--devices 1,2] [--flags "A;B"]

Each measurement runs `jaxwalk.sim.rollout.simulate` -- the jitted batched rollout the optimizer
and the single-rollout API use, early stop included -- on B copies of the robot's shipped
natural gait (robots/<robot>/params/natural.json of the tree being measured), which walks
the whole duration, so every particle takes every step.  Besides the wall time each run
reports its process CPU time (all threads), which other jobs on a shared machine disturb
less than the wall time (they take cores, not work).  A child process per tree and
batch compiles once (the compile time is the first call minus a timed run), then the
parent asks the children for timed runs in turn, alternating between the trees, so both
see the same machine load; the median of --repeats runs is reported.

--compare REV checks REV out as a git worktree under .bench/ (once) and measures its step
the same way; --compare-tree PATH uses a copy of an older tree that is already there (for
a machine without git history, e.g. the GPU machine).  The table then gives both trees
and the ratio current/old of simulated walking time per wall-clock second.
--breakdown adds bench/profile_step.py's per-piece table (batch = the largest) per tree.
--devices N,M measures the current tree once per device count: N > 1 forces N host devices
(XLA_FLAGS --xla_force_host_platform_device_count, CPU) and runs the batch as the optimizer
does, sharding.shard_batch over a 1-axis mesh (each device its B / N walks, in parallel);
the compared tree runs on 1 device, as its rollout.simulate does.
--flags="F1;F2" also measures the current tree (first device count) under each XLA_FLAGS
set Fi, added to the caller's, e.g. "--xla_cpu_use_fusion_emitters=false;--xla_cpu_enable_fast_math=true".
Prints Markdown tables last.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent


# -- child: one tree, one batch size ------------------------------------------------------
def _child(root: str, robot_name: str, batch: int, duration: float, breakdown: bool,
           devices: int = 1):
  sys.path.insert(0, root)
  if devices > 1:   # before jax starts: the host platform's device count is fixed then
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                               f" --xla_force_host_platform_device_count={devices}").strip()
  import jax
  import jax.numpy as jnp
  import numpy as np
  from jaxwalk.sim import rollout
  from jaxwalk.sim.robot import load_robot
  robot = load_robot(robot_name)
  shipped = pathlib.Path(root) / "robots" / robot_name / "params" / "natural.json"
  x = np.asarray([json.loads(shipped.read_text())["params"][n] for n in robot.space.names])
  params = jnp.asarray(np.tile(x[None], (batch, 1)), jnp.float32)
  n_steps = robot.steps(duration)

  if devices > 1:
    from jaxwalk.search import sharding
    sharded = jax.jit(sharding.shard_batch(rollout._simulate_fn(robot, n_steps),
                                           sharding.make_mesh(devices)))
    no_push = jnp.zeros((batch,), jnp.float32)
    simulate = lambda: sharded(params, rollout.flat_ground(), no_push)
  else:
    simulate = lambda: rollout.simulate(robot, params, duration=duration)

  def run():
    states = simulate()
    jax.block_until_ready(states)
    return states

  t0 = time.perf_counter()
  states = run()
  first = time.perf_counter() - t0
  walked = int(np.min(np.asarray(states.steps_alive)))
  info = {"first": first, "steps": n_steps, "min_steps_walked": walked, "dt": robot.dt,
          "jax": jax.__version__, "device": _device(jax), "devices": devices}
  if hasattr(rollout, "_layout"):   # trees from issue 18 on pick a layout per batch size
    info["layout"] = rollout._layout("auto", batch)
  if breakdown:
    sys.path.insert(0, str(HERE))
    import profile_step
    # One chunk of the early-stopping loop: the profiler keeps a bounded number of events.
    fn = rollout._simulate_fn(robot, rollout.CHUNK)
    args = (params, rollout.flat_ground(), jnp.zeros((batch,), jnp.float32))
    info["breakdown"] = profile_step.breakdown_of(fn, args, rollout.CHUNK)
  print(json.dumps(info), flush=True)
  for line in sys.stdin:
    if line.strip() != "run":
      break
    t0, c0 = time.perf_counter(), time.process_time()
    run()
    print(json.dumps({"run": time.perf_counter() - t0, "cpu": time.process_time() - c0}), flush=True)


def _device(jax) -> str:
  import platform
  d = jax.devices()[0]
  if d.platform == "cpu":
    return f"cpu ({os.cpu_count()} cores, {platform.processor() or platform.machine()})"
  return f"{d.platform} {getattr(d, 'device_kind', '')}".strip()


# -- parent ---------------------------------------------------------------------------------
class Child:
  def __init__(self, root: pathlib.Path, args, batch: int, breakdown: bool, devices: int = 1,
               flags: str = ""):
    cmd = [sys.executable, str(HERE / "bench_rollout.py"), "--child", str(root), "--robot", args.robot,
           "--batches", str(batch), "--duration", str(args.duration), "--devices", str(devices)] + \
          (["--breakdown"] if breakdown else [])
    # The tree first, then whatever else the caller's path holds (e.g. carried wheels).
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")])))
    if flags:
      env["XLA_FLAGS"] = " ".join(filter(None, [os.environ.get("XLA_FLAGS"), flags]))
    self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                 env=env, cwd=str(root))
    self.info = self._read()
    self.runs: list[float] = []
    self.cpu: list[float] = []

  def _read(self) -> dict:
    for line in self.proc.stdout:
      if line.startswith("{"):
        return json.loads(line)
    raise RuntimeError(f"benchmark child exited with {self.proc.wait()}")

  def run(self):
    self.proc.stdin.write("run\n")
    self.proc.stdin.flush()
    out = self._read()
    self.runs.append(out["run"])
    self.cpu.append(out.get("cpu", float("nan")))

  def close(self):
    self.proc.stdin.close()
    self.proc.wait()

  def row(self, batch: int) -> dict:
    wall = statistics.median(self.runs)
    per_step = wall / self.info["steps"]
    return {"batch": batch, "compile": max(self.info["first"] - wall, 0.0), "per_step_us": 1e6 * per_step,
            "realtime": batch * self.info["dt"] / per_step, "generation_60s": per_step * round(60.0 / self.info["dt"]),
            "walked_all": self.info["min_steps_walked"] >= self.info["steps"] - 1,
            "cpu_per_step_us": 1e6 * statistics.median(self.cpu) / self.info["steps"],
            "spread": (max(self.runs) - min(self.runs)) / wall if len(self.runs) > 1 else 0.0}


def _worktree(rev: str) -> pathlib.Path:
  sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", rev], check=True,
                       capture_output=True, text=True).stdout.strip()
  path = REPO / ".bench" / sha
  if not (path / "jaxwalk").is_dir():
    path.parent.mkdir(exist_ok=True)
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-f", str(path), sha],
                   check=True, capture_output=True)
  return path


def _table(title: str, rows: list[dict]) -> list[str]:
  out = [f"{title}", "", "| batch | compile [s] | per step [us] | per walk-step [us] | simulated s per s | "
         "60 s generation [s] | CPU time per step [us] |", "|---:|---:|---:|---:|---:|---:|---:|"]
  for r in rows:
    flag = "" if r["walked_all"] else " (some fell early)"
    out.append(f"| {r['batch']} | {r['compile']:.1f} | {r['per_step_us']:.1f} | "
               f"{r['per_step_us'] / r['batch']:.2f} | {r['realtime']:.1f} | {r['generation_60s']:.1f}{flag} | "
               f"{r['cpu_per_step_us']:.1f} |")
  return out


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--batches", default="1,100")
  ap.add_argument("--duration", type=float, default=3.0,
                  help="simulated seconds per timed run (more than the 2 s initiation)")
  ap.add_argument("--repeats", type=int, default=5)
  ap.add_argument("--compare", metavar="REV", help="also measure this git revision")
  ap.add_argument("--compare-tree", metavar="PATH", help="also measure the tree at PATH")
  ap.add_argument("--breakdown", action="store_true", help="per-piece profile at the largest batch")
  ap.add_argument("--devices", default="1", help="device counts for the current tree, e.g. 1,2")
  ap.add_argument("--flags", default="", help='XLA_FLAGS sets for the current tree, ";"-separated')
  ap.add_argument("--json", metavar="FILE", help="also write every figure to FILE")
  ap.add_argument("--child", metavar="ROOT", help=argparse.SUPPRESS)
  args = ap.parse_args(argv)
  batches = [int(b) for b in args.batches.split(",")]
  try:
    device_counts = [int(d) for d in args.devices.split(",")]
  except ValueError:
    ap.error(f"--devices {args.devices!r}: expected counts such as 1,2")
  if args.child:
    return _child(args.child, args.robot, batches[0], args.duration, args.breakdown, device_counts[0])
  if args.duration <= 0 or args.repeats < 1 or any(b < 1 for b in batches) or min(device_counts) < 1:
    ap.error("--duration, --repeats, every batch and every device count must be positive")

  # name -> (tree, device count, XLA flags); "current+Fi" the current tree under flag set Fi.
  trees = {("current" if i == 0 else f"current@{d}"): (REPO, d, "") for i, d in enumerate(device_counts)}
  for f in filter(None, (f.strip() for f in args.flags.split(";"))):
    trees[f"current+{f.replace('--xla_cpu_', '').replace('--xla_', '')}"] = (REPO, device_counts[0], f)
  if args.compare:
    trees[args.compare] = (_worktree(args.compare), 1, "")
  elif args.compare_tree:
    trees[pathlib.Path(args.compare_tree).name] = (pathlib.Path(args.compare_tree).resolve(), 1, "")
  rows = {name: [] for name in trees}
  breakdowns = {}
  info = {}
  for b in batches:
    deep = args.breakdown and b == max(batches)
    children = {}
    for name, (root, devices, flags) in trees.items():   # one at a time: compiles do not overlap
      print(f"batch {b}: compiling {name} ...", file=sys.stderr, flush=True)
      children[name] = Child(root, args, b, deep and devices == 1 and not flags, devices, flags)
      info[name] = children[name].info
      if "breakdown" in children[name].info:
        breakdowns[name] = children[name].info["breakdown"]
    for _ in range(args.repeats):
      for child in children.values():
        child.run()
    for name, child in children.items():
      child.close()
      rows[name].append(dict(child.row(b), layout=child.info.get("layout", "-")))
      r = rows[name][-1]
      print(f"batch {b} {name}: {r['per_step_us']:.1f} us/step, spread {100 * r['spread']:.0f}%",
            file=sys.stderr, flush=True)

  first = next(iter(info.values()))
  lines = [f"device: {first['device']}; XLA_FLAGS: {os.environ.get('XLA_FLAGS') or '(none)'}; "
           f"jax {first['jax']}; {datetime.date.today().isoformat()}; robot {args.robot}; "
           f"{args.duration:g} s simulated per run, median of {args.repeats} interleaved runs", ""]
  for name, (root, devices, flags) in trees.items():
    label = (f"current tree on {devices} device(s)" + (f", XLA_FLAGS += {flags}" if flags else "")
             if name.startswith("current") else f"{name} ({root}), 1 device")
    lines += _table(f"**{label}**", rows[name]) + [""]
  olds = [n for n in trees if not n.startswith("current")]
  news = [n for n in trees if n.startswith("current")]
  pairs = [(new, old) for old in olds for new in news] + [(new, "current") for new in news[1:]]
  for new, old in pairs:
    lines += [f"**ratio {new} / {old}** (simulated walking time per wall-clock second)", "",
              "| batch | ratio | compile ratio | CPU-time ratio |", "|---:|---:|---:|---:|"]
    for new_r, old_r in zip(rows[new], rows[old]):
      lines.append(f"| {new_r['batch']} | {new_r['realtime'] / old_r['realtime']:.2f}x | "
                   f"{new_r['compile'] / max(old_r['compile'], 1e-9):.2f} | "
                   f"{old_r['cpu_per_step_us'] / new_r['cpu_per_step_us']:.2f}x |")
    lines.append("")
  if olds:
    layouts = [f"{r['batch']}: {r.get('layout', '?')}" for r in rows["current"]]
    lines += ["", "current tree's layout per batch (rollout._layout): " + ", ".join(layouts)]
    lines.append("")
  if breakdowns:
    names = list(breakdowns)
    lines += [f"**where a step goes** (batch {max(batches)}, bench/profile_step.py; us per step, "
              "profiler overhead per operation removed, and operations per step)", "",
              "| piece | " + " | ".join(f"{n} [us] | {n} ops" for n in names) + " |",
              "|---|" + "---:|---:|" * len(names)]
    for piece in breakdowns[names[0]]["pieces"]:
      cells = []
      for n in names:
        us, ops = breakdowns[n]["pieces"].get(piece, (0.0, 0))
        cells += [f"{us:.1f}", str(ops)]
      lines.append(f"| {piece} | " + " | ".join(cells) + " |")
    cells = []
    for n in names:
      cells += [f"{breakdowns[n]['total']:.1f}", str(breakdowns[n]['ops'])]
    lines.append("| whole step | " + " | ".join(cells) + " |")
  print("\n".join(lines))
  if args.json:
    pathlib.Path(args.json).write_text(json.dumps({"rows": rows, "breakdowns": breakdowns,
                                                   "info": info, "args": vars(args)}, indent=1))


if __name__ == "__main__":
  main()
