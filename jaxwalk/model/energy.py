"""Metabolic energy rate of each muscle (docs/model.md section 10; Bhargava et al. 2004, B04).

E_dot = A_dot + M_dot + S_dot + B_dot + W_dot  [W], with
  A_dot = m [40 lam sin(pi S/2) + 133 (1 - lam)(1 - cos(pi S/2))]             activation
  M_dot = m g(l_ce/l_opt) [74 lam sin(pi A/2) + 111 (1 - lam)(1 - cos(pi A/2))] maintenance
  S_dot = -alpha v_ce, alpha = 0.16 F_iso + 0.18 F_ce shortening, 0.157 F_ce lengthening
  W_dot = -F_ce v_ce where positive (positive work only)
  B_dot = 0.0225 m                                                            basal
Lengthening makes S_dot negative; jaxwalk floors the heat-and-work part at zero, so a
muscle never spends less than its basal rate (the negative-heat guard of B04's successors;
model.md §10 leaves it open).
"""

from __future__ import annotations

import jax.numpy as jnp


def length_factor(l_norm):
  """g(l_ce/l_opt): piecewise linear through (0, .5), (.5, .5), (1, 1), (1.5, 0); 0 beyond."""
  # Written out rather than jnp.interp, whose search is a loop per call on the hot path.
  return jnp.where(l_norm < 0.5, 0.5,
                   jnp.where(l_norm < 1.0, l_norm, jnp.maximum(1.0 - 2.0 * (l_norm - 1.0), 0.0)))


def activation_heat(stim, mass, lam):
  x = 0.5 * jnp.pi * stim
  return mass * (40.0 * lam * jnp.sin(x) + 133.0 * (1.0 - lam) * (1.0 - jnp.cos(x)))


def maintenance_heat(act, l_norm, mass, lam):
  x = 0.5 * jnp.pi * act
  return mass * length_factor(l_norm) * (74.0 * lam * jnp.sin(x) + 111.0 * (1.0 - lam) * (1.0 - jnp.cos(x)))


def shortening_heat(v_ce, f_ce, f_iso):
  alpha = jnp.where(v_ce < 0.0, 0.16 * f_iso + 0.18 * f_ce, 0.157 * f_ce)
  return -alpha * v_ce


def work_rate(v_ce, f_ce):
  return jnp.maximum(-f_ce * v_ce, 0.0)


def basal_rate(mass):
  return 0.0225 * mass


def metabolic_rate(stim, act, l_norm, v_ce, f_ce, f_iso, mass, lam):
  """Total metabolic power of each muscle [W]; never below its basal rate."""
  active = (activation_heat(stim, mass, lam) + maintenance_heat(act, l_norm, mass, lam)
            + shortening_heat(v_ce, f_ce, f_iso) + work_rate(v_ce, f_ce))
  return jnp.maximum(active, 0.0) + basal_rate(mass)
