"""The MJX step against plain MuJoCo, and the sole-point Jacobians against finite differences."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from jaxwalk import contact, physics
from jaxwalk.robot import load_robot

ROBOT = load_robot("coman")
PM = ROBOT.physics
NO_CONTACT = contact.ContactParams(k_z=1e-9, d_z=0.0, k_xy=1e-9, d_xy=0.0, mu=0.0, stiction_speed=0.0)


def _random_state(seed):
  rng = np.random.default_rng(seed)
  q = ROBOT.qpos0 + rng.normal(0, 0.3, ROBOT.mj_model.nq)
  q[1] += 1.0   # in the air: no contact
  v = rng.normal(0, 1.0, ROBOT.mj_model.nv)
  tau = rng.normal(0, 10.0, ROBOT.mj_model.nv)
  tau[:3] = 0.0
  return q, v, tau


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_acceleration_matches_mujoco(seed):
  q, v, tau = _random_state(seed)
  m = ROBOT.mj_model
  d = mujoco.MjData(m)
  d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, v, tau
  mujoco.mj_forward(m, d)
  f32 = lambda a: jnp.asarray(a, jnp.float32)
  obs, _ = physics.observe(PM, f32(q), f32(v), contact.init(len(PM.site_ids)),
                           contact.flat_ground_height, NO_CONTACT)
  q1, v1 = physics.integrate(PM, obs, f32(q), f32(v), f32(tau))
  qacc = (np.asarray(v1) - v) / PM.dt
  np.testing.assert_allclose(qacc, d.qacc, rtol=2e-3, atol=2e-2 * np.abs(d.qacc).max())
  # Semi-implicit Euler: positions move with the new velocity.
  np.testing.assert_allclose(np.asarray(q1), q + PM.dt * np.asarray(v1), atol=1e-5)


def test_point_velocities_match_finite_differences():
  q, v, _ = _random_state(3)
  f32 = lambda a: jnp.asarray(a, jnp.float32)
  obs, _ = physics.observe(PM, f32(q), f32(v), contact.init(len(PM.site_ids)),
                           contact.flat_ground_height, NO_CONTACT)
  m = ROBOT.mj_model
  d = mujoco.MjData(m)
  h = 1e-6
  pos = []
  for sign in (-1, 1):
    d.qpos[:] = q + sign * h * v
    mujoco.mj_kinematics(m, d)
    pos.append(d.site_xpos[PM.site_ids].copy())
  fd = (pos[1] - pos[0]) / (2 * h)
  np.testing.assert_allclose(np.asarray(obs.point_vel), fd, atol=2e-3)


def test_com_velocity_matches_mujoco():
  q, v, _ = _random_state(4)
  m = ROBOT.mj_model
  d = mujoco.MjData(m)
  h = 1e-6
  com = []
  for sign in (-1, 1):
    d.qpos[:] = q + sign * h * v
    mujoco.mj_forward(m, d)
    com.append(d.subtree_com[1].copy())
  f32 = lambda a: jnp.asarray(a, jnp.float32)
  obs, _ = physics.observe(PM, f32(q), f32(v), contact.init(len(PM.site_ids)),
                           contact.flat_ground_height, NO_CONTACT)
  np.testing.assert_allclose(np.asarray(obs.com_vel), (com[1] - com[0]) / (2 * h), atol=2e-3)


def test_standing_robot_carries_its_weight_without_chatter():
  """Standing still on the ground for 0.25 s: the feet carry the weight, and no sole point's
  force flips between zero and a large value (PROTOTYPE-NOTES.md's chatter)."""
  f32 = lambda a: jnp.asarray(a, jnp.float32)
  n_pts = len(PM.site_ids)
  hold = f32(np.zeros(ROBOT.mj_model.nv))

  def body(carry, _):
    q, v, cs = carry
    obs, cs = physics.observe(PM, q, v, cs, contact.flat_ground_height, ROBOT.contact)
    # Hold the joints with stiff PD torques so only the contact decides the motion.
    tau = jnp.zeros_like(v).at[3:].set(300.0 * (f32(ROBOT.qpos0)[3:] - q[3:]) - 3.0 * v[3:])
    q, v = physics.integrate(PM, obs, q, v, tau + hold)
    return (q, v, cs), obs.forces.fz
  (q, v, _), fz = jax.lax.scan(body, (f32(ROBOT.qpos0), f32(np.zeros(ROBOT.mj_model.nv)),
                                      contact.init(n_pts)), None, length=500)
  fz = np.asarray(fz)
  total = fz[-100:].sum(axis=1)
  assert total.mean() == pytest.approx(ROBOT.weight, rel=0.01)
  # Per-point step-to-step changes stay small once settled.
  assert np.abs(np.diff(fz[-100:], axis=0)).max() < 5.0
