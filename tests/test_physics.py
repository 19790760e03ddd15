"""The step's rigid-body dynamics against plain MuJoCo, both engines against each other in
contact, and the sole points' motion against finite differences."""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from conftest import SLOW
from jaxwalk.model import contact
from jaxwalk.sim import physics
from jaxwalk.sim import planar
from jaxwalk.sim.robot import load_robot

ROBOT = load_robot("coman")
PM = ROBOT.physics
M = ROBOT.mj_model
NO_CONTACT = contact.ContactParams(k_z=1e-9, d_z=0.0, k_xy=1e-9, d_xy=0.0, mu=0.0, stiction_speed=0.0)
f32 = lambda a: jnp.asarray(a, jnp.float32)
CSTATE = contact.init(PM.sole_points.shape[:2])


def _random_state(seed, lift=1.0):
  rng = np.random.default_rng(seed)
  q = ROBOT.qpos0 + rng.normal(0, 0.3, M.nq)
  q[1] += lift   # lifted by 1 m: in the air, no contact
  v = rng.normal(0, 1.0, M.nv)
  tau = rng.normal(0, 10.0, M.nv)
  tau[:3] = 0.0
  return q, v, tau


_step = {}


def _accelerations(engine, q, v, tau, cp):
  """qacc of one jitted step of `engine` (compiled once per engine)."""
  if engine not in _step:
    pm = PM._replace(engine=engine)

    def fn(q, v, tau):
      obs, _ = physics.observe(pm, q, v, CSTATE, contact.flat_ground_height, cp)
      return physics.integrate(pm, obs, q, v, tau), obs
    _step[engine] = jax.jit(fn)
  (q1, v1), obs = _step[engine](f32(q), f32(v), f32(tau))
  return (np.asarray(v1) - v) / PM.dt, np.asarray(q1), obs


@pytest.mark.parametrize("engine", physics.PHYSICS_ENGINES)
@pytest.mark.parametrize("seed", [0, 1])
def test_acceleration_matches_mujoco(engine, seed):
  q, v, tau = _random_state(seed)
  d = mujoco.MjData(M)
  d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, v, tau
  mujoco.mj_forward(M, d)
  qacc, q1, obs = _accelerations(engine, q, v, tau, ROBOT.contact)
  assert float(np.asarray(obs.foot_load).max()) == 0.0
  np.testing.assert_allclose(qacc, d.qacc, rtol=2e-3, atol=2e-3 * np.abs(d.qacc).max())
  # Semi-implicit Euler: positions move with the new velocity.
  np.testing.assert_allclose(q1, q + PM.dt * (v + PM.dt * qacc), atol=1e-5)
  np.testing.assert_allclose(np.asarray(obs.com)[[0, 2]], d.subtree_com[1][[0, 2]], atol=1e-5)
  np.testing.assert_allclose(np.asarray(obs.pelvis)[[0, 2]], d.xpos[PM.pelvis_body][[0, 2]], atol=1e-5)


def test_engines_agree_in_contact():
  """Feet pressed into the ground: the contact wrench and the implicit damping enter the
  articulated-body algorithm (planar) and the tree-sparse solve (mjx) the same way."""
  rng = np.random.default_rng(5)
  q = ROBOT.qpos0.copy()
  q[1] -= 0.002                       # standing, 2 mm deeper than at rest
  v = rng.normal(0, 0.2, M.nv)
  tau = rng.normal(0, 5.0, M.nv)
  tau[:3] = 0.0
  a_planar, _, obs = _accelerations("planar", q, v, tau, ROBOT.contact)
  a_mjx, _, _ = _accelerations("mjx", q, v, tau, ROBOT.contact)
  assert float(np.asarray(obs.foot_load).sum()) > ROBOT.weight   # loaded, damping active
  np.testing.assert_allclose(a_planar, a_mjx, rtol=1e-3, atol=1e-3 * np.abs(a_mjx).max())


def test_point_velocities_match_finite_differences():
  q, v, _ = _random_state(3)
  _, _, obs = _accelerations("planar", q, v, np.zeros(M.nv), NO_CONTACT)
  d = mujoco.MjData(M)
  sites = [i for i in range(M.nsite) if M.site(i).name.startswith("contact_")]
  h = 1e-6
  pos = []
  for sign in (-1, 1):
    d.qpos[:] = q + sign * h * v
    mujoco.mj_kinematics(M, d)
    pos.append(d.site_xpos[sites].copy())
  fd = ((pos[1] - pos[0]) / (2 * h)).reshape(2, -1, 3)
  np.testing.assert_allclose(np.asarray(obs.point_vel)[..., [0, 2]], fd[..., [0, 2]], atol=2e-3)
  np.testing.assert_allclose(np.asarray(obs.points)[..., [0, 2]], pos[0].reshape(2, -1, 3)[..., [0, 2]],
                             atol=1e-4)


