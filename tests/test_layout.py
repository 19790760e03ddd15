"""The step's batch layouts (rollout.LAYOUTS) against the reference one, on every robot.

"lanes" (walks on the last axis, fences offset by the shared step counter, the robot's
constants folded) and "single" (batch 1, unbatched) must be the same physics as the
reference layout, today's step before issue 18: the same accelerations from the same
states, to float32 rounding, and the same 2 s of each robot's shipped gait.
"""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import per_robot
from jaxwalk.assembly.config import ROBOTS_DIR
from jaxwalk.model import contact
from jaxwalk.sim import physics
from jaxwalk.sim import rollout
from jaxwalk.sim.robot import load_robot

ROBOTS = ("nao", "coman", "walkman", "atlas")


def _natural(name):
  shipped = json.loads((ROBOTS_DIR / name / "params" / "natural.json").read_text())
  robot = load_robot(name, torques=shipped.get("torques"))
  return robot, np.asarray([shipped["params"][n] for n in robot.space.names], np.float32)


def _states(robot, single_leg):
  """(q, v, tau) of 4 states, one per column: standing, single support on the right,
  double support (pressed 2 mm in, moving slowly), airborne (0.3 m up, fast).  single_leg: the
  left leg's (hip, knee, ankle) offsets that lift its foot."""
  rng = np.random.default_rng(3)
  nv = robot.mj_model.nv
  q0 = np.asarray(robot.qpos0, np.float64)
  z = robot.dof["root_z"]
  stand = q0.copy()
  single = q0.copy()
  single[z] -= 0.002
  for j, dq in zip(("hip_L", "knee_L", "ankle_L"), single_leg):
    single[robot.dof[j]] += dq
  double = q0.copy()
  double[z] -= 0.002
  air = q0 + rng.normal(0.0, 0.2, nv)
  air[z] = q0[z] + 0.3
  # Slow joints and no vertical speed on the ground (a rising sole would unload), fast in the air.
  slow = lambda: rng.normal(0, 0.05, nv) * (np.arange(nv) != z)
  vel = [np.zeros(nv), slow(), slow(), rng.normal(0, 2.0, nv)]
  tau = [rng.normal(0, 5.0, nv) * (robot.dof_actuator >= 0) for _ in range(4)]
  return (np.stack([stand, single, double, air], -1).astype(np.float32),
          np.stack(vel, -1).astype(np.float32), np.stack(tau, -1).astype(np.float32))


# Left-leg poses tried for single support (hinge signs differ between the models): the
# knee bent either way with the ankle turned back to keep the sole level, or the hip.
_LIFTS = [(0.0, 0.6, -0.3), (0.0, -0.6, 0.3), (-0.3, 0.6, -0.3), (0.3, -0.6, 0.3), (0.4, 0.0, -0.4),
          (-0.4, 0.0, 0.4)]


def _accelerations_fn(robot):
  """jit((q, v, tau) with 4 walks on the last axis) -> (lanes qacc, reference qacc, loads)."""
  pm = robot.physics
  cstate = contact.init(pm.sole_points.shape[:2])

  def one(q, v, tau, zero):
    obs, _ = physics.observe(pm, q, v, cstate, contact.flat_ground_height, robot.contact, zero)
    q1, v1 = physics.integrate(pm, obs, q, v, tau, zero)
    return (v1 - v) / pm.dt, obs.foot_load

  def fn(q, v, tau, zero):
    new, _ = jax.vmap(one, in_axes=(-1, -1, -1, None), out_axes=-1)(q, v, tau, zero)
    ref, load = jax.vmap(lambda a, b, c: one(a, b, c, None))(q.T, v.T, tau.T)
    return new, ref.T, load.T
  return jax.jit(fn)


@pytest.mark.parametrize("name", ROBOTS)
def test_lanes_accelerations_match_reference(name):
  robot = load_robot(name)
  fn = _accelerations_fn(robot)
  for lift in _LIFTS:
    q, v, tau = _states(robot, lift)
    new, ref, load = map(np.asarray, fn(q, v, tau, jnp.int32(0)))
    if load[0, 1] == 0 and load[1, 1] > 0:
      break
  # The states are what they claim: loads per foot (L, R) in each column.
  assert load[0, 0] > 0 and load[1, 0] > 0                 # standing
  assert load[0, 1] == 0 and load[1, 1] > 0                # single support on the right
  assert load[0, 2] > 0 and load[1, 2] > 0                 # double support
  assert load[0, 3] == 0 and load[1, 3] == 0               # airborne
  # float32 rounding: both evaluate the same expressions, grouped differently by XLA.
  for c in range(4):
    scale = np.abs(ref[:, c]).max()
    np.testing.assert_allclose(new[:, c], ref[:, c], rtol=1e-5, atol=2e-5 * scale, err_msg=f"state {c}")


@pytest.mark.parametrize("name", per_robot(ROBOTS, ("coman",)))
def test_shipped_gait_walks_the_same_first_two_seconds(name):
  """2 s (the initiation and the first steps) of the shipped gait, two walks laid out as
  "lanes", against the reference: every joint angle within 1e-3 rad.  ("single", batch 1,
  is what tests/test_shipped_params.py replays.)"""
  robot, x = _natural(name)
  n = robot.steps(2.0)
  ground, push = rollout.flat_ground(), jnp.zeros((2,), jnp.float32)
  params = jnp.asarray(np.tile(x[None], (2, 1)))
  ref = rollout._simulate_fn(robot, n, "reference")(params, ground, push)
  lanes = rollout._simulate_fn(robot, n, "lanes")(params, ground, push)
  assert int(np.min(ref.steps_alive)) == n
  for s in (lanes,):
    np.testing.assert_array_equal(np.asarray(s.steps_alive), np.asarray(ref.steps_alive))
    np.testing.assert_allclose(np.asarray(s.qpos)[:, 1:], np.asarray(ref.qpos)[:, 1:], atol=1e-3)
    np.testing.assert_allclose(np.asarray(s.qpos)[:, 0] + np.asarray(s.x_shift),
                               np.asarray(ref.qpos)[:, 0] + np.asarray(ref.x_shift), atol=1e-3)
