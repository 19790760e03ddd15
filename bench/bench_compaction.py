"""A search-like batch with and without compaction, on one host device and on several.

    python bench/bench_compaction.py [--robot coman] [--batch 2000] [--duration 12]
                                     [--sigma 0.1] [--configs 1:none,1:32,2:none,2:32,1:32:2]
                                     [--stopped 0.5]

The batch is what a search generation walks: B parameter vectors drawn around the robot's
shipped natural gait (each moved by a normal draw of sigma times its range, clipped to its
bounds, seed 1), each on its own phase of the search's row of bumps with a push drawn as a
search's, so its walks end at very different times.  Each configuration `DEVICES:MIN[:FACTOR]` runs
rollout._simulate_fn with compact_min MIN ("none": never compacted) and compact_factor FACTOR
(default rollout.COMPACT_FACTOR) on DEVICES host devices
(sharded and synced as the optimizer runs it), once to compile and once timed; the table
gives the timed run, the first call (compile included), and whether its walks are the first
configuration's (steps walked, walk by walk).  With --stopped F each configuration runs once
more with its first F of the walks not walking (walker.initial_states' walking mask: a sweep's
stopped instances), and "same walks" then compares the walking ones with that configuration's
full batch.  Run it on an otherwise idle machine: the host device count is fixed when jax
starts, so this forces the largest count asked for.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def main(argv=None) -> None:
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--batch", type=int, default=2000)
  ap.add_argument("--duration", type=float, default=12.0)
  ap.add_argument("--sigma", type=float, default=0.1)
  ap.add_argument("--configs", default="1:none,1:32,2:none,2:32")
  ap.add_argument("--stopped", type=float, default=0.0,
                  help="also run each configuration with this share of the walks not walking")
  args = ap.parse_args(argv)
  configs = []
  for c in args.configs.split(","):
    d, m, *f = c.split(":")
    configs.append((int(d), None if m == "none" else int(m), int(f[0]) if f else None))
  most = max(c[0] for c in configs)
  if most > 1:
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                               f" --xla_force_host_platform_device_count={most}").strip()
  sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
  import jax
  import jax.numpy as jnp
  import numpy as np
  from jaxwalk.assembly.config import ROBOTS_DIR
  from jaxwalk.model.contact import Ground
  from jaxwalk.search import sharding
  from jaxwalk.sim import rollout as R
  from jaxwalk.sim.robot import load_robot

  robot = load_robot(args.robot)
  nat = json.loads((ROBOTS_DIR / args.robot / "params" / "natural.json").read_text())
  x0 = np.array([nat["params"][n] for n in robot.space.names])
  lo, hi = robot.space.lower, robot.space.upper
  rng = np.random.default_rng(1)
  B, n = args.batch, robot.steps(args.duration)
  x = jnp.asarray(np.clip(x0 + rng.normal(0, args.sigma, (B, 20)) * (hi - lo), lo, hi), jnp.float32)
  g = robot.gains
  height, half, period = (g["search.bump_height"], g["search.bump_half_width"],
                          g["search.bump_period"])
  ground = Ground(slope=jnp.zeros(B), height=jnp.full(B, height), half_width=jnp.full(B, half),
                  period=jnp.full(B, period), phase=jnp.asarray(rng.uniform(0, period, B)))
  ground = jax.tree_util.tree_map(lambda a: jnp.asarray(a, jnp.float32), ground)
  push = R.push_speeds(jax.random.PRNGKey(1), B, robot.perturbation_speed)
  def twice(f, *call_args):
    """(result, seconds of the second call, of the first: compile included)."""
    t = time.perf_counter(); jax.block_until_ready(f(*call_args)); t_first = time.perf_counter() - t
    t = time.perf_counter(); st = jax.block_until_ready(f(*call_args))
    return st, time.perf_counter() - t, t_first

  rows, first = [], None
  for devices, minimum, factor in configs:
    cm = 10**9 if minimum is None else minimum
    factor = factor or R.COMPACT_FACTOR
    f = R._simulate_fn(robot, n, compact_min=cm, compact_factor=factor,
                       sync_axis=sharding.AXIS if devices > 1 else None)
    if devices > 1:
      f = sharding.shard_batch(f, sharding.make_mesh(devices))
    st, t_run, t_first = twice(f, x, ground, push)
    steps = np.asarray(st.steps_alive)
    same = "-" if first is None else ("yes" if np.array_equal(steps, first) else
                                      f"no ({int(np.sum(steps != first))} differ)")
    first = steps if first is None else first
    sizes = R.compaction_sizes(B // devices, cm, factor)
    name = "none" if minimum is None else minimum
    rows.append((devices, name, "/".join(map(str, sizes)), "-",
                 t_run, t_first, same, float(np.median(steps)) * robot.cfg.dt, float(steps.max()) * robot.cfg.dt))
    print(rows[-1], flush=True)
    if args.stopped > 0:
      walking = np.arange(B) >= int(round(args.stopped * B))
      st, t_run, t_first = twice(f, x, ground, push, jnp.asarray(walking))
      part = np.asarray(st.steps_alive)
      ok = np.array_equal(part[walking], steps[walking]) and not part[~walking].any()
      same = "yes" if ok else f"no ({int(np.sum(part[walking] != steps[walking]))} differ)"
      rows.append((devices, name, "/".join(map(str, sizes)), f"{100 * args.stopped:.0f}%",
                   t_run, t_first, same, float(np.median(part[walking])) * robot.cfg.dt,
                   float(part.max()) * robot.cfg.dt))
      print(rows[-1], flush=True)
  print(f"\n{args.robot}, {B} walks of up to {args.duration:g} s over the search's bumps, sigma {args.sigma}, "
        f"{jax.devices()[0].platform}\n")
  print("| devices | compact_min | batch sizes per device | not walking | run [s] | first call [s] | same walks | median / longest walk [s] |")
  print("|---:|---:|---|---:|---:|---:|---|---:|")
  for d, m, sz, off, tr, tf, same, med, mx in rows:
    print(f"| {d} | {m} | {sz} | {off} | {tr:.1f} | {tf:.1f} | {same} | {med:.2f} / {mx:.2f} |")


if __name__ == "__main__":
  main()
