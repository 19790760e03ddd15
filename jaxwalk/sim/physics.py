"""Multibody step with the mesh ground contact integrated semi-implicitly.

The rigid-body dynamics come from the robot's MuJoCo model, computed either by planar.py's
articulated-body algorithm specialized to the sagittal plane (`engine="planar"`, the
default) or by MJX's generic pieces plus a tree-sparse LDL^T solve (`engine="mjx"`, kept as
the reference: tests/test_physics.py checks that both give MuJoCo's accelerations).
MuJoCo's own collisions, constraints and actuators are off (see the MJCF).  One step is

  observe:   kinematics at (q, v); each foot's twist (vx, vz, wy of the foot body's origin);
             the sole points and their velocities from it (the points of one foot share its
             motion: vx + wy rz, vz - wy rx for an offset (rx, rz) from the foot origin);
             contact forces f (contact.py) and damping coefficients C = -df/dv, summed per
             foot into a wrench w_f (Fx, Fz, My about its origin) and a 3x3 damping K_f
  integrate: (M + dt sum_f J_f^T K_f J_f) a = tau + sum_f J_f^T w_f - bias   (linearly
             implicit damping), v' = v + dt a, q' = q + dt v'        (semi-implicit Euler)

The contact damping k_z d_z dz is far stiffer than an explicit step with a 0.7 kg foot
tolerates (dt c / m > 2 makes the per-point force flip every step, PROTOTYPE-NOTES.md);
treating it implicitly, as MuJoCo's Euler integrator treats joint damping, removes that
chatter at dt = 0.5 ms without adding unphysical joint armature.

The per-walk arithmetic is written on scalars and short lists (one entry per dof, per
foot, per sole point) rather than small matrices: XLA emits a separate, slow operation for
every small reduction or matrix product, but fuses elementwise work over the batch into a
few loops, as long as no value feeds many consumers (see planar.py).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from jaxwalk.assembly.config import PHYSICS_ENGINES  # noqa: F401 (tests parametrize over it)
from jaxwalk.model import contact
from jaxwalk.sim import planar


def _import_mjx():
  # mujoco.mjx prints "Failed to import mujoco_warp" on every import when the optional warp
  # backend is absent; jaxwalk never uses it, so that line is only noise on stdout.
  import contextlib
  import io
  with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx
  return mjx


mjx = _import_mjx()

_TINY = 1e-9   # floor of a pivot of the (positive definite) system matrix


class PhysicsModel(NamedTuple):
  """Static facts about the model, resolved once (indices and constants only)."""
  engine: str                 # "planar" or "mjx"
  planar: planar.PlanarModel
  mjx_model: object           # geoms, sites, cameras and lights removed
  data_template: object
  foot_bodies: tuple          # (2,) body ids of the left and right foot
  foot_links: tuple           # (2,) last dof of each foot body (its link in planar.py)
  sole_points: np.ndarray     # (2, P, 3) sole points in each foot body's frame
  foot_dofs: tuple            # per foot, the dofs on the path root -> foot, root first
  dof_parent: tuple           # (nv,) parent dof of each dof, -1 at the root
  root_body: int              # body whose subtree_com the cdof are expressed at
  pelvis_body: int
  dt: float


class Observation(NamedTuple):
  points: jax.Array           # (2, P, 3) sole points in the world
  point_vel: jax.Array        # (2, P, 3)
  foot_origin: jax.Array      # (2, 2) x, z of each foot body's origin (the ankle)
  forces: contact.ContactForces   # each field (2, P)
  wrench: jax.Array           # (2, 3) Fx, Fz, My of the contact on each foot, about its origin
  damping: tuple              # per foot, K_f over (vx, vz, wy) as (k00, k01, k02, k11, k12, k22)
  com: jax.Array              # (3,) whole-body centre of mass
  com_vel: jax.Array          # (3,)
  pelvis: jax.Array           # (3,) pelvis body origin (the hip midpoint)
  foot_load: jax.Array        # (2,) vertical ground force per foot [N]
  engine_state: object        # what integrate() needs from the engine's kinematics


def physics_model(mjcf_path, m: mujoco.MjModel, foot_bodies, sole_points, pelvis_body: int,
                  engine: str = "planar") -> PhysicsModel:
  """Both engines' view of the model `m`, loaded from `mjcf_path`.

  MJX gets a copy without geoms, sites, cameras and lights: nothing on the hot path reads
  them (the sole points come from the foot bodies), and its kinematics would place every
  one of them each step.  Bodies, inertias and dofs are unchanged, so every index holds.
  """
  if engine not in PHYSICS_ENGINES:
    raise ValueError(f"unknown physics engine {engine!r} (one of {', '.join(PHYSICS_ENGINES)})")
  spec = mujoco.MjSpec.from_file(str(mjcf_path))
  for group in (spec.sites, spec.geoms, spec.cameras, spec.lights):
    for item in list(group):
      spec.delete(item)
  bare = spec.compile()
  if (bare.nbody, bare.nv) != (m.nbody, m.nv) or not np.allclose(bare.body_mass, m.body_mass):
    raise ValueError("stripping geoms and sites changed the model's bodies")
  # This process's own device: MJX would otherwise take jax.devices()[0], which belongs to
  # process 0 when several hosts share one mesh (jax.distributed).
  local = jax.local_devices()[0]
  mx = mjx.put_model(bare, device=local)
  dof_parent = tuple(int(p) for p in m.dof_parentid)
  foot_dofs, links = [], []
  for b in foot_bodies:
    dof = int(m.body_dofadr[b]) + int(m.body_dofnum[b]) - 1
    links.append(dof)
    chain = []
    while dof >= 0:
      chain.append(dof)
      dof = dof_parent[dof]
    foot_dofs.append(tuple(reversed(chain)))
  return PhysicsModel(
      engine=engine, planar=planar.from_mujoco(m), mjx_model=mx, data_template=mjx.make_data(mx, device=local),
      foot_bodies=tuple(int(b) for b in foot_bodies), foot_links=tuple(links),
      sole_points=np.asarray(sole_points, np.float64), foot_dofs=tuple(foot_dofs),
      dof_parent=dof_parent, root_body=1, pelvis_body=int(pelvis_body), dt=float(m.opt.timestep))


def _sum(items):
  """Sum of a list of arrays by explicit adds (fuses; a small jnp.sum does not)."""
  out = items[0]
  for x in items[1:]:
    out = out + x
  return out


class _Bodies(NamedTuple):
  com: jax.Array
  com_vel: jax.Array
  pelvis: jax.Array
  foot_origin: list       # per foot (x, z)
  foot_cos_sin: list      # per foot (cos, sin) of its rotation about y
  foot_twist: list        # per foot (vx, vz, wy) of its origin
  engine_state: object


def _planar_bodies(pm: PhysicsModel, qpos, qvel, zero) -> _Bodies:
  pl = pm.planar
  kin = planar.kinematics(pl, [qpos[i] for i in range(qpos.shape[0])], zero)
  vel = planar.velocities(pl, kin, [qvel[i] for i in range(qvel.shape[0])])
  (cx, cz), (vx, vz) = planar.com(pl, kin, vel[0])
  zero = jnp.zeros_like(cx)
  p = pm.pelvis_body
  origins = [(kin.x[b], kin.z[b]) for b in pm.foot_bodies]
  twists = [planar.link_velocity(vel[0][k], *o) for k, o in zip(pm.foot_links, origins)]
  return _Bodies(com=jnp.stack([cx, zero, cz]), com_vel=jnp.stack([vx, zero, vz]),
                 pelvis=jnp.stack([kin.x[p], zero, kin.z[p]]), foot_origin=origins,
                 foot_cos_sin=[(kin.cos[b], kin.sin[b]) for b in pm.foot_bodies],
                 foot_twist=twists, engine_state=(kin, vel))


class _MjxState(NamedTuple):
  mass_entries: dict      # {(i, j): M_ij}, j == i or an ancestor of i
  bias: list              # (nv,) bias forces (gravity, Coriolis, centrifugal)
  foot_jac: tuple         # per foot {dof: (dvx, dvz, dwy)} of the foot body's origin


def _mjx_bodies(pm: PhysicsModel, qpos, qvel, zero=None) -> _Bodies:
  m = pm.mjx_model
  d = pm.data_template.replace(qpos=qpos, qvel=qvel)
  for fn in (mjx.kinematics, mjx.com_pos, mjx.crb, mjx.com_vel, mjx.rne):
    d = fn(m, d)
  c = d.subtree_com[pm.root_body]
  ang, lin = d.cdof[:, :3], d.cdof[:, 3:]
  jacs, twists = [], []
  for b, dofs in zip(pm.foot_bodies, pm.foot_dofs):
    # mjx support.jac with a static ancestor mask: cdof holds each dof's spatial motion at
    # the root's subtree COM, so a point p moves at lin + ang x (p - c).
    r = d.xpos[b] - c
    jx = lin[:, 0] + ang[:, 1] * r[2] - ang[:, 2] * r[1]
    jz = lin[:, 2] + ang[:, 0] * r[1] - ang[:, 1] * r[0]
    jac = {k: (jx[k], jz[k], ang[k, 1]) for k in dofs}
    jacs.append(jac)
    twists.append(tuple(_sum([col[i] * qvel[k] for k, col in jac.items()]) for i in range(3)))
  full = mjx.full_m(m, d)
  entries = {}
  for i in range(len(pm.dof_parent)):
    for j in [i] + _ancestors(pm.dof_parent, i):
      entries[(i, j)] = full[i, j]
  # xmat of a rotation about y by angle a is [[c, 0, s], [0, 1, 0], [-s, 0, c]].
  return _Bodies(com=c, com_vel=_mjx_com_velocity(m, d), pelvis=d.xpos[pm.pelvis_body],
                 foot_origin=[(d.xpos[b][0], d.xpos[b][2]) for b in pm.foot_bodies],
                 foot_cos_sin=[(d.xmat[b][0, 0], d.xmat[b][0, 2]) for b in pm.foot_bodies],
                 foot_twist=twists,
                 engine_state=_MjxState(entries, [d.qfrc_bias[i] for i in range(qvel.shape[0])],
                                        tuple(jacs)))


def _mjx_com_velocity(m, d):
  """Linear velocity of the whole-body centre of mass from MJX's cvel."""
  # cvel is the spatial velocity of each body at the root's subtree COM (world axes);
  # a body's COM moves at v + w x (xipos - subtree_com[root]).
  root = d.subtree_com[1]
  w, v = d.cvel[1:, :3], d.cvel[1:, 3:]
  v_com = v + jnp.cross(w, d.xipos[1:] - root)
  mass = m.body_mass[1:]
  return jnp.sum(mass[:, None] * v_com, axis=0) / jnp.sum(mass)


