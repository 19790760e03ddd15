"""Joint actuators and their low-level torque controllers (MODEL.md section 8, thesis 3.1.2).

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
limit clips the reference before it (walker.py), as the hardware would.  The thesis did not
compensate the back-EMF (its 3.1.2); robot.toml [actuators] bemf_compensation says whether
jaxwalk does (off by default, docs/MODELLING.md "Torques").

Ratings and energy from the same model (thesis 3.1.2, eqs. 3.5-3.7):
  no-load speed at the supply voltage   w_0 = V_max (k/R) / (k^2/R) = V_max / k
  copper loss                           R I^2 = R (T_m / k)^2 = T_m^2 / (k^2/R)
  electrical power                      V I = R I^2 + T_m w_m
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


class MotorOut(NamedTuple):
  """What one actuator step did, per joint (for the metrics and the electrical energy)."""
  torque: jax.Array        # link torque [Nm]
  motor_torque: jax.Array  # T_m, the motor's electromagnetic torque, joint side [Nm]
  motor_speed: jax.Array   # w_m, joint side [rad/s]
  saturated: jax.Array     # bool: the controller asked for more than the supply voltage


def no_load_speed(k_over_R, bemf, v_max):
  """w_0 = V_max (k/R) / (k^2/R): where T = (k/R) V - (k^2/R) w reaches 0 at full voltage."""
  return v_max * k_over_R / bemf


def copper_loss(motor_torque, bemf):
  """R I^2 with I = T_m / k: T_m^2 / (k^2/R) [W] (bemf = k^2/R > 0)."""
  return motor_torque * motor_torque / bemf


def electrical_power(motor_torque, motor_speed, bemf):
  """V I = R I^2 + T_m w_m [W], negative while the motor brakes more than it loses."""
  return copper_loss(motor_torque, bemf) + motor_torque * motor_speed


def sea_init(q_l, torque, p: SeaParams) -> SeaState:
  """Motor at rest with the spring already carrying `torque`."""
  return SeaState(theta_m=q_l + torque / p.K_s, omega_m=jnp.zeros_like(q_l))


def sea_load_torque(s: SeaState, q_l, w_l, p: SeaParams):
  """T_load, the torque the spring applies to the link."""
  return p.K_s * (s.theta_m - q_l) + p.D_s * (s.omega_m - w_l)


def sea_demand(s: SeaState, torque_ref, q_l, w_l, p: SeaParams):
  """The low-level controller's voltage before the supply saturates it."""
  theta_ref = q_l + torque_ref / p.K_s
  return (torque_ref / p.k_over_R + p.kp * (theta_ref - s.theta_m) + p.kd * (w_l - s.omega_m)
          + p.compensate * p.bemf / p.k_over_R * s.omega_m)


def sea_voltage(s: SeaState, torque_ref, q_l, w_l, p: SeaParams):
  """The low-level controller's voltage, saturated at the supply voltage."""
  return jnp.clip(sea_demand(s, torque_ref, q_l, w_l, p), -p.v_max, p.v_max)


def sea_advance(s: SeaState, torque_ref, q_l, w_l, p: SeaParams, dt):
  """One semi-implicit Euler step.  Returns (next state, MotorOut at the current state)."""
  t_load = sea_load_torque(s, q_l, w_l, p)
  demand = sea_demand(s, torque_ref, q_l, w_l, p)
  volts = jnp.clip(demand, -p.v_max, p.v_max)
  t_motor = p.k_over_R * volts - p.bemf * s.omega_m
  omega = s.omega_m + dt * (t_motor - t_load) / p.J_m
  out = MotorOut(torque=t_load, motor_torque=t_motor, motor_speed=s.omega_m,
                 saturated=jnp.abs(demand) > p.v_max)
  return SeaState(theta_m=s.theta_m + dt * omega, omega_m=omega), out


def sea_step(s: SeaState, torque_ref, q_l, w_l, p: SeaParams, dt):
  """One semi-implicit Euler step.  Returns (next state, link torque at the current state)."""
  s, out = sea_advance(s, torque_ref, q_l, w_l, p, dt)
  return s, out.torque


class DcParams(NamedTuple):
  k_over_R: jax.Array   # [Nm/V], joint side
  bemf: jax.Array       # k^2/R [Nm s/rad], joint side
  compensate: jax.Array
  v_max: jax.Array      # supply voltage [V]


def dc_torque(volts, omega, p: DcParams):
  """T = (k/R) V - (k^2/R) w  (thesis eq. 3.7, inductance neglected)."""
  return p.k_over_R * volts - p.bemf * omega


def dc_demand(torque_ref, omega, p: DcParams):
  """Open-loop torque control: feedforward, with optional back-EMF compensation."""
  return (torque_ref + p.compensate * p.bemf * omega) / p.k_over_R


def dc_voltage(torque_ref, omega, p: DcParams):
  """dc_demand saturated at the supply voltage."""
  return jnp.clip(dc_demand(torque_ref, omega, p), -p.v_max, p.v_max)


def dc_out(torque_ref, omega, p: DcParams) -> MotorOut:
  """What a DC-motor joint does for a torque command at joint speed omega."""
  demand = dc_demand(torque_ref, omega, p)
  t = dc_torque(jnp.clip(demand, -p.v_max, p.v_max), omega, p)
  return MotorOut(torque=t, motor_torque=t, motor_speed=omega, saturated=jnp.abs(demand) > p.v_max)


def dc_step(torque_ref, omega, p: DcParams):
  """The torque a DC-motor joint delivers for a torque command at joint speed omega."""
  return dc_out(torque_ref, omega, p).torque
