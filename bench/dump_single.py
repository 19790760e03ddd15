"""Final states (all leaves but the delay line) of a B=1 walk of each shipped gait, to
compare two trees bit for bit: PYTHONPATH=TREE python bench/dump_single.py OUT.npz SECONDS
in each tree, then numpy.array_equal leaf by leaf."""
import sys, json, numpy as np
import jax, jax.numpy as jnp
from jaxwalk.sim import rollout
from jaxwalk.sim.robot import load_robot
out = {}
for name in ["coman", "nao", "atlas", "walkman"]:
  robot = load_robot(name)
  x = np.asarray([json.load(open(f"robots/{name}/params/natural.json"))["params"][n] for n in robot.space.names])
  s = rollout.simulate(robot, x[None], duration=float(sys.argv[2]))
  for f in s._fields:
    if f == "delay": continue
    for j, leaf in enumerate(jax.tree_util.tree_leaves(getattr(s, f))):
      out[f"{name}.{f}.{j}"] = np.asarray(leaf)
np.savez(sys.argv[1], **out)
print("saved", len(out))
