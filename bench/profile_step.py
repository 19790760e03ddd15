"""Where one walker step's time goes, measured inside the real compiled step.

    python bench/profile_step.py [--robot coman] [--batch 100] [--steps 50]

Compiles the same batched scan of walker steps that bench_rollout.py times, runs it under
the JAX profiler, and attributes every executed XLA operation (a fused loop, a dot, a
LAPACK call, ...) to a piece of the model by the source file and function its HLO
metadata names (the innermost jaxwalk or MJX frame of the op's call stack).  Because the
pieces are measured inside one compiled program, their sum is the step, and fusion across
pieces is accounted to the piece that owns the fused loop's root.  Profiling adds a small
overhead per operation, so the absolute figures sit a little above bench_rollout.py's.
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import os
import re
import sys
import tempfile

import jax

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

PIECES = ("MJX rigid body", "sole points and Jacobians", "contact", "implicit solve",
          "muscles", "reflexes and state machine", "SEA", "energy", "bookkeeping")
# (file stem, function or None for any) -> piece; the first match walking outward from
# the innermost frame wins, so walker.py (the caller of everything) only gets its own ops.
_BY_FILE = {
    "contact": "contact", "muscle": "muscles", "geometry": "muscles",
    "reflex": "reflexes and state machine", "gait_state": "reflexes and state machine",
    "delay": "reflexes and state machine", "initiation": "reflexes and state machine",
    "upper_body": "reflexes and state machine", "actuator": "SEA", "energy": "energy",
    "fall": "bookkeeping", "walker": "bookkeeping", "rollout": "bookkeeping",
    "bench_rollout": "bookkeeping", "solve": "implicit solve", "kinematics": "MJX rigid body",
}
_PHYSICS_SOLVE = ("integrate", "solve", "ldl", "_factor", "_substitute")


def _piece(path: str, function: str) -> str | None:
  if "/mjx/" in path:
    return "MJX rigid body"
  stem = os.path.splitext(os.path.basename(path))[0]
  if stem == "physics":
    return "implicit solve" if function.startswith(_PHYSICS_SOLVE) else "sole points and Jacobians"
  return _BY_FILE.get(stem)


def _tables(hlo: str):
  """(stack frame id -> [(file, function), ...] innermost first) from the module's tables."""
  def section(name):
    m = re.search(rf"^{name}\n(.*?)(?:\n\n|\n(?=[A-Z][A-Za-z]+\n))", hlo, re.S | re.M)
    return m.group(1).splitlines() if m else []
  files = {int(a): b.strip('"') for a, b in (l.split(" ", 1) for l in section("FileNames"))}
  funcs = {int(a): b.strip('"') for a, b in (l.split(" ", 1) for l in section("FunctionNames"))}
  locs = {}
  for l in section("FileLocations"):
    i = int(l.split(" ", 1)[0])
    locs[i] = (files.get(int(re.search(r"file_name_id=(\d+)", l).group(1)), "?"),
               funcs.get(int(re.search(r"function_name_id=(\d+)", l).group(1)), "?"))
  frames = {}
  for l in section("StackFrames"):
    i = int(l.split(" ", 1)[0])
    frames[i] = (int(re.search(r"file_location_id=(\d+)", l).group(1)),
                 int(re.search(r"parent_frame_id=(\d+)", l).group(1)))

  def stack(fid):
    out, seen = [], set()
    while fid in frames and fid not in seen:
      seen.add(fid)
      loc, parent = frames[fid]
      out.append(locs.get(loc, ("?", "?")))
      fid = parent
    return out
  return stack


def attribute(hlo: str) -> dict[str, str]:
  """HLO instruction name -> piece, for every instruction with a stack frame."""
  stack = _tables(hlo)
  out = {}
  for m in re.finditer(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=.*?stack_frame_id=(\d+)", hlo, re.M):
    piece = None
    for path, function in stack(int(m.group(2))):
      piece = _piece(path, function)
      if piece is not None:
        break
    out[m.group(1)] = piece or "bookkeeping"
  return out


def profile(fn, args, steps: int, runs: int = 2):
  """Per-op total microseconds per step from a profiler trace of `runs` calls of fn."""
  jax.block_until_ready(fn(*args))
  with tempfile.TemporaryDirectory() as tmp:
    jax.profiler.start_trace(tmp, create_perfetto_trace=True)
    for _ in range(runs):
      jax.block_until_ready(fn(*args))
    jax.profiler.stop_trace()
    path = sorted(glob.glob(f"{tmp}/**/*.trace.json.gz", recursive=True))[-1]
    trace = json.load(gzip.open(path))
  events = trace["traceEvents"] if isinstance(trace, dict) else trace
  per_op = collections.Counter()
  for e in events:
    if e.get("ph") == "X":
      per_op[e["name"]] += e["dur"] / (runs * steps)
  return per_op


def breakdown(robot, batch: int, steps: int = 50):
  """{piece: (us per step, ops per step)} of the walker step at this batch size."""
  from bench_rollout import _states, full_step_fn
  rp, st = _states(robot, batch)
  fn = full_step_fn(robot, steps)
  hlo = fn.lower(st, rp).compile().as_text()
  owner = attribute(hlo)
  per_op = profile(fn, (st, rp), steps)
  out = {p: [0.0, 0] for p in PIECES}
  for name, us in per_op.items():
    if name in owner:
      out[owner[name]][0] += us
      out[owner[name]][1] += 1
  return {p: tuple(v) for p, v in out.items()}


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--batch", type=int, default=100)
  ap.add_argument("--steps", type=int, default=50)
  args = ap.parse_args(argv)
  from jaxwalk.robot import load_robot
  rows = breakdown(load_robot(args.robot), args.batch, args.steps)
  total = sum(us for us, _ in rows.values())
  print(f"| piece (batch {args.batch}) | per step [us] | share | operations |")
  print("|---|---:|---:|---:|")
  for p, (us, n) in rows.items():
    print(f"| {p} | {us:.1f} | {100 * us / total:.0f}% | {n} |")
  print(f"| whole step (profiled) | {total:.1f} | 100% | {sum(n for _, n in rows.values())} |")


if __name__ == "__main__":
  main()
