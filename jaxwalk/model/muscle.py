"""Hill-type muscle-tendon unit (docs/model.md section 3; Geyer & Herr 2010).

Sign convention: v_ce < 0 is shortening and v_max is negative (v_max = -v_table * l_opt).
State per muscle: fibre length l_ce [m] and activation A.  Forces are computed from the
current state; the fibre velocity comes from the force equilibrium
F_se = A F_max f_l f_v + F_pe - F_be solved for f_v and inverted (model.md §3).

All functions are elementwise over arrays of muscles and safe in float32: every division
has a floor, and the fibre velocity is bounded, so no particle produces NaN.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class HillConstants(NamedTuple):
  """Shape constants of model.md §3, shared by every muscle."""
  w: float = 0.56
  c: float = -2.995732273553991   # ln(0.05)
  N: float = 1.5
  K: float = 5.0
  eps_ref: float = 0.04


class MuscleParams(NamedTuple):
  """Per-muscle figures, already scaled to the robot; each an array of shape (n,)."""
  F_max: jax.Array    # [N]
  v_max: jax.Array    # [m/s], negative
  l_opt: jax.Array    # [m]
  l_slack: jax.Array  # [m]
  mass: jax.Array     # [kg]
  lam: jax.Array      # fraction of slow-twitch fibres


class MuscleState(NamedTuple):
  l_ce: jax.Array     # fibre length [m], shape (n,)
  act: jax.Array      # activation, shape (n,)


class MuscleOutput(NamedTuple):
  force: jax.Array    # F_m = F_se, the force on the skeleton [N]
  f_ce: jax.Array     # contractile force A F_max f_l f_v [N]
  f_iso: jax.Array    # A F_max f_l [N]
  v_ce: jax.Array     # fibre velocity [m/s]


# Fibre velocities are bounded to this many |v_max| so an unphysical state cannot explode.
_V_BOUND = 10.0
_TINY = 1e-6


def force_length(l_ce, l_opt, k: HillConstants = HillConstants()):
  """f_l = exp(c |(l_ce - l_opt) / (l_opt w)|^3); 1 at l_opt, 0.05 at l_opt (1 +- w)."""
  x = jnp.abs((l_ce - l_opt) / (l_opt * k.w))
  return jnp.exp(k.c * x ** 3)


def force_velocity(v_ce, v_max, k: HillConstants = HillConstants()):
  """f_v of model.md §3: 1 at rest, 0 at v_ce = v_max (< 0), towards N + (N-1)/(7.56 K) lengthening."""
  # Both branches are evaluated; guard each against its own pole on the other side.
  v_short = jnp.minimum(v_ce, 0.0)
  short = (v_max - v_short) / jnp.minimum(v_max + k.K * v_short, -_TINY)
  v_len = jnp.maximum(v_ce, 0.0)
  lengthen = k.N + (k.N - 1.0) * (v_max + v_len) / (7.56 * k.K * v_len - v_max)
  return jnp.where(v_ce < 0.0, short, lengthen)


def _fv_upper(k: HillConstants):
  # f_v tends to N + (N-1)/(7.56 K) as v_ce -> +inf; stay just below that asymptote.
  return k.N + 0.9 * (k.N - 1.0) / (7.56 * k.K)


def inverse_force_velocity(f_v, v_max, k: HillConstants = HillConstants()):
  """v_ce with force_velocity(v_ce) = f_v, for f_v in [0, N + (N-1)/(7.56 K))."""
  f_v = jnp.clip(f_v, 0.0, _fv_upper(k))
  # Shortening branch, f_v <= 1: v = v_max (1 - f_v) / (1 + K f_v).
  short = v_max * (1.0 - f_v) / (1.0 + k.K * f_v)
  # Lengthening branch, f_v > 1: v = v_max (f_v - 1) / (7.56 K (f_v - N) - (N - 1)).
  # The denominator is <= 7.56 K (upper - N) - (N - 1) = -0.1 (N - 1) < 0 after the clip.
  den = 7.56 * k.K * (f_v - k.N) - (k.N - 1.0)
  lengthen = v_max * (f_v - 1.0) / jnp.minimum(den, -_TINY)
  v = jnp.where(f_v <= 1.0, short, lengthen)
  bound = _V_BOUND * jnp.abs(v_max)
  return jnp.clip(v, -bound, bound)


def series_elastic(l_se, l_slack, F_max, k: HillConstants = HillConstants()):
  """F_se = F_max (eps / eps_ref)^2 for eps = (l_se - l_slack)/l_slack > 0, else 0."""
  eps = (l_se - l_slack) / l_slack
  return F_max * (jnp.maximum(eps, 0.0) / k.eps_ref) ** 2


def parallel_elastic_factor(l_ce, l_opt, k: HillConstants = HillConstants()):
  """f_pe with F_pe = F_max f_pe f_v: ((l_ce - l_opt)/(l_opt w))^2 beyond l_opt, else 0."""
  return (jnp.maximum(l_ce - l_opt, 0.0) / (l_opt * k.w)) ** 2


def buffer_elastic(l_ce, l_opt, F_max, k: HillConstants = HillConstants()):
  """F_be = F_max ((l_min - l_ce)/(l_opt w / 2))^2 below l_min = l_opt (1 - w), else 0."""
  l_min = l_opt * (1.0 - k.w)
  return F_max * (jnp.maximum(l_min - l_ce, 0.0) / (l_opt * k.w / 2.0)) ** 2


def fibre_velocity(l_ce, act, l_mtu, p: MuscleParams, k: HillConstants = HillConstants()):
  """Solve the MTU equilibrium for f_v and invert it (model.md §3).

  Returns (v_ce, F_se, f_l, f_v).
  """
  f_se = series_elastic(l_mtu - l_ce, p.l_slack, p.F_max, k)
  f_be = buffer_elastic(l_ce, p.l_opt, p.F_max, k)
  f_l = force_length(l_ce, p.l_opt, k)
  f_pe = parallel_elastic_factor(l_ce, p.l_opt, k)
  # Normalized by F_max; A >= S_MIN keeps the denominator away from 0 near l_opt, and the
  # floor covers fibres far from l_opt where f_l underflows.
  den = jnp.maximum(act * f_l + f_pe, _TINY)
  f_v = (f_se + f_be) / p.F_max / den
  f_v = jnp.clip(f_v, 0.0, _fv_upper(k))
  v_ce = inverse_force_velocity(f_v, p.v_max, k)
  return v_ce, f_se, f_l, f_v


def activation_step(act, stim, dt, tau, s_min=0.01, s_max=1.0):
  """tau dA/dt = S - A, integrated exactly over dt with S held; S clipped to [s_min, s_max]."""
  stim = jnp.clip(stim, s_min, s_max)
  return act + (stim - act) * (1.0 - jnp.exp(-dt / tau))


def equilibrium_length(l_mtu, act, p: MuscleParams, k: HillConstants = HillConstants(),
                       iterations: int = 40):
  """Fibre length at rest (v_ce = 0) for the given MTU length and activation, by bisection.

  Used to start every muscle in equilibrium so the first steps see no force transient.
  """
  def residual(l_ce):
    f_se = series_elastic(l_mtu - l_ce, p.l_slack, p.F_max, k)
    f_ce = act * p.F_max * force_length(l_ce, p.l_opt, k)
    f_pe = p.F_max * parallel_elastic_factor(l_ce, p.l_opt, k)
    f_be = buffer_elastic(l_ce, p.l_opt, p.F_max, k)
    return f_se - (f_ce + f_pe - f_be)   # decreasing in l_ce

  # At lo the tendon is stretched far (residual > 0); at hi it is slack (residual <= 0).
  lo = jnp.broadcast_to(0.05 * p.l_opt, l_mtu.shape)
  hi = jnp.maximum(l_mtu - p.l_slack, 3.0 * p.l_opt)

  def body(_, bounds):
    lo, hi = bounds
    mid = 0.5 * (lo + hi)
    positive = residual(mid) > 0.0   # tendon pulls harder than the fibre: fibre must be longer
    return jnp.where(positive, mid, lo), jnp.where(positive, hi, mid)

  lo, hi = jax.lax.fori_loop(0, iterations, body, (lo, hi))
  return 0.5 * (lo + hi)


def init(l_mtu, act, p: MuscleParams, k: HillConstants = HillConstants()) -> MuscleState:
  act = jnp.broadcast_to(jnp.asarray(act, jnp.float32), l_mtu.shape)
  return MuscleState(l_ce=equilibrium_length(l_mtu, act, p, k), act=act)


def output(state: MuscleState, l_mtu, p: MuscleParams, k: HillConstants = HillConstants()):
  """Forces and fibre velocity at the current state."""
  v_ce, f_se, f_l, f_v = fibre_velocity(state.l_ce, state.act, l_mtu, p, k)
  f_iso = state.act * p.F_max * f_l
  return MuscleOutput(force=f_se, f_ce=f_iso * f_v, f_iso=f_iso, v_ce=v_ce)


def advance(state: MuscleState, out: MuscleOutput, stim, p: MuscleParams, dt, tau,
            s_min=0.01, s_max=1.0) -> MuscleState:
  """One explicit Euler step of the fibre and an exact step of the activation."""
  l_ce = jnp.clip(state.l_ce + dt * out.v_ce, 0.05 * p.l_opt, 4.0 * p.l_opt)
  act = activation_step(state.act, stim, dt, tau, s_min, s_max)
  return MuscleState(l_ce=l_ce, act=act)


def step(state: MuscleState, stim, l_mtu, p: MuscleParams, dt, tau,
         k: HillConstants = HillConstants(), s_min=0.01, s_max=1.0):
  """output() then advance().  Returns (next state, output at the current state)."""
  out = output(state, l_mtu, p, k)
  return advance(state, out, stim, p, dt, tau, s_min, s_max), out
