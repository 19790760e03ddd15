"""Walk-level engine check (issue 20 item 6): the planar engine against MJX over the first 2 s
of each robot's shipped gait (its initiation: standing, leaning, the first weight shift), in
the torque variant its params file records.

Both engines step the same walker (contact, muscles, actuators); only the rigid-body
dynamics differ (planar: articulated-body algorithm; mjx: MJX's terms and a tree-sparse
solve, jaxwalk/sim/physics.py), so the joint angles may differ by float32 rounding only.
On CoMan that drift is 1.0e-5 rad after 2 s (this 2-core CPU, 2026-12-17, one walk), and
it stays that small while the gait is in initiation; once the reflexes take over, threshold
events (stance switches, stops) amplify rounding into 0.04 rad within 0.5 s, which is not
an engine difference.  The tolerance, 1e-4 rad, is ten times the rounding drift and a
hundredth of how far the joints themselves move in these 2 s (checked below), so a wrong
dynamics term shows while rounding does not.

Cost: each engine compiles once per robot, about 40 s (planar) and 100 s (mjx) on this
2-core CPU.  CoMan runs by default; JAXWALK_SLOW_TESTS=1 runs all four robots (5 min 4 s
for the four on this 2-core CPU, 2026-12-17, all within the tolerance).
"""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.assembly.config import ROBOTS_DIR
from conftest import per_robot
from jaxwalk.assembly.params import as_reflex_params
from jaxwalk.model.contact import flat_ground
from jaxwalk.sim import walker
from jaxwalk.sim.robot import load_robot

SECONDS = 2.0
EVERY = 20          # steps between compared samples
TOLERANCE = 1e-4    # [rad], see the module docstring
ROBOTS = per_robot(("coman", "nao", "walkman", "atlas"), ("coman",))   # about 2.5 min per robot


def _trajectory(robot, x, n_steps):
  """qpos every EVERY steps of one walk, compiled once for this robot and engine."""
  ground = flat_ground()

  @jax.jit
  def run(p):
    def frame(s, k0):
      body = lambda s, k: (walker.step(robot, p, s, ground, k, 10 ** 9)[0], None)
      s, _ = jax.lax.scan(body, s, k0 + jnp.arange(EVERY, dtype=jnp.int32))
      return s, s.qpos
    starts = EVERY * jnp.arange(n_steps // EVERY, dtype=jnp.int32)
    return jax.lax.scan(frame, walker.init(robot, p), starts)[1]

  return np.asarray(run(as_reflex_params(jnp.asarray(x, jnp.float32))))


@pytest.mark.parametrize("name", ROBOTS)
def test_planar_and_mjx_walk_alike(name):
  shipped = json.loads((ROBOTS_DIR / name / "params" / "natural.json").read_text())
  base = load_robot(name, torques=shipped.get("torques"))
  x = [shipped["params"][n] for n in base.space.names]
  n = base.steps(SECONDS)
  q = {eng: _trajectory(dataclasses.replace(base, physics=base.physics._replace(engine=eng)), x, n)
       for eng in ("planar", "mjx")}
  assert np.all(np.isfinite(q["planar"])) and np.all(np.isfinite(q["mjx"]))
  joints = np.abs(q["planar"] - q["mjx"])[:, 3:]    # every joint angle (not the root dofs)
  assert joints.max() < TOLERANCE, (name, float(joints.max()))
  # The walk did something: the joints moved far more than the engines differ.
  assert np.abs(q["planar"][-1, 3:] - q["planar"][0, 3:]).max() > 100 * TOLERANCE