def _foot_damping(rx, rz, cx, cz):
  """K of one foot over (vx, vz, wy) as (k00, k01, k02, k11, k12, k22).

  A point's velocity is a.(vx, vz, wy) along x and b.(vx, vz, wy) along z with a = (1, 0,
  rz), b = (0, 1, -rx), so K = sum_p cx a a^T + cz b b^T (K[vx, vz] = 0).  Inputs are
  lists over the foot's points.
  """
  return (_sum(cx), 0.0, _sum([c * z for c, z in zip(cx, rz)]), _sum(cz),
          -_sum([c * x for c, x in zip(cz, rx)]),
          _sum([c * z * z for c, z in zip(cx, rz)]) + _sum([c * x * x for c, x in zip(cz, rx)]))


def _contact_forces(cstate, px, pz, vx, vz, h, cp, zero, fenced):
  """contact.step with its forces and anchors fenced."""
  cstate, forces = contact.step(cstate, px, pz, vx, vz, h, cp)
  forces, anchor = planar.fence((forces, cstate.anchor), zero, fenced)
  return cstate._replace(anchor=anchor), forces


def observe(pm: PhysicsModel, qpos, qvel, cstate: contact.ContactState, ground_h_fn,
            cp: contact.ContactParams, zero=None):
  """Kinematics and contact forces at (qpos, qvel).  Returns (Observation, next ContactState).

  zero: planar.fence's offset, an int32 0 XLA cannot see through; one shared by the batch
  (from the step counter) keeps every fence a plain store under vmap, None takes one per
  walk from qpos (the reference layout, a scatter per fence)."""
  shared = zero is not None
  zero = planar.runtime_zero(qpos[0]) if zero is None else zero
  bodies = (_planar_bodies if pm.engine == "planar" else _mjx_bodies)(pm, qpos, qvel, zero)
  n_pts = pm.sole_points.shape[1]
  px, pz, vx, vz, rxs, rzs = ([], [], [], [], [], [])
  for f in range(2):
    tvx, tvz, twy = bodies.foot_twist[f]
    ox, oz = bodies.foot_origin[f]
    c, s = bodies.foot_cos_sin[f]
    rx = [c * lx + s * lz for lx, _, lz in pm.sole_points[f]]      # R_y r, x
    rz = [-s * lx + c * lz for lx, _, lz in pm.sole_points[f]]     # and z
    rxs.append(rx)
    rzs.append(rz)
    px.append(jnp.stack([ox + r for r in rx]))
    pz.append(jnp.stack([oz + r for r in rz]))
    vx.append(jnp.stack([tvx + twy * r for r in rz]))
    vz.append(jnp.stack([tvz - twy * r for r in rx]))
  px, pz, vx, vz = (jnp.stack(a) for a in (px, pz, vx, vz))      # (2, P)
  # Fenced on both sides: every consumer of a contact force (wrench, damping, the next
  # state, the freeze) otherwise recomputed the sole points, the ground and the force law.
  # (With the shared offset only: the reference layout keeps the step it had.)
  fenced = shared and "contact" in planar.fences()
  px, pz, vx, vz, h = planar.fence((px, pz, vx, vz, ground_h_fn(px)), zero, fenced)
  cstate, forces = _contact_forces(cstate, px, pz, vx, vz, h, cp, zero, fenced)
  wrench, damping = [], []
  for f in range(2):
    fx = [forces.fx[f, p] for p in range(n_pts)]
    fz = [forces.fz[f, p] for p in range(n_pts)]
    rx, rz = rxs[f], rzs[f]
    w = (_sum(fx), _sum(fz), _sum([z * a - x * b for a, b, x, z in zip(fx, fz, rx, rz)]))
    k = _foot_damping(rx, rz, [forces.cx[f, p] for p in range(n_pts)],
                      [forces.cz[f, p] for p in range(n_pts)])
    w, k = planar.fence((w, k), zero, "contact" in planar.fences())
    wrench.append(jnp.stack(w))
    damping.append(k)
  wrench = jnp.stack(wrench)
  sole_y = jnp.broadcast_to(jnp.asarray(pm.sole_points[..., 1], px.dtype), px.shape)
  obs = Observation(points=jnp.stack([px, sole_y, pz], axis=-1),
                    point_vel=jnp.stack([vx, jnp.zeros_like(vx), vz], axis=-1),
                    foot_origin=jnp.stack([jnp.stack(o) for o in bodies.foot_origin]),
                    forces=forces, wrench=wrench, damping=tuple(damping), com=bodies.com,
                    com_vel=bodies.com_vel, pelvis=bodies.pelvis, foot_load=wrench[:, 1],
                    engine_state=bodies.engine_state)
  return obs, cstate