def test_com_velocity_matches_mujoco():
  q, v, _ = _random_state(4)
  d = mujoco.MjData(M)
  h = 1e-6
  com = []
  for sign in (-1, 1):
    d.qpos[:] = q + sign * h * v
    mujoco.mj_forward(M, d)
    com.append(d.subtree_com[1].copy())
  _, _, obs = _accelerations("planar", q, v, np.zeros(M.nv), NO_CONTACT)
  np.testing.assert_allclose(np.asarray(obs.com_vel)[[0, 2]], ((com[1] - com[0]) / (2 * h))[[0, 2]], atol=2e-3)


def test_tree_solve_matches_a_dense_solve():
  """MuJoCo's sparse LDL^T of the mass matrix, unrolled, against numpy on M + a chain term."""
  rng = np.random.default_rng(0)
  d = mujoco.MjData(M)
  d.qpos[:] = ROBOT.qpos0 + rng.normal(0, 0.3, M.nq)
  mujoco.mj_forward(M, d)
  full = np.zeros((M.nv, M.nv))
  mujoco.mj_fullM(M, d, full)
  chain = np.array(PM.foot_dofs[0])
  a = rng.normal(size=(len(chain), len(chain)))
  full[np.ix_(chain, chain)] += a @ a.T            # keeps the tree sparsity (one path)
  b = rng.normal(size=M.nv)
  parent = PM.dof_parent
  entries = {(i, j): jnp.float32(full[i, j]) for i in range(M.nv)
             for j in [i] + physics._ancestors(parent, i)}
  x = np.asarray(physics.tree_solve(parent, entries, [jnp.float32(x) for x in b]), np.float64)
  np.testing.assert_allclose(x, np.linalg.solve(full, b), rtol=1e-3, atol=1e-4)


def test_non_planar_model_is_refused():
  xml = """<mujoco><worldbody><body><joint type="hinge" axis="1 0 0"/>
           <geom size="0.1" mass="1"/></body></worldbody></mujoco>"""
  with pytest.raises(ValueError, match="not along y"):
    planar.from_mujoco(mujoco.MjModel.from_xml_string(xml))


def test_fence_changes_no_value():
  tree = (jnp.float32(1.5), [jnp.float32(-2.0), 3.0], {"a": jnp.float32(7.0)})
  out = jax.jit(lambda t: planar.fence(t, jnp.int32(0)))(tree)
  assert float(out[0]) == 1.5 and float(out[1][0]) == -2.0 and out[1][1] == 3.0
  assert float(out[2]["a"]) == 7.0


@pytest.mark.skipif(not SLOW, reason="two fresh processes (~45 s of CI's 15 min): "
                    "JAXWALK_SLOW_TESTS=1 (make test-all) runs it")
def test_fences_do_not_change_the_walk():
  """The CPU's fence points (planar.fences) only decide what XLA keeps in memory: 100 steps
  of a walk with and without them give the same state to float32 rounding (over seconds
  the walk's own chaos would grow the rounding differences)."""
  code = """
import json, sys, numpy as np, jax.numpy as jnp
from jaxwalk.sim import rollout
from jaxwalk.sim.robot import load_robot
r = load_robot("coman")
s = rollout._simulate_fn(r, 100)(jnp.asarray([r.space.gh10], jnp.float32), rollout.flat_ground(),
                                 jnp.zeros((1,), jnp.float32))
print(json.dumps([float(x) for x in np.asarray(s.qvel[0])]))
"""
  out = {}
  for label, fences in (("on", "kinematics,contact,pass2"), ("off", "")):
    env = dict(os.environ, JAXWALK_FENCES=fences)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    out[label] = np.array(eval(res.stdout.strip().splitlines()[-1]))
  np.testing.assert_allclose(out["on"], out["off"], rtol=1e-4, atol=1e-5)


def test_standing_robot_carries_its_weight_without_chatter():
  """Standing still on the ground for 0.25 s: the feet carry the weight, and no sole point's
  force flips between zero and a large value (PROTOTYPE-NOTES.md's chatter)."""
  def body(carry, _):
    q, v, cs = carry
    obs, cs = physics.observe(PM, q, v, cs, contact.flat_ground_height, ROBOT.contact)
    # Hold the joints with stiff PD torques so only the contact decides the motion.
    tau = jnp.zeros_like(v).at[3:].set(300.0 * (f32(ROBOT.qpos0)[3:] - q[3:]) - 3.0 * v[3:])
    q, v = physics.integrate(PM, obs, q, v, tau)
    return (q, v, cs), obs.forces.fz.reshape(-1)
  (q, v, _), fz = jax.lax.scan(body, (f32(ROBOT.qpos0), f32(np.zeros(M.nv)), CSTATE), None, length=500)
  fz = np.asarray(fz)
  total = fz[-100:].sum(axis=1)
  assert total.mean() == pytest.approx(ROBOT.weight, rel=0.01)
  # Per-point step-to-step changes stay small once settled.
  assert np.abs(np.diff(fz[-100:], axis=0)).max() < 5.0
