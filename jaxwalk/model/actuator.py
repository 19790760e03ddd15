"""Joint actuators and their low-level torque controllers (docs/model.md section 8, thesis 3.1.2).

DC motor (NAO):  T = (k/R) V - (k^2/R) w                                   (thesis eq. 3.7)
  The motor's inductance is neglected, so the current follows the voltage at once and
  an open-loop voltage V = (T_ref [+ (k^2/R) w]) / (k/R) delivers the torque.
SEA (CoMan, WalkMan, Atlas):
  J_m dw_m/dt = T_m - T_load,  T_m = (k/R) V - (k^2/R) w_m                 (eqs. 3.8, 3.9)
  T_load = K_s (theta_m - theta_l) + D_s (w_m - w_l)                        (eq. 3.10)
All figures are joint-side (after the gearbox), as Tables B.1-B.3 give them.

Low-level SEA controller (jaxwalk's design; the thesis's Fig. 3.4 is not reproduced): the
motor tracks theta_l + T_ref/K_s, the angle at which the spring carries T_ref, with
  V = T_ref/(k/R) + kp (theta_l + T_ref/K_s - theta_m) + kd (w_l - w_m) [+ (k^2/R) w_m/(k/R)]
i.e. a torque feedforward, a PD loop on the motor, and optionally back-EMF compensation.
The gains place the motor's closed loop (load held) at a chosen bandwidth and damping.
Every controller's voltage saturates at the motor's supply voltage, and the joint's torque
limit clips the reference before it (walker.py), as the hardware would.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp


class SeaParams(NamedTuple):
  """Per actuated joint, each shape (n,)."""
  J_m: jax.Array        # [kg m^2]
  k_over_R: jax.Array   # [Nm/V]
  bemf: jax.Array       # k^2/R [Nm s/rad]
  K_s: jax.Array        # [Nm/rad]
  D_s: jax.Array        # [Nm s/rad]
  kp: jax.Array         # [V/rad]
  kd: jax.Array         # [V s/rad]
  compensate: jax.Array # 1.0 to cancel the back-EMF in the controller, else 0.0
  v_max: jax.Array      # supply voltage [V]: the controller's output saturates there


class SeaState(NamedTuple):
  theta_m: jax.Array    # motor angle, joint side [rad]
  omega_m: jax.Array    # [rad/s]


def design_gains(J_m, k_over_R, bemf, K_s, D_s, bandwidth_hz, damping_ratio, compensate):
  """(kp, kd) giving the motor loop J s^2 + c s + K' natural frequency and damping ratio.

  K' = K_s + (k/R) kp and c = D_s + (k/R) kd + (1 - compensate) k^2/R; gains never go
  negative (a spring already stiffer than asked needs no position gain).
  """
  w = 2.0 * math.pi * bandwidth_hz
  kp = max(J_m * w * w - K_s, 0.0) / k_over_R
  c_left = 2.0 * damping_ratio * w * J_m - D_s - (0.0 if compensate else bemf)
  kd = max(c_left, 0.0) / k_over_R
  return kp, kd


def sea_init(q_l, torque, p: SeaParams) -> SeaState:
  """Motor at rest with the spring already carrying `torque`."""
  return SeaState(theta_m=q_l + torque / p.K_s, omega_m=jnp.zeros_like(q_l))


def sea_load_torque(s: SeaState, q_l, w_l, p: SeaParams):
  """T_load, the torque the spring applies to the link."""
  return p.K_s * (s.theta_m - q_l) + p.D_s * (s.omega_m - w_l)


def sea_voltage(s: SeaState, torque_ref, q_l, w_l, p: SeaParams):
  """The low-level controller's voltage, saturated at the supply voltage."""
  theta_ref = q_l + torque_ref / p.K_s
  volts = (torque_ref / p.k_over_R + p.kp * (theta_ref - s.theta_m) + p.kd * (w_l - s.omega_m)
           + p.compensate * p.bemf / p.k_over_R * s.omega_m)
  return jnp.clip(volts, -p.v_max, p.v_max)


def sea_step(s: SeaState, torque_ref, q_l, w_l, p: SeaParams, dt):
  """One semi-implicit Euler step.  Returns (next state, link torque at the current state)."""
  t_load = sea_load_torque(s, q_l, w_l, p)
  volts = sea_voltage(s, torque_ref, q_l, w_l, p)
  t_motor = p.k_over_R * volts - p.bemf * s.omega_m
  omega = s.omega_m + dt * (t_motor - t_load) / p.J_m
  return SeaState(theta_m=s.theta_m + dt * omega, omega_m=omega), t_load


class DcParams(NamedTuple):
  k_over_R: jax.Array   # [Nm/V], joint side
  bemf: jax.Array       # k^2/R [Nm s/rad], joint side
  compensate: jax.Array
  v_max: jax.Array      # supply voltage [V]


def dc_torque(volts, omega, p: DcParams):
  """T = (k/R) V - (k^2/R) w  (thesis eq. 3.7, inductance neglected)."""
  return p.k_over_R * volts - p.bemf * omega


def dc_voltage(torque_ref, omega, p: DcParams):
  """Open-loop torque control: feedforward, with optional back-EMF compensation, saturated
  at the supply voltage."""
  volts = (torque_ref + p.compensate * p.bemf * omega) / p.k_over_R
  return jnp.clip(volts, -p.v_max, p.v_max)


def dc_step(torque_ref, omega, p: DcParams):
  """The torque a DC-motor joint delivers for a torque command at joint speed omega."""
  return dc_torque(dc_voltage(torque_ref, omega, p), omega, p)
