"""Mesh spring-damper ground contact with stick-slip (docs/model.md section 9, thesis 3.1.3).

Per contact point of the sole mesh, with ground height h(x) and penetration dz = h - z > 0:
  normal      F_z = k_z dz (1 - d_z zdot), clamped at >= 0 (so 0 once zdot >= 1/d_z)
  stiction    entered when |xdot| < v_stick; dx is the offset from where it began:
              F_x = -k_xy dx (1 + sgn(dx) d_xy xdot), the bracket clamped at >= 0
  sliding     once |F_x| >= mu F_z:  F_x = -sgn(xdot) mu F_z
Walking is planar, so only x is tangential.  Each point also reports the damping
coefficients -dF/dv, which physics.py integrates implicitly: the normal damping
k_z d_z dz is far too stiff for an explicit step with a light foot.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class ContactParams(NamedTuple):
  k_z: float
  d_z: float
  k_xy: float
  d_xy: float
  mu: float
  stiction_speed: float


class ContactState(NamedTuple):
  stuck: jax.Array    # (..., P) bool: point in stiction
  anchor: jax.Array   # (..., P) x where stiction began [m]


class ContactForces(NamedTuple):
  fx: jax.Array       # (P,) [N]
  fz: jax.Array       # (P,) [N]
  cx: jax.Array       # (P,) -dfx/dxdot [N s/m], >= 0
  cz: jax.Array       # (P,) -dfz/dzdot [N s/m], >= 0


class Ground(NamedTuple):
  """The ground's height h(x) = slope x + a row of smooth bumps (each a raised cosine of
  `height` and `half_width`, one every `period` metres from `phase`; none when height is
  0).  Scalars, or arrays of one shape for a batch of grounds.  The contact spring stays
  vertical, so a slope is the approximation of a small incline (a few percent)."""
  slope: jax.Array
  height: jax.Array       # [m]
  half_width: jax.Array   # [m]
  period: jax.Array       # [m]
  phase: jax.Array        # [m] x of the first bump's top


def flat_ground() -> Ground:
  z = jnp.float32(0.0)
  return Ground(slope=z, height=z, half_width=jnp.float32(0.05), period=jnp.float32(1.0), phase=z)


def bumps(height, half_width, period, phase=0.0, slope=0.0) -> Ground:
  f = lambda v: jnp.asarray(v, jnp.float32)
  return Ground(slope=f(slope), height=f(height), half_width=f(half_width), period=f(period),
                phase=f(phase))


def flat_ground_height(x):
  return jnp.zeros_like(x)


def ground_height(x, g: Ground):
  """Ground height at positions x (any shape)."""
  period = jnp.maximum(g.period, 1e-6)
  d = x - g.phase - period * jnp.round((x - g.phase) / period)     # offset from the nearest top
  u = d / jnp.maximum(g.half_width, 1e-6)
  bump = jnp.where(jnp.abs(u) < 1.0, 0.5 * (1.0 + jnp.cos(jnp.pi * u)), 0.0)
  return g.slope * x + g.height * bump


def init(shape) -> ContactState:
  """No point stuck; `shape` is that of the sole points, e.g. (feet, points per foot)."""
  return ContactState(stuck=jnp.zeros(shape, bool), anchor=jnp.zeros(shape, jnp.float32))


def normal_force(dz, zdot, p: ContactParams):
  """F_z >= 0 for penetration dz (> 0 in contact) and vertical velocity zdot (down < 0)."""
  return jnp.where(dz > 0.0, jnp.maximum(p.k_z * dz * (1.0 - p.d_z * zdot), 0.0), 0.0)


def step(s: ContactState, x, z, xdot, zdot, h, p: ContactParams):
  """Forces at every point from its position, velocity and the ground height under it.

  Returns (next contact state, ContactForces).
  """
  dz = h - z
  touching = dz > 0.0
  fz = normal_force(dz, zdot, p)
  cz = jnp.where(fz > 0.0, p.k_z * p.d_z * dz, 0.0)

  start = touching & ~s.stuck & (jnp.abs(xdot) < p.stiction_speed)
  anchor = jnp.where(start, x, s.anchor)
  stuck = touching & (s.stuck | start)
  dx = x - anchor
  factor = 1.0 + jnp.sign(dx) * p.d_xy * xdot
  fx_stick = -p.k_xy * dx * jnp.maximum(factor, 0.0)
  slip = stuck & (jnp.abs(fx_stick) >= p.mu * fz)
  stuck = stuck & ~slip
  fx_slide = -jnp.sign(xdot) * p.mu * fz
  fx = jnp.where(stuck, fx_stick, jnp.where(touching, fx_slide, 0.0))
  cx = jnp.where(stuck & (factor > 0.0), p.k_xy * jnp.abs(dx) * p.d_xy, 0.0)
  return ContactState(stuck=stuck, anchor=anchor), ContactForces(fx=fx, fz=fz, cx=cx, cz=cz)
