"""Count the device kernels one walker step launches, from the compiled HLO.

    python bench/hlo_kernels.py [--robot coman] [--batch 100]

Compiles a scan of walker steps over a vmapped batch (as bench_rollout.py does) and reads
the optimized HLO text: every instruction of the scan's while body that is not pure
bookkeeping (parameter, tuple, get-tuple-element, bitcast, constant) becomes one kernel
launch on a GPU (a fusion, a custom call such as a cuSOLVER factorization, a copy, ...).
Nested loops and conditionals inside the body are listed separately.  On the CPU the same
count says how many separate loops XLA emits per step.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import sys

import jax

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

_FREE = {"parameter", "tuple", "get-tuple-element", "bitcast", "constant", "after-all",
         "partition-id", "replica-id", "opt-barrier"}
_INSTR = re.compile(r"^\s*(ROOT\s+)?%?[\w.\-]+\s*=\s*[^=]*?\s([a-z][a-z0-9\-]*)\(", re.M)


def computations(hlo: str) -> dict[str, str]:
  """Computation name -> body text of an HLO module dump."""
  out, name, lines = {}, None, []
  for line in hlo.splitlines():
    m = re.match(r"^(ENTRY\s+)?%?([\w.\-]+)\s.*\{\s*$", line)
    if m and not line.startswith(" "):
      name, lines = m.group(2), []
      continue
    if line.startswith("}") and name is not None:
      out[name] = "\n".join(lines)
      name = None
      continue
    if name is not None:
      lines.append(line)
  return out


def opcodes(body: str) -> collections.Counter:
  return collections.Counter(m.group(2) for m in _INSTR.finditer(body))


def kernel_count(hlo: str) -> tuple[int, collections.Counter, str]:
  """Kernels per iteration of the largest while body (the step loop)."""
  comps = computations(hlo)
  bodies = re.findall(r"body=%?([\w.\-]+)", hlo)
  if not bodies:
    raise ValueError("no while loop in the compiled module")
  body = max(bodies, key=lambda b: len(comps.get(b, "")))
  ops = opcodes(comps[body])
  launches = collections.Counter({k: v for k, v in ops.items() if k not in _FREE})
  return sum(launches.values()), launches, body


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--batch", type=int, default=100)
  args = ap.parse_args(argv)
  from bench_rollout import _states, full_step_fn  # noqa: E402
  from jaxwalk.robot import load_robot
  robot = load_robot(args.robot)
  rp, st = _states(robot, args.batch)
  hlo = full_step_fn(robot, 10).lower(st, rp).compile().as_text()
  n, ops, body = kernel_count(hlo)
  print(f"{jax.devices()[0].platform}: {n} kernel launches per step (while body {body}, batch {args.batch})")
  for op, c in ops.most_common():
    print(f"  {op:<20} {c}")


if __name__ == "__main__":
  main()