def _ancestors(parent, i):
  out = []
  j = parent[i]
  while j >= 0:
    out.append(j)
    j = parent[j]
  return out


def tree_solve(parent, entries: dict, rhs: list):
  """Solve A x = rhs for a symmetric positive definite A with tree sparsity.

  parent: (n,) parent index of each row (-1 at the root), every parent before its child;
  entries: {(i, j): A_ij} for j == i or j an ancestor of i (the lower triangle's nonzeros);
  rhs: n scalars.  MuJoCo's mj_factorM and mj_solveM (A = L^T D L, L unit lower), unrolled
  at trace time into scalar operations.  Returns x as a list of n scalars.
  """
  a = dict(entries)
  n = len(parent)
  for k in range(n - 1, -1, -1):
    dk = jnp.maximum(a[(k, k)], _TINY)
    a[(k, k)] = dk
    for i in _ancestors(parent, k):
      tmp = a[(k, i)] / dk
      for j in [i] + _ancestors(parent, i):
        a[(i, j)] = a[(i, j)] - tmp * a[(k, j)]
      a[(k, i)] = tmp
  x = list(rhs)
  for i in range(n - 1, -1, -1):          # x = L^-T x
    for j in _ancestors(parent, i):
      x[j] = x[j] - a[(i, j)] * x[i]
  x = [x[i] / a[(i, i)] for i in range(n)]   # x = D^-1 x
  for i in range(n):                      # x = L^-1 x
    for j in _ancestors(parent, i):
      x[i] = x[i] - a[(i, j)] * x[j]
  return x


