"""Replay a robot's shipped natural gait under several step layouts (rollout.LAYOUTS).

    python bench/replay_layouts.py ROBOT reference,single,lanes

rollout.simulate of robots/ROBOT/params/natural.json under its recorded torques variant for
its duration, batch 1 (batch 2 for lanes); prints the stored metrics and each layout's.
"""
import sys, json
import jax, jax.numpy as jnp, numpy as np
from jaxwalk.sim import rollout as R
from jaxwalk.assembly.config import ROBOTS_DIR
from jaxwalk.sim.robot import load_robot
name = sys.argv[1]; layouts = sys.argv[2].split(",")
path = ROBOTS_DIR / name / "params" / "natural.json"
sh = json.loads(path.read_text())
robot = load_robot(name, torques=sh.get("torques"))
x = jnp.asarray([[sh["params"][n] for n in robot.space.names]], jnp.float32)
print("stored", {k: sh["metrics"][k] for k in ("time_walked", "distance", "average_speed", "cost_of_transport", "fitness", "fell")})
for lay in layouts:
  B = 2 if lay == "lanes" else 1
  xs = jnp.tile(x, (B, 1))
  s = R.simulate(robot, xs, duration=sh["duration"], layout=lay)
  m = R.metrics_dict(R.metrics(robot, s, sh["duration"], jnp.float32(sh["target_speed"] or 0.0), sh["target_speed"] is not None), 0)
  print(lay, {k: m[k] for k in ("time_walked", "distance", "average_speed", "cost_of_transport", "fitness", "fell")}, flush=True)
