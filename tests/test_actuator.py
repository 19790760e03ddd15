"""Actuators and low-level control (docs/model.md §8, Tables B.1/B.2)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.model import actuator

# CoMan type 2 (HipPitch, KneePitch, FootPitch), Table B.2.
J_M, K_R, BEMF, K_S, D_S = 0.1387, 6.175, 25.52, 395.46, 0.198


def _params(bandwidth=30.0, zeta=0.7, compensate=True, v_max=1e9, kd=None):
  kp, kd_design = actuator.design_gains(J_M, K_R, K_S, D_S, bandwidth, zeta)
  kd = kd_design if kd is None else kd
  a = lambda v: jnp.asarray([v], jnp.float32)
  return actuator.SeaParams(a(J_M), a(K_R), a(BEMF), a(K_S), a(D_S), a(kp), a(kd),
                            a(1.0 if compensate else 0.0), a(v_max)), kp, kd


def test_spring_torque_by_hand():
  p, *_ = _params()
  s = actuator.SeaState(theta_m=jnp.asarray([0.1]), omega_m=jnp.asarray([2.0]))
  t = actuator.sea_load_torque(s, jnp.asarray([0.05]), jnp.asarray([1.0]), p)
  assert float(t[0]) == pytest.approx(K_S * 0.05 + D_S * 1.0, rel=1e-6)


def test_gain_design_places_the_motor_loop():
  _, kp, kd = _params(30.0, 0.7, True)
  w = 2 * math.pi * 30.0
  assert K_S + K_R * kp == pytest.approx(J_M * w * w, rel=1e-9)
  assert D_S + K_R * kd == pytest.approx(2 * 0.7 * w * J_M, rel=1e-9)
  # By hand: w = 188.50 rad/s, J w^2 = 0.1387 x 35531 = 4928.2, kp = (4928.2 - 395.46) / 6.175
  # = 734.0 V/rad; 2 zeta w J = 1.4 x 188.50 x 0.1387 = 36.60, kd = (36.60 - 0.198) / 6.175
  # = 5.896 V s/rad.  The back-EMF's 25.52 Nm s/rad is not subtracted, compensated or not.
  assert kp == pytest.approx(734.0, abs=0.1) and kd == pytest.approx(5.896, abs=1e-3)
  _, _, kd_raw = _params(30.0, 0.7, False)
  assert kd_raw == kd


def _held_by_impedance(p, inertia, kp_out, kd_out, q0=0.01, seconds=1.0, dt=5e-4):
  """|theta_l| over the last 0.1 s of a link of `inertia` on one SEA whose torque reference is
  an impedance -kp_out theta_l - kd_out w_l (the initiation's law, initiation.leg_torques),
  started q0 away from its pose with the spring unloaded."""
  def step(c, _):
    s, q, w = c
    s, t = actuator.sea_step(s, -kp_out * q - kd_out * w, q, w, p, dt)
    w = w + dt * t / inertia
    q = q + dt * w
    return (s, q, w), jnp.abs(q[0])
  s0 = actuator.sea_init(jnp.asarray([q0]), jnp.zeros(1), p)
  _, q = jax.lax.scan(step, (s0, jnp.asarray([q0]), jnp.zeros(1)), None, int(round(seconds / dt)))
  return float(jnp.max(q[-int(round(0.1 / dt)):]))


def test_uncompensated_sea_holds_a_light_link_under_the_initiation_impedance():
  """CoMan's initiation chattered without back-EMF compensation (docs/MODELLING.md
  "Torques"): the design then counted k^2/R in the loop's damping, kd = (2 zeta w J_m -
  D_s - k^2/R) / (k/R) = (36.60 - 0.198 - 25.52) / 6.175 = 1.762 V s/rad at 30 Hz.  But the
  back-EMF drags on the motor's absolute speed: when the link moves it does not damp the
  motor's motion against the link.  A 0.03 kg m^2 link (CoMan's thigh has 0.0265 kg m^2
  about its centre of mass, figures.json; a mode of hip and knee turning opposite ways turns
  it about there) under CoMan's initiation impedance (controller.toml 1500 Nm/rad and
  70 Nm s/rad times its scale:
  302.25 and 10.17) then grows from 0.01 rad; with kd = 5.896 it settles."""
  old_kd = (2 * 0.7 * 2 * math.pi * 30.0 * J_M - D_S - BEMF) / K_R
  assert old_kd == pytest.approx(1.762, abs=1e-3)
  p_new, *_ = _params(compensate=False)
  p_old, *_ = _params(compensate=False, kd=old_kd)
  assert _held_by_impedance(p_new, 0.03, 302.25, 10.17) < 1e-4     # decayed 100-fold
  assert _held_by_impedance(p_old, 0.03, 302.25, 10.17) > 0.01     # grew


def test_torque_step_is_tracked_with_the_link_held():
  p, *_ = _params()
  dt = 5e-4
  s = actuator.sea_init(jnp.zeros(1), jnp.zeros(1), p)
  ref = jnp.asarray([20.0])
  step = jax.jit(lambda s: actuator.sea_step(s, ref, jnp.zeros(1), jnp.zeros(1), p, dt))
  torques = []
  for _ in range(400):   # 0.2 s
    s, t = step(s)
    torques.append(float(t[0]))
  assert torques[-1] == pytest.approx(20.0, rel=1e-3)
  # 30 Hz design, damping 0.7: within 5% by 40 ms.
  assert abs(torques[80] - 20.0) < 1.0


def test_back_emf_costs_torque_without_compensation():
  # Link moving at 2 rad/s: the uncompensated motor loses (k^2/R) w to back-EMF until its
  # position loop catches up; the compensated one tracks the reference.
  dt = 5e-4
  out = {}
  for comp in (True, False):
    p, *_ = _params(compensate=comp)
    s = actuator.sea_init(jnp.zeros(1), jnp.asarray([10.0]), p)
    s = s._replace(omega_m=jnp.asarray([2.0]))
    q = jnp.zeros(1)
    for _ in range(200):
      s, t = actuator.sea_step(s, jnp.asarray([10.0]), q, jnp.asarray([2.0]), p, dt)
      q = q + 2.0 * dt
    out[comp] = float(t[0])
  assert out[True] == pytest.approx(10.0, abs=0.2)
  assert out[False] < 9.5


def test_supply_voltage_saturates_the_sea():
  """With a 1 V supply the motor cannot produce what a 20 Nm step asks: its voltage stays
  at the supply (k/R x 1 V = 6.2 Nm of motor torque at rest)."""
  p, *_ = _params(v_max=1.0)
  s = actuator.sea_init(jnp.zeros(1), jnp.zeros(1), p)
  volts = actuator.sea_voltage(s, jnp.asarray([20.0]), jnp.zeros(1), jnp.zeros(1), p)
  assert float(volts[0]) == pytest.approx(1.0)
  assert float(actuator.sea_voltage(s, jnp.asarray([-20.0]), jnp.zeros(1), jnp.zeros(1), p)[0]) == -1.0


def test_dc_motor_equation():
  p = actuator.DcParams(k_over_R=jnp.float32(4.3 / 6.44), bemf=jnp.float32(4.3 ** 2 / 6.44),
                        compensate=jnp.float32(0.0), v_max=jnp.float32(1e9))
  # Table B.1 type 1 (k = 4.3 Nm/A, R = 6.44 ohm): 12 V at 1 rad/s.
  t = actuator.dc_torque(12.0, 1.0, p)
  assert float(t) == pytest.approx(4.3 / 6.44 * 12 - 4.3 ** 2 / 6.44 * 1.0, rel=1e-6)
  v = actuator.dc_voltage(2.0, 0.0, p)
  assert float(actuator.dc_torque(v, 0.0, p)) == pytest.approx(2.0, rel=1e-6)
  pc = p._replace(compensate=jnp.float32(1.0))
  v = actuator.dc_voltage(2.0, 3.0, pc)
  assert float(actuator.dc_torque(v, 3.0, pc)) == pytest.approx(2.0, rel=1e-5)


def test_dc_motor_stalls_at_its_supply_voltage():
  """NAO type 3 (Table B.1: k = 2.8 Nm/A, R = 6.44 ohm, no-load 61.1 rpm): at 17.9 V the
  stall torque is 2.8/6.44 x 17.9 = 7.78 Nm, the table's 7.8 Nm, and no command gets more;
  at the no-load speed the motor delivers nothing."""
  k, R = 2.8, 6.44
  p = actuator.DcParams(k_over_R=jnp.float32(k / R), bemf=jnp.float32(k * k / R),
                        compensate=jnp.float32(1.0), v_max=jnp.float32(17.9))
  assert float(actuator.dc_step(50.0, 0.0, p)) == pytest.approx(k / R * 17.9, rel=1e-5)
  assert float(actuator.dc_step(3.0, 0.0, p)) == pytest.approx(3.0, rel=1e-5)
  no_load = 61.1 * 2 * math.pi / 60
  assert abs(float(actuator.dc_step(50.0, no_load, p))) < 0.05