def _mjx_accelerations(pm: PhysicsModel, obs: Observation, qfrc_joint, zero=None):
  """MJX's M and bias, the contact through the foot Jacobians, one tree-sparse solve."""
  st = obs.engine_state
  nv = len(pm.dof_parent)
  rhs = [qfrc_joint[i] - st.bias[i] for i in range(nv)]
  entries = dict(st.mass_entries)
  for f, dofs in enumerate(pm.foot_dofs):
    jac, w, K = st.foot_jac[f], obs.wrench[f], obs.damping[f]
    for k, col in jac.items():
      rhs[k] = rhs[k] + col[0] * w[0] + col[1] * w[1] + col[2] * w[2]
    for n, i in enumerate(dofs):
      ki = planar._sym_mul(K, jac[i])                      # K J_i
      for j in dofs[:n + 1]:
        entries[(i, j)] = entries[(i, j)] + pm.dt * planar._dot(jac[j], ki)
  return tree_solve(pm.dof_parent, entries, rhs)


def _planar_accelerations(pm: PhysicsModel, obs: Observation, qfrc_joint, zero):
  """The articulated-body algorithm with each foot's contact as an external force and its
  damping as an extra inertia dt K_f (planar.py)."""
  kin, vel = obs.engine_state
  f_ext, extra = {}, {}
  for f, link in enumerate(pm.foot_links):
    T = planar.point_transform(obs.foot_origin[f, 0], obs.foot_origin[f, 1])
    f_ext[link], extra[link] = planar.fence(
        (planar.transpose_mul(T, tuple(obs.wrench[f, i] for i in range(3))),
         tuple(pm.dt * k for k in planar.congruence(T, obs.damping[f]))),
        zero, "contact" in planar.fences())
  return planar.forward_dynamics(pm.planar, kin, vel, [qfrc_joint[i] for i in range(qfrc_joint.shape[0])],
                                 f_ext, extra, zero)


def integrate(pm: PhysicsModel, obs: Observation, qpos, qvel, qfrc_joint, zero=None):
  """Advance (qpos, qvel) one step with joint torques qfrc_joint (nv,); zero as in observe."""
  solve = _planar_accelerations if pm.engine == "planar" else _mjx_accelerations
  zero = planar.runtime_zero(qfrc_joint[0]) if zero is None else zero
  qacc = jnp.stack(solve(pm, obs, qfrc_joint, zero))
  qvel = qvel + pm.dt * qacc
  qpos = qpos + pm.dt * qvel   # every joint is a hinge or slide: no quaternions
  return qpos, qvel
