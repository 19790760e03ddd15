"""Rollout throughput: per-step latency and simulated steps per second against batch size.

    python bench/bench_rollout.py [--batches 100,400,1600,6400] [--steps 500] [--breakdown]

For each batch it jits a scan of `--steps` walker steps over a vmapped population of random
parameter vectors (every particle is stepped whether or not it has fallen, as in the
optimizer), runs it once to compile, then times `--repeats` runs and takes the median.
A 60 s CoMan generation takes 120,000 steps when any particle walks the whole minute, so the
table also gives that worst-case generation time.  --breakdown times the physics alone and
MJX's rigid-body pieces alone at the first batch size.  Prints a Markdown table last.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk import contact, physics, walker  # noqa: E402
from jaxwalk import rollout as rollout_mod  # noqa: E402
from jaxwalk.params import as_reflex_params  # noqa: E402
from jaxwalk.robot import load_robot  # noqa: E402
from jaxwalk.run import device_description  # noqa: E402


def _time(fn, *args, repeats):
  out = fn(*args)
  jax.block_until_ready(out)
  times = []
  for _ in range(repeats):
    t = time.perf_counter()
    jax.block_until_ready(fn(*args))
    times.append(time.perf_counter() - t)
  return float(np.median(times))


def _states(robot, batch, seed=0):
  u = jax.random.uniform(jax.random.PRNGKey(seed), (batch, 20))
  x = jnp.asarray(robot.space.from_unit(np.asarray(u)), jnp.float32)
  rp = as_reflex_params(x)
  return rp, rollout_mod._initial_states(robot, rp, jnp.zeros((batch,), jnp.float32))


def full_step_fn(robot, steps):
  ground = contact.flat_ground()

  def run(states, rp):
    body = lambda s, _: (jax.vmap(lambda ss, pp: walker.step(robot, pp, ss, ground, 10 ** 9)[0])(s, rp), None)
    return jax.lax.scan(body, states, None, length=steps)[0]
  return jax.jit(run)


def physics_fn(robot, steps):
  def one(s):
    obs, cs = physics.observe(robot.physics, s.qpos, s.qvel, s.contact, contact.flat_ground_height,
                              robot.contact)
    q, v = physics.integrate(robot.physics, obs, s.qpos, s.qvel, jnp.zeros_like(s.qvel))
    return s._replace(qpos=q, qvel=v, contact=cs)

  def run(states):
    return jax.lax.scan(lambda s, _: (jax.vmap(one)(s), None), states, None, length=steps)[0]
  return jax.jit(run)


def mjx_fn(robot, steps):
  from mujoco.mjx._src import smooth
  m = robot.physics.mjx_model

  def one(s):
    d = robot.physics.data_template.replace(qpos=s.qpos, qvel=s.qvel)
    for f in (smooth.kinematics, smooth.com_pos, smooth.crb, smooth.com_vel, smooth.rne):
      d = f(m, d)
    return s._replace(qvel=s.qvel + 1e-9 * (d.qfrc_bias + d._impl.M[0]))

  def run(states):
    return jax.lax.scan(lambda s, _: (jax.vmap(one)(s), None), states, None, length=steps)[0]
  return jax.jit(run)


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("--robot", default="coman")
  ap.add_argument("--batches", default="100,400,1600,6400")
  ap.add_argument("--steps", type=int, default=500)
  ap.add_argument("--repeats", type=int, default=3)
  ap.add_argument("--breakdown", action="store_true")
  args = ap.parse_args(argv)
  robot = load_robot(args.robot)
  dev = device_description()
  flags = os.environ.get("XLA_FLAGS", "")
  rows = []
  for b in [int(x) for x in args.batches.split(",")]:
    rp, st = _states(robot, b)
    t0 = time.perf_counter()
    fn = full_step_fn(robot, args.steps)
    jax.block_until_ready(fn(st, rp))
    compile_s = time.perf_counter() - t0
    sec = _time(fn, st, rp, repeats=args.repeats)
    per_step = sec / args.steps
    rows.append((b, compile_s, per_step * 1e6, b / per_step, per_step * robot.steps(60.0)))
    print(f"batch {b}: {per_step * 1e6:.1f} us/step, {b / per_step / 1e6:.3f} M steps/s", flush=True)
  breakdown = []
  if args.breakdown:
    b = int(args.batches.split(",")[0])
    rp, st = _states(robot, b)
    full = rows[0][2]
    for name, fn, fargs in (("physics (MJX + contact + implicit solve)", physics_fn(robot, args.steps), (st,)),
                            ("MJX rigid-body pieces only", mjx_fn(robot, args.steps), (st,))):
      us = _time(fn, *fargs, repeats=args.repeats) / args.steps * 1e6
      breakdown.append((name, us, 100 * us / full))
  print()
  print(f"device: {dev}; XLA_FLAGS: {flags or '(none)'}; jax {jax.__version__}; "
        f"{datetime.date.today().isoformat()}; {args.steps} steps timed, median of {args.repeats}")
  print("| batch | compile [s] | per step [us] | simulated steps/s | 60 s generation [s] |")
  print("|---:|---:|---:|---:|---:|")
  for b, c, us, sps, gen in rows:
    print(f"| {b} | {c:.1f} | {us:.1f} | {sps / 1e6:.3f} M | {gen:.1f} |")
  if breakdown:
    print()
    print(f"| part of a step (batch {args.batches.split(',')[0]}) | per step [us] | share |")
    print("|---|---:|---:|")
    print(f"| full walker step | {rows[0][2]:.1f} | 100% |")
    for name, us, share in breakdown:
      print(f"| {name} | {us:.1f} | {share:.0f}% |")


if __name__ == "__main__":
  main()
