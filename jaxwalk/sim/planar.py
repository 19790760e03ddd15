"""Forward dynamics of a planar MuJoCo model by the articulated-body algorithm.

Walking is 2D (docs/model.md §1): every hinge of the model turns about the world y axis and
every slide moves in the x-z plane.  For such a model MuJoCo's equations of motion
restricted to its dofs involve only each body's mass, its centre of mass in x-z and its
inertia about y through the COM (the out-of-plane terms act along the locked directions).
This module computes the same accelerations MuJoCo would (tests/test_physics.py checks
them against MuJoCo and MJX) with Featherstone's articulated-body algorithm (RBDA, 2008,
Table 7.1) in planar spatial vectors:

  motion  (w, vx, vz)   angular velocity about y, velocity of the body point at the world
                        origin O;     force  (n, Fx, Fz)  moment about y at O, force.
  hinge k with anchor a and sign s:  S_k = (s, -s a_z, s a_x);  slide along u: (0, u_x, u_z)
  pass 1 (out):  v_k = v_parent + S_k qd_k,  c_k = v_k x S_k qd_k,
                 p_k = v_k x* (I_k v_k) - f_ext_k
  pass 2 (in):   U = I^A S, D = S^T U + armature, u = tau - S^T p^A,
                 I^A_parent += I^A - U U^T / D,  p^A_parent += p^A + I^a c + U u / D
  pass 3 (out):  a' = a_parent + c,  qdd = (u - U^T a') / D,  a = a' + S qdd
with a = (0, 0, g) at the root (gravity as an upward acceleration of the world).  Every dof
is a link of its own; a body's inertia sits on its last dof, the links between a body's
dofs are massless.

Implicit contact damping: the step solves (M + dt J_f^T K_f J_f) qdd = tau + J_f^T w_f - bias
(physics.py).  A term J_f^T B J_f with B symmetric is what a rigid body of spatial inertia B
attached to the foot adds to M, so the damping enters as an extra inertia dt K_f on the
foot link; the velocity-product and gravity parts of that body's "force" are cancelled by
subtracting dt K_f b_f from its bias, b_f being the foot's acceleration at qdd = 0.

Every intermediate value feeds one link, its parent or its children, so the computation is
tree-shaped: XLA fuses it into a few loops over the batch with no value recomputed in more
than a couple of them (dense small matrices or a factorization of M fan out and do not).
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

_TINY = 1e-9   # floor of a pivot D (positive for a positive definite system)
# Where fence() cuts the computation: after each body's pose, after each foot's contact,
# after each dof's articulated-inertia update.  They pay on XLA CPU (10k instead of 46k
# fused operations per step, 30% faster at batch 100; bench/profile_step.py) and cost on
# a GPU, whose fusion already avoids the recomputation (67 instead of 284 us per step at
# batch 100 on an H200, BENCHMARKS.md), so they are on for the CPU backend only.
# JAXWALK_FENCES="kinematics,contact,pass2" (or "") overrides the choice.
CPU_FENCES = ("kinematics", "contact", "pass2", "muscles")   # muscles: walker.py, shared offset only


def fences() -> frozenset:
  """The fence points in force, decided when a step is traced."""
  text = os.environ.get("JAXWALK_FENCES")
  if text is not None:
    return frozenset(filter(None, text.split(",")))
  return frozenset(CPU_FENCES) if jax.default_backend() == "cpu" else frozenset()


FENCE_GROUP = 8   # XLA CPU fuses a stack of at most this many values into one loop


def fence(tree, zero, enabled=True):
  """The same values, computed once into memory before anything reads them.

  XLA fuses cheap elementwise producers into every consumer that reads them, so a value
  read by several fusions is recomputed in each, and over a long chain of scalar
  arithmetic the recomputation multiplies (here it was 10x the arithmetic).  A
  dynamic-update-slice at an offset XLA cannot know (`zero` is 0 at run time) can only be
  the root of its own fusion: the values are written once and read back.  Groups stay at
  FENCE_GROUP values, because XLA CPU splits a longer stack into one fusion per operand.

  `zero` shared by a batch (derived from the step counter, unbatched under vmap) keeps
  the fence a dynamic-update-slice of rows, one per value, each row the batch's walks
  side by side (_fence_group's batching rule); a `zero` that differs per walk (isnan of
  the walk's own state, the reference layout) makes XLA emit one scatter per fence.
  """
  if not enabled:
    return tree
  leaves, treedef = jax.tree_util.tree_flatten(tree)
  idx = [i for i, l in enumerate(leaves) if isinstance(l, jax.Array)]
  out = list(leaves)
  for start in range(0, len(idx), FENCE_GROUP):
    part = idx[start:start + FENCE_GROUP]
    for i, v in zip(part, _fence_group(zero, *[leaves[i].astype(jnp.float32) for i in part])):
      out[i] = v
  return jax.tree_util.tree_unflatten(treedef, out)


def _fence_plain(zero, *vals):
  flat = jnp.stack(vals)
  buf = jax.lax.dynamic_update_slice(jnp.zeros((len(vals) + 1,) + flat.shape[1:], flat.dtype), flat,
                                     (zero,) + (0,) * (flat.ndim - 1))
  return tuple(buf[n] for n in range(len(vals)))


@jax.custom_batching.custom_vmap
def _fence_group(zero, *vals):
  return _fence_plain(zero, *vals)


@_fence_group.def_vmap
def _fence_group_batched(axis_size, in_batched, zero, *vals):
  z_batched, v_batched = in_batched[0], in_batched[1:]
  if z_batched:
    # One offset per walk: the plain fence under vmap (a scatter), as the reference has it.
    out = jax.vmap(_fence_plain, in_axes=(0,) + tuple(0 if b else None for b in v_batched),
                   axis_size=axis_size)(zero, *vals)
    return out, (True,) * len(vals)
  # One offset for the batch: rows (n + 1, B, ...), the walks contiguous in each row.
  vals = [v if b else jnp.broadcast_to(v, (axis_size,) + jnp.shape(v)) for v, b in zip(vals, v_batched)]
  return _fence_plain(zero, *vals), (True,) * len(vals)


@dataclasses.dataclass(frozen=True)
class Dof:
  body: int               # MuJoCo body the dof moves
  parent: int             # parent dof, -1 at the root
  hinge: bool
  sign: float             # hinge: +1 about +y, -1 about -y
  axis: tuple             # slide: (x, z) in the body frame
  pos: tuple              # (x, z) joint anchor in the body frame
  ref: float              # qpos0
  armature: float
  last: bool              # the last dof of its body: carries the body's inertia


@dataclasses.dataclass(frozen=True)
class Body:
  parent: int
  pos: tuple              # (x, z) in the parent frame
  angle: float            # rotation about y relative to the parent
  dofs: tuple             # dof indices, in MuJoCo's order
  mass: float
  com: tuple              # (x, z) in the body frame
  inertia: float          # about y through the COM [kg m^2]


@dataclasses.dataclass(frozen=True, eq=False)
class PlanarModel:
  bodies: tuple           # Body per MuJoCo body (index 0, the world, unused)
  dofs: tuple             # Dof per MuJoCo dof
  gravity: float          # [m/s^2], downward
  total_mass: float


def _y_angle(quat) -> float:
  w, x, y, z = quat
  if abs(x) > 1e-9 or abs(z) > 1e-9:
    raise ValueError(f"body rotation {list(quat)} is not about y: the model is not planar")
  return 2.0 * math.atan2(y, w)


def from_mujoco(m: mujoco.MjModel) -> PlanarModel:
  """The planar description of `m`; ValueError if a joint or body leaves the x-z plane."""
  if abs(m.opt.gravity[0]) > 1e-9 or abs(m.opt.gravity[1]) > 1e-9:
    raise ValueError("gravity must point along -z")
  bodies, dofs = [None], [None] * m.nv
  for b in range(1, m.nbody):
    ids = []
    for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
      axis, pos, kind = m.jnt_axis[j], m.jnt_pos[j], int(m.jnt_type[j])
      name = m.joint(j).name
      if kind == int(mujoco.mjtJoint.mjJNT_HINGE):
        if abs(axis[0]) > 1e-9 or abs(axis[2]) > 1e-9:
          raise ValueError(f"joint {name}: hinge axis {list(axis)} is not along y")
        hinge, sign, u = True, float(np.sign(axis[1])), (0.0, 0.0)
      elif kind == int(mujoco.mjtJoint.mjJNT_SLIDE):
        if abs(axis[1]) > 1e-9:
          raise ValueError(f"joint {name}: slide axis {list(axis)} leaves the x-z plane")
        hinge, sign, u = False, 0.0, (float(axis[0]), float(axis[2]))
      else:
        raise ValueError(f"joint {name}: only hinges and slides are planar")
      d = int(m.jnt_dofadr[j])
      dofs[d] = Dof(body=b, parent=int(m.dof_parentid[d]), hinge=hinge, sign=sign, axis=u,
                    pos=(float(pos[0]), float(pos[2])), ref=float(m.qpos0[m.jnt_qposadr[j]]),
                    armature=float(m.dof_armature[d]), last=False)
      ids.append(d)
    if ids:
      dofs[ids[-1]] = dataclasses.replace(dofs[ids[-1]], last=True)
    # Inertia about y through the COM, in world-parallel axes: (R diag(I) R^T)_yy.
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body_iquat[b])
    rot = rot.reshape(3, 3)
    bodies.append(Body(parent=int(m.body_parentid[b]), pos=(float(m.body_pos[b][0]), float(m.body_pos[b][2])),
                       angle=_y_angle(m.body_quat[b]), dofs=tuple(ids), mass=float(m.body_mass[b]),
                       com=(float(m.body_ipos[b][0]), float(m.body_ipos[b][2])),
                       inertia=float((rot @ np.diag(m.body_inertia[b]) @ rot.T)[1, 1])))
  for b in range(1, m.nbody):
    if not bodies[b].dofs and bodies[b].mass > 0:
      raise ValueError(f"body {m.body(b).name} has mass but no dof: weld it to its parent")
  return PlanarModel(bodies=tuple(bodies), dofs=tuple(dofs), gravity=float(-m.opt.gravity[2]),
                     total_mass=float(sum(b.mass for b in bodies[1:])))


def _rot(c, s, x, z):
  """R_y (x, z) for R_y = [[c, s], [-s, c]]: a positive rotation about +y turns +x to -z."""
  return c * x + s * z, -s * x + c * z


class Kinematics(NamedTuple):
  """World poses as lists of traced scalars (index = MuJoCo body id or dof id)."""
  x: list                 # body frame origin
  z: list
  angle: list             # body rotation about y
  cos: list
  sin: list
  com_x: list             # body COM
  com_z: list
  S: list                 # per dof, its motion subspace (w, vx, vz) at the world origin


def runtime_zero(x):
  """int32 0 that XLA cannot see is 0, from a value of this walk (per walk under vmap)."""
  return jnp.isnan(x).astype(jnp.int32)


def kinematics(pm: PlanarModel, q, zero=None) -> Kinematics:
  """Body poses and joint axes, joint by joint as mjx.smooth.kinematics does.

  zero: fence()'s offset; None takes one per walk from q (the reference layout)."""
  nb = len(pm.bodies)
  zero_f = jnp.zeros_like(q[0])
  zero = runtime_zero(q[0]) if zero is None else zero
  active = fences()
  x, z, ang = [zero_f] * nb, [zero_f] * nb, [zero_f] * nb
  cos, sin = [zero_f + 1.0] * nb, [zero_f] * nb
  cx, cz = [zero_f] * nb, [zero_f] * nb
  S = [None] * len(pm.dofs)
  for b in range(1, nb):
    body = pm.bodies[b]
    p = body.parent
    bx, bz = _rot(cos[p], sin[p], *body.pos)
    bx, bz = x[p] + bx, z[p] + bz
    th = ang[p] + body.angle if body.angle else ang[p]
    c, s = (jnp.cos(th), jnp.sin(th)) if body.angle else (cos[p], sin[p])
    for k in body.dofs:
      dof = pm.dofs[k]
      if dof.hinge:
        rx, rz = _rot(c, s, *dof.pos)
        ax, az = bx + rx, bz + rz
        th = th + dof.sign * (q[k] - dof.ref) if dof.ref else th + dof.sign * q[k]
        c, s = jnp.cos(th), jnp.sin(th)
        rx, rz = _rot(c, s, *dof.pos)
        bx, bz = ax - rx, az - rz
        S[k] = (dof.sign, -dof.sign * az, dof.sign * ax)
      else:
        ux, uz = _rot(c, s, *dof.axis)
        shift = q[k] - dof.ref if dof.ref else q[k]
        bx, bz = bx + ux * shift, bz + uz * shift
        S[k] = (0.0, ux, uz)
    ox, oz = _rot(c, s, *body.com)
    x[b], z[b], ang[b], cos[b], sin[b], cx[b], cz[b], own = fence(
        (bx, bz, th, c, s, bx + ox, bz + oz, [S[k] for k in body.dofs]), zero, "kinematics" in active)
    for k, sk in zip(body.dofs, own):
      S[k] = sk
  return Kinematics(x=x, z=z, angle=ang, cos=cos, sin=sin, com_x=cx, com_z=cz, S=S)


# -- planar spatial algebra on 3-tuples; symmetric 3x3 as (m00, m01, m02, m11, m12, m22) --
def _crm(v, m):
  """Motion cross product v x m."""
  return (0.0, v[0] * m[2] - m[0] * v[2], -v[0] * m[1] + m[0] * v[1])


def _crf(v, f):
  """Force cross product v x* f."""
  return (v[2] * f[1] - v[1] * f[2], v[0] * f[2], -v[0] * f[1])


def _sym_mul(a, v):
  return (a[0] * v[0] + a[1] * v[1] + a[2] * v[2],
          a[1] * v[0] + a[3] * v[1] + a[4] * v[2],
          a[2] * v[0] + a[4] * v[1] + a[5] * v[2])


def _dot(a, b):
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _add(*vs):
  return tuple(sum(items[1:], items[0]) for items in zip(*vs))


def _scale(v, k):
  return tuple(x * k for x in v)


def body_inertia(body: Body, kin: Kinematics, b: int):
  """Spatial inertia of body b at the world origin, symmetric 3x3 over (w, vx, vz)."""
  m, cx, cz = body.mass, kin.com_x[b], kin.com_z[b]
  return (body.inertia + m * (cx * cx + cz * cz), m * cz, -m * cx, m, 0.0, m)


def point_transform(px, pz):
  """T with (vx, vz, w) of the point (px, pz) = T (w, vx, vz) of its body; rows as tuples."""
  return ((pz, 1.0, 0.0), (-px, 0.0, 1.0), (1.0, 0.0, 0.0))


def congruence(T, K):
  """T^T K T for T (3 rows) and K symmetric as (k00, k01, k02, k11, k12, k22)."""
  cols = [tuple(T[r][c] for r in range(3)) for c in range(3)]
  KT = [_sym_mul(K, col) for col in cols]
  return (_dot(cols[0], KT[0]), _dot(cols[0], KT[1]), _dot(cols[0], KT[2]),
          _dot(cols[1], KT[1]), _dot(cols[1], KT[2]), _dot(cols[2], KT[2]))


def transpose_mul(T, w):
  """T^T w."""
  return tuple(T[0][c] * w[0] + T[1][c] * w[1] + T[2][c] * w[2] for c in range(3))


def velocities(pm: PlanarModel, kin: Kinematics, qd):
  """Per dof link: spatial velocity v, velocity-product acceleration c, and b = a at qdd = 0."""
  n = len(pm.dofs)
  v, c, b = [None] * n, [None] * n, [None] * n
  for k, dof in enumerate(pm.dofs):
    vp = (0.0, 0.0, 0.0) if dof.parent < 0 else v[dof.parent]
    bp = (0.0, 0.0, pm.gravity) if dof.parent < 0 else b[dof.parent]
    sq = _scale(kin.S[k], qd[k])
    vk = _add(vp, sq)
    ck = _crm(vk, sq)
    v[k], c[k], b[k] = vk, ck, _add(bp, ck)
  return v, c, b


def link_velocity(v, px, pz):
  """(vx, vz, w) of the point (px, pz) on a link of spatial velocity v."""
  return v[1] + v[0] * pz, v[2] - v[0] * px, v[0]


def forward_dynamics(pm: PlanarModel, kin: Kinematics, vel, tau, f_ext: dict, extra: dict, fence_zero=None):
  """qdd (list) for joint forces tau, external forces f_ext {dof link: (n, Fx, Fz) at O}
  and extra inertias extra {dof link: symmetric 3x3 at O} (see the module docstring)."""
  v, c, b = vel
  n = len(pm.dofs)
  zero = jnp.zeros_like(tau[0])
  zero_i = runtime_zero(tau[0]) if fence_zero is None else fence_zero    # fence()'s offset
  active = fences()
  IA, pA = [None] * n, [None] * n
  for k, dof in enumerate(pm.dofs):
    inertia = (zero,) * 6
    bias = (zero,) * 3
    if dof.last:
      body = pm.bodies[dof.body]
      inertia = body_inertia(body, kin, dof.body)
      bias = _crf(v[k], _sym_mul(inertia, v[k]))
    if k in f_ext:
      bias = _add(bias, _scale(f_ext[k], -1.0))
    if k in extra:
      inertia = _add(inertia, extra[k])
      bias = _add(bias, _scale(_sym_mul(extra[k], b[k]), -1.0))
    IA[k], pA[k] = fence((inertia, bias), zero_i, "pass2" in active)
  U, inv_D, u = [None] * n, [None] * n, [None] * n
  for k in range(n - 1, -1, -1):
    S = kin.S[k]
    U[k] = _sym_mul(IA[k], S)
    inv_D[k] = 1.0 / jnp.maximum(_dot(S, U[k]) + pm.dofs[k].armature, _TINY)
    u[k] = tau[k] - _dot(S, pA[k])
    parent = pm.dofs[k].parent
    if parent >= 0:
      uu = U[k]
      inv = inv_D[k]
      Ia = (IA[k][0] - uu[0] * uu[0] * inv, IA[k][1] - uu[0] * uu[1] * inv,
            IA[k][2] - uu[0] * uu[2] * inv, IA[k][3] - uu[1] * uu[1] * inv,
            IA[k][4] - uu[1] * uu[2] * inv, IA[k][5] - uu[2] * uu[2] * inv)
      pa = _add(pA[k], _sym_mul(Ia, c[k]), _scale(uu, u[k] * inv))
      IA[parent] = _add(IA[parent], Ia)
      pA[parent] = _add(pA[parent], pa)
      IA[parent], pA[parent], U[k], inv_D[k], u[k] = fence(
          (IA[parent], pA[parent], U[k], inv_D[k], u[k]), zero_i, "pass2" in active)
  qdd, a = [None] * n, [None] * n
  for k, dof in enumerate(pm.dofs):
    ap = (0.0, 0.0, pm.gravity) if dof.parent < 0 else a[dof.parent]
    ap = _add(ap, c[k])
    qdd[k] = (u[k] - _dot(U[k], ap)) * inv_D[k]
    a[k] = _add(ap, _scale(kin.S[k], qdd[k]))
  return qdd


def com(pm: PlanarModel, kin: Kinematics, v):
  """Whole-body COM (x, z) and its velocity (vx, vz); v: per dof link spatial velocities."""
  mx = mz = mvx = mvz = 0.0
  for bi, body in enumerate(pm.bodies):
    if bi == 0 or body.mass <= 0.0:
      continue
    vx, vz, _ = link_velocity(v[body.dofs[-1]], kin.com_x[bi], kin.com_z[bi])
    mx, mz = mx + body.mass * kin.com_x[bi], mz + body.mass * kin.com_z[bi]
    mvx, mvz = mvx + body.mass * vx, mvz + body.mass * vz
  inv = 1.0 / pm.total_mass
  return (mx * inv, mz * inv), (mvx * inv, mvz * inv)
