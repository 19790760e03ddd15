"""Multibody step in MJX with the mesh ground contact integrated semi-implicitly.

MJX supplies the rigid-body pieces (kinematics, composite inertia M, bias forces); MuJoCo's
own collisions, constraints and actuators are off (see the MJCF).  One step is

  observe:   kinematics at (q, v), sole points, their Jacobians J and velocities J v,
             contact forces f (contact.py) and damping coefficients C = -df/dv
  integrate: (M + dt J^T C J) a = tau + J^T f - bias          (linearly implicit damping)
             v' = v + dt a,   q' = q + dt v'                   (semi-implicit Euler)

The contact damping k_z d_z dz is far stiffer than an explicit step with a 0.7 kg foot
tolerates (dt c / m > 2 makes the per-point force flip every step, PROTOTYPE-NOTES.md);
treating it implicitly, as MuJoCo's Euler integrator treats joint damping, removes that
chatter at dt = 0.5 ms without adding unphysical joint armature.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from mujoco.mjx._src import smooth

from jaxwalk import contact


class PhysicsModel(NamedTuple):
  """Static facts about the MJX model, resolved once (indices only, no arrays to trace)."""
  mjx_model: object
  data_template: object
  site_ids: np.ndarray        # (P,) contact sites
  point_foot: np.ndarray      # (P,) 0 = left foot, 1 = right foot
  point_dof_mask: np.ndarray  # (P, nv) dofs that move each point's foot
  root_body: int              # body whose subtree_com the cdof are expressed at
  pelvis_body: int
  dt: float


class Observation(NamedTuple):
  data: object                # mjx.Data after kinematics, inertia and bias forces
  points: jax.Array           # (P, 3) sole points in the world
  point_vel: jax.Array        # (P, 3)
  jac: jax.Array              # (P, nv, 3) point Jacobians
  forces: contact.ContactForces
  com: jax.Array              # (3,) whole-body centre of mass
  com_vel: jax.Array          # (3,)
  pelvis: jax.Array           # (3,) hip-midpoint (pelvis frame origin)
  foot_load: jax.Array        # (2,) vertical ground force per foot [N]


def foot_matrix(pm: PhysicsModel):
  """(P, 2) one-hot map from sole points to feet: sums per foot as a product, not a
  scatter-add, so GPU results do not depend on the order of atomic additions."""
  return jnp.asarray(np.eye(2)[pm.point_foot], jnp.float32)


def _point_jacobians(pm: PhysicsModel, d, points):
  """(P, nv, 3) Jacobians of world points fixed to their feet (mjx support.jac, static mask)."""
  offset = points - d.subtree_com[pm.root_body]
  cdof = d.cdof                                        # (nv, 6): angular, linear
  jacp = cdof[None, :, 3:] + jnp.cross(cdof[None, :, :3], offset[:, None, :])
  return jacp * jnp.asarray(pm.point_dof_mask, jacp.dtype)[:, :, None]


def observe(pm: PhysicsModel, qpos, qvel, cstate: contact.ContactState, ground_h_fn, cp: contact.ContactParams):
  """Kinematics and contact forces at (qpos, qvel).  Returns (Observation, next ContactState)."""
  m = pm.mjx_model
  d = pm.data_template.replace(qpos=qpos, qvel=qvel)
  d = smooth.kinematics(m, d)
  d = smooth.com_pos(m, d)
  d = smooth.crb(m, d)
  d = smooth.com_vel(m, d)
  d = smooth.rne(m, d)
  points = d.site_xpos[pm.site_ids]
  jac = _point_jacobians(pm, d, points)
  vel = jnp.einsum("pvk,v->pk", jac, qvel)
  h = ground_h_fn(points[:, 0])
  cstate, forces = contact.step(cstate, points[:, 0], points[:, 2], vel[:, 0], vel[:, 2], h, cp)
  load = forces.fz @ foot_matrix(pm)
  # Whole-body COM velocity: mass-weighted body COM velocities, from the root's cvel frame.
  com = d.subtree_com[pm.root_body]
  com_vel = _com_velocity(m, d)
  obs = Observation(data=d, points=points, point_vel=vel, jac=jac, forces=forces, com=com,
                    com_vel=com_vel, pelvis=d.xpos[pm.pelvis_body], foot_load=load)
  return obs, cstate


def _com_velocity(m, d):
  """Linear velocity of the whole-body centre of mass."""
  # cvel is the spatial velocity of each body at the root's subtree COM (world axes);
  # a body's COM moves at v + w x (xipos - subtree_com[root]).
  root = d.subtree_com[1]
  w, v = d.cvel[1:, :3], d.cvel[1:, 3:]
  v_com = v + jnp.cross(w, d.xipos[1:] - root)
  mass = m.body_mass[1:]
  return jnp.sum(mass[:, None] * v_com, axis=0) / jnp.sum(mass)


def integrate(pm: PhysicsModel, obs: Observation, qpos, qvel, qfrc_joint):
  """Advance (qpos, qvel) one step with joint torques qfrc_joint (nv,)."""
  d, jac, f = obs.data, obs.jac, obs.forces
  force = jnp.stack([f.fx, jnp.zeros_like(f.fx), f.fz], axis=-1)          # (P, 3)
  qfrc_contact = jnp.einsum("pvk,pk->v", jac, force)
  jx, jz = jac[:, :, 0], jac[:, :, 2]
  damping = (jnp.einsum("pv,p,pw->vw", jx, f.cx, jx) + jnp.einsum("pv,p,pw->vw", jz, f.cz, jz))
  a_mat = d._impl.M + pm.dt * damping
  rhs = qfrc_joint + qfrc_contact - d.qfrc_bias
  chol = jax.scipy.linalg.cho_factor(a_mat)
  qacc = jax.scipy.linalg.cho_solve(chol, rhs)
  qvel = qvel + pm.dt * qacc
  qpos = qpos + pm.dt * qvel   # every joint is a hinge or slide: no quaternions
  return qpos, qvel
