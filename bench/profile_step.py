"""Where one walker step's time goes, measured inside the real compiled step.

    python bench/profile_step.py [--robot coman] [--batch 100]

Compiles the batched rollout that bench_rollout.py times (the shipped natural gait, B
copies), runs it under
the JAX profiler, and attributes every executed XLA operation (a fused loop, a dot, a
LAPACK call, ...) to a piece of the model by the source file and function its HLO
metadata names (the innermost jaxwalk or MJX frame of the op's call stack).  Because the
pieces are measured inside one compiled program, their sum is the step, and a fusion across
pieces is accounted to the piece that owns most of its fused instructions.  Profiling adds a cost
per operation; it is estimated from the unprofiled wall time and removed.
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
import time

import jax

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

PIECES = ("rigid body (kinematics, M, bias)", "sole points and foot motion", "contact",
          "implicit solve", "muscles", "reflexes and state machine", "SEA", "energy", "bookkeeping")
_RIGID, _SOLE, _SOLVE = PIECES[0], PIECES[1], PIECES[3]
# (file stem, function or None for any) -> piece; the first match walking outward from
# the innermost frame wins, so walker.py (the caller of everything) only gets its own ops.
_BY_FILE = {
    "contact": "contact", "muscle": "muscles", "geometry": "muscles",
    "reflex": "reflexes and state machine", "gait_state": "reflexes and state machine",
    "delay": "reflexes and state machine", "initiation": "reflexes and state machine",
    "upper_body": "reflexes and state machine", "actuator": "SEA", "energy": "energy",
    "fall": "bookkeeping", "walker": "bookkeeping", "rollout": "bookkeeping",
    "smooth": _RIGID, "scan": _RIGID, "support": _RIGID, "math": _RIGID,
    "bench_rollout": "bookkeeping",
}
# physics.py and planar.py functions that belong to the solve (the rest is kinematics).
_SOLVE_FUNCTIONS = ("integrate", "solve", "system_entries", "_accelerations", "forward_dynamics")


def _piece(stack) -> str | None:
  """The piece of the innermost jaxwalk or MJX frame of `stack` [(file, function), ...]."""
  # planar.fence's frames belong to whoever fences: skip them.
  stack = [(p, f) for p, f in stack if not (p.endswith("planar.py") and "fence" in f)]
  for path, function in stack:
    stem = os.path.splitext(os.path.basename(path))[0]
    if stem == "walker" and function == "_muscle_outputs":
      return "muscles"
    if stem == "physics" and function == "_contact_forces":
      return "contact"
    if "/mjx/" in path or stem in ("physics", "planar"):
      functions = [f for p, f in stack if "/mjx/" in p or os.path.basename(p) in ("physics.py", "planar.py")]
      if any(k in f for f in functions for k in _SOLVE_FUNCTIONS):
        return _SOLVE
      if stem == "physics" and any(k in f for f in functions for k in ("observe", "foot_damping")) \
          and not any(k in f for f in functions for k in ("_bodies", "kinematics", "velocities")):
        return _SOLE
      return _RIGID
    if stem in _BY_FILE:
      return _BY_FILE[stem]
  return None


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


_INSTR = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=.*?stack_frame_id=(\d+)")
_COMPUTATION = re.compile(r"^(?:ENTRY\s+)?%?([\w.\-]+)\s.*\{$")
_CALLS = re.compile(r"calls=%?([\w.\-]+)")


def attribute(hlo: str) -> dict[str, str]:
  """HLO instruction name -> piece, for every instruction with a stack frame.

  A fusion goes to the piece that owns most of the instructions fused into it (each by its
  own stack), not to its root's: the fences' batching rule (planar._fence_group) roots a
  fenced piece's arithmetic at a dynamic-update-slice whose stack names only planar.py's
  fence, which sent every fence-rooted fusion to "bookkeeping" (BENCHMARKS.md, issue 18)."""
  stack = _tables(hlo)
  own, members, calls = {}, {}, {}
  computation = None
  for line in hlo.splitlines():
    c = _COMPUTATION.match(line)
    if c and "=" not in line.split("{")[0]:
      computation = c.group(1)
      continue
    m = _INSTR.match(line)
    if not m:
      continue
    name, piece = m.group(1), _piece(stack(int(m.group(2))))
    own[name] = piece
    members.setdefault(computation, []).append(piece)
    k = _CALLS.search(line)
    if k and " fusion(" in line:
      calls[name] = k.group(1)
  out = {}
  for name, piece in own.items():
    inner = [q for q in members.get(calls.get(name), []) if q is not None]
    if inner:
      piece = collections.Counter(inner).most_common(1)[0][0]
    out[name] = piece or "bookkeeping"
  return out


def profile(fn, args, steps: int, runs: int = 1):
  """(per-op microseconds per step, per-op calls per step) from a trace of `runs` calls."""
  jax.block_until_ready(fn(*args))
  with tempfile.TemporaryDirectory() as tmp:
    jax.profiler.start_trace(tmp, create_perfetto_trace=True)
    for _ in range(runs):
      jax.block_until_ready(fn(*args))
    jax.profiler.stop_trace()
    path = sorted(glob.glob(f"{tmp}/**/*.trace.json.gz", recursive=True))[-1]
    trace = json.load(gzip.open(path))
  events = trace["traceEvents"] if isinstance(trace, dict) else trace
  per_op, calls = collections.Counter(), collections.Counter()
  for e in events:
    if e.get("ph") == "X":
      per_op[e["name"]] += e["dur"] / (runs * steps)
      calls[e["name"]] += 1 / (runs * steps)
  return per_op, calls


def breakdown_of(fn, args, steps: int) -> dict:
  """Per-piece cost of the step inside the jitted rollout `fn(*args)` of `steps` steps.

  Returns {"pieces": {piece: (us per step, operations per step)}, "total": us, "ops": n,
  "overhead_us_per_op": the profiler's own cost per operation, removed from every piece}.
  The overhead is the profiled total minus the unprofiled wall time, spread evenly over
  the operations executed.
  """
  hlo = fn.lower(*args).compile().as_text()
  owner = attribute(hlo)
  jax.block_until_ready(fn(*args))
  t0 = time.perf_counter()
  jax.block_until_ready(fn(*args))
  wall_us = 1e6 * (time.perf_counter() - t0) / steps
  per_op, calls = profile(fn, args, steps)
  pieces = {p: [0.0, 0.0] for p in PIECES}
  for name, us in per_op.items():
    if name in owner:
      pieces[owner[name]][0] += us
      pieces[owner[name]][1] += calls[name]
  total_ops = sum(n for _, n in pieces.values())
  overhead = max(sum(us for us, _ in pieces.values()) - wall_us, 0.0) / max(total_ops, 1e-9)
  out = {p: (max(us - n * overhead, 0.0), int(round(n))) for p, (us, n) in pieces.items()}
  return {"pieces": out, "total": sum(us for us, _ in out.values()), "ops": int(round(total_ops)),
          "overhead_us_per_op": overhead}


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--batch", type=int, default=100)
  args = ap.parse_args(argv)
  import jax.numpy as jnp
  import numpy as np
  from jaxwalk.sim import rollout
  from jaxwalk.sim.robot import load_robot
  robot = load_robot(args.robot)
  shipped = robot.cfg.folder / "params" / "natural.json"
  x = np.asarray([json.loads(shipped.read_text())["params"][n] for n in robot.space.names])
  params = jnp.asarray(np.tile(x[None], (args.batch, 1)), jnp.float32)
  # One chunk of the early-stopping loop: the profiler keeps a bounded number of events.
  n = rollout.CHUNK
  fn = rollout._simulate_fn(robot, n)
  res = breakdown_of(fn, (params, rollout.flat_ground(), jnp.zeros((args.batch,), jnp.float32)), n)
  print(f"| piece (batch {args.batch}) | per step [us] | share | operations per step |")
  print("|---|---:|---:|---:|")
  for p, (us, k) in res["pieces"].items():
    print(f"| {p} | {us:.1f} | {100 * us / max(res['total'], 1e-9):.0f}% | {k} |")
  print(f"| whole step | {res['total']:.1f} | 100% | {res['ops']} |")
  print(f"(profiler overhead removed: {res['overhead_us_per_op']:.2f} us per operation)")


if __name__ == "__main__":
  main()
