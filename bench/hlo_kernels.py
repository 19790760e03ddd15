"""Count the device kernels one walker step launches, from the compiled HLO.

    python bench/hlo_kernels.py [--robot coman] [--batch 100]

Compiles the batched rollout (jaxwalk.sim.rollout's early-stopping loop of scans) and reads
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
  import jax.numpy as jnp
  from jaxwalk.sim import rollout
  from jaxwalk.sim.robot import load_robot
  robot = load_robot(args.robot)
  params = jnp.tile(jnp.asarray(robot.space.gh10, jnp.float32)[None], (args.batch, 1))
  fn = rollout._simulate_fn(robot, robot.steps(3.0))
  hlo = fn.lower(params, rollout.flat_ground(), jnp.zeros((args.batch,), jnp.float32)).compile().as_text()
  n, ops, body = kernel_count(hlo)
  print(f"{jax.devices()[0].platform}: {n} kernel launches per step (while body {body}, batch {args.batch})")
  for op, c in ops.most_common():
    print(f"  {op:<20} {c}")


if __name__ == "__main__":
  main()
