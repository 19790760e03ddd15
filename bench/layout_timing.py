"""Interleaved timing of step layouts and fence sets in one process (CoMan's natural gait).

    python bench/layout_timing.py BATCH single,single@none,reference

LAYOUT@FENCES sets JAXWALK_FENCES for that compile (none = no fences, a+b = a,b); 2.5 s
walks, 5 interleaved runs, medians of wall and process CPU time.
"""
import sys, time, json, os, statistics
import jax, jax.numpy as jnp, numpy as np
from jaxwalk.sim import rollout
from jaxwalk.sim.robot import load_robot
robot = load_robot("coman")
B = int(sys.argv[1]); specs = sys.argv[2].split(",")
x = np.asarray([json.loads((robot.cfg.folder / "params/natural.json").read_text())["params"][n] for n in robot.space.names])
params = jnp.asarray(np.tile(x[None], (B, 1)), jnp.float32)
n0 = robot.steps(2.5)
args = (params, rollout.flat_ground(), jnp.zeros((B,), jnp.float32))
fns, tw, tc = {}, {}, {}
for i, spec in enumerate(specs):
  lay, _, fences = spec.partition("@")
  if fences: os.environ["JAXWALK_FENCES"] = fences.replace("none", "").replace("+", ",")
  else: os.environ.pop("JAXWALK_FENCES", None)
  fns[spec] = rollout._simulate_fn(robot, n0 + i, lay)
  t0 = time.perf_counter(); jax.block_until_ready(fns[spec](*args)); print(spec, "first", round(time.perf_counter() - t0, 1), flush=True)
  tw[spec], tc[spec] = [], []
for _ in range(5):
  for spec in specs:
    t0, c0 = time.perf_counter(), time.process_time(); jax.block_until_ready(fns[spec](*args))
    tw[spec].append(time.perf_counter() - t0); tc[spec].append(time.process_time() - c0)
for spec in specs:
  w, c = statistics.median(tw[spec]), statistics.median(tc[spec])
  print(f"{spec}: wall {1e6*w/n0:.1f} us/step ({1e6*w/n0/B:.2f}/walk), cpu {1e6*c/n0:.1f} us/step")
