"""Issue 20: every torque through the robot's actuators -- the stop law, the motor's
ratings and copper losses, the per-joint log, and the torque variants, against numbers
worked out by hand."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.assembly.config import ConfigError, torques_variant
from jaxwalk.model import actuator
from jaxwalk.model import joint_log
from jaxwalk.sim import walker
from jaxwalk.sim.robot import load_robot

RANGE = np.array([[-1.0, 1.0]])


def _stop(q, qd, push_only):
  return float(walker._spring_limit(jnp.float32([q]), jnp.float32([qd]), RANGE, 1000.0, 50.0,
                                    push_only)[0])


def test_stop_pushes_only():
  # 0.02 rad beyond the upper end, still moving in at 0.5 rad/s:
  # -1000 x 0.02 - 50 x 0.5 = -20 - 25 = -45 Nm, pushing out: kept.
  assert _stop(1.02, 0.5, True) == pytest.approx(-45.0, rel=1e-5)
  # Leaving at 1 rad/s: -20 + 50 = +30 Nm would pull the joint into the stop: clipped to 0.
  assert _stop(1.02, -1.0, False) == pytest.approx(30.0, rel=1e-5)
  assert _stop(1.02, -1.0, True) == 0.0
  # 0.01 rad below the lower end: +10 Nm spring; moving in at 0.2 rad/s adds +10 -> 20 Nm.
  assert _stop(-1.01, -0.2, True) == pytest.approx(20.0, rel=1e-4)
  # Leaving at 0.5 rad/s: 10 - 25 = -15 Nm, a pull: 0.
  assert _stop(-1.01, 0.5, False) == pytest.approx(-15.0, rel=1e-4)
  assert _stop(-1.01, 0.5, True) == 0.0
  # Inside the range: nothing, whatever the speed.
  assert _stop(0.5, 3.0, True) == 0.0


def test_copper_loss_of_a_current():
  # WALK-MAN type 4 (Table B.3): k = 4.62 Nm/A, R = 0.6744 Ohm.  At I = 10 A the motor makes
  # T_m = k I = 46.2 Nm and loses R I^2 = 0.6744 x 100 = 67.44 W in its windings.
  k, R = 4.62, 0.6744
  assert float(actuator.copper_loss(46.2, k * k / R)) == pytest.approx(67.44, rel=1e-6)
  # Electrical power V I = R I^2 + T_m w: at w = 2 rad/s, 67.44 + 46.2 x 2 = 159.84 W.
  assert float(actuator.electrical_power(46.2, 2.0, k * k / R)) == pytest.approx(159.84, rel=1e-6)


def test_no_load_speed_of_nao_knee_motor():
  # Table B.1 type 3 (RE-Max 24, 130.85:1): k = 2.8 Nm/A, R = 6.44 Ohm, supply 17.9 V
  # (robot.toml: the table's 61.1 rpm x k).  w_0 = V / k = 17.9 / 2.8 = 6.393 rad/s; the
  # table's 61.1 rpm is 61.1 x 2 pi / 60 = 6.398 rad/s.
  w0 = actuator.no_load_speed(2.8 / 6.44, 2.8 ** 2 / 6.44, 17.9)
  assert w0 == pytest.approx(6.393, abs=1e-3)
  assert w0 == pytest.approx(61.1 * 2 * np.pi / 60, rel=1e-3)
  nao = load_robot("nao")
  knee = nao.actuators.index("knee_L")
  assert nao.speed_limit[knee] == pytest.approx(6.393, abs=1e-3)
  # A DC joint at its no-load speed with full voltage makes no torque.
  p = actuator.DcParams(k_over_R=jnp.float32(2.8 / 6.44), bemf=jnp.float32(2.8 ** 2 / 6.44),
                        compensate=jnp.float32(0.0), v_max=jnp.float32(17.9))
  out = actuator.dc_out(jnp.float32(100.0), jnp.float32(w0), p)
  assert abs(float(out.torque)) < 1e-4 and bool(out.saturated)


def test_joint_log_of_a_hand_made_trajectory():
  # Two joints, four steps of 0.1 s, the first not counted (still initiating).
  f, t = False, True
  steps = [  # on_soft, on_stop, saturated, at_limit, soft, stop, passive, actuator, speed, power
      ([t, t], [t, t], [t, t], [t, t], [9., 9.], [9., 9.], [9., 9.], [9., 9.], [9., 9.], 99.),
      ([t, f], [f, f], [f, t], [f, f], [5., 0.], [0., 0.], [0., 0.], [10., 4.], [1., -2.], 20.),
      ([f, f], [f, t], [f, t], [t, f], [0., 0.], [0., -30.], [0., -30.], [-20., 6.], [-3., 1.], 0.),
      ([f, f], [f, f], [f, f], [t, f], [0., 0.], [0., 0.], [0., 0.], [10., 0.], [2., 0.], 10.),
  ]
  log = joint_log.init(2)
  for i, row in enumerate(steps):
    x = joint_log.JointStep(*[jnp.asarray(v) for v in row])
    log = joint_log.update(log, x, jnp.bool_(i > 0), 0.1)
  np.testing.assert_array_equal(log.soft_steps, [1, 0])
  np.testing.assert_array_equal(log.stop_steps, [0, 1])
  np.testing.assert_array_equal(log.sat_steps, [0, 2])
  np.testing.assert_array_equal(log.limit_steps, [2, 0])
  np.testing.assert_allclose(log.soft_peak, [5.0, 0.0])
  np.testing.assert_allclose(log.stop_peak, [0.0, 30.0])
  np.testing.assert_allclose(log.speed_peak, [3.0, 2.0])
  # Impulses: joint 0 actuator (10 + 20 + 10) x 0.1 = 4 Nm s; joint 1 (4 + 6) x 0.1 = 1 and
  # passive 30 x 0.1 = 3, so 3 / (3 + 1) = 75% of joint 1's impulse came from its stop.
  np.testing.assert_allclose(log.actuator_impulse, [4.0, 1.0], rtol=1e-6)
  np.testing.assert_allclose(log.passive_impulse, [0.0, 3.0], rtol=1e-6)
  np.testing.assert_allclose(joint_log.off_actuator_share(log), [0.0, 0.75], rtol=1e-6)
  # Energy (20 + 0 + 10) x 0.1 = 3 J.
  assert float(log.electrical_energy) == pytest.approx(3.0, rel=1e-6)


def test_torque_variants_and_ratings():
  with pytest.raises(ConfigError, match="unknown torques variant"):
    torques_variant("fair")
  honest, legacy = load_robot("walkman"), load_robot("walkman", torques="legacy")
  assert honest.torques.name == "honest" and legacy.torques.name == "legacy"
  # WALK-MAN's xacro efforts (robot.toml): hip and knee pitch 400, ankle 330, WaistSag 220 Nm.
  lim = dict(zip(honest.actuators, honest.torque_limit))
  assert (lim["hip_L"], lim["knee_R"], lim["ankle_L"], lim["trunk"]) == (400.0, 400.0, 330.0, 220.0)
  # Legacy: the adult peaks of controller.toml scaled by l m = 1.1 x 142 / 80 = 1.9525,
  # 300 x 1.9525 = 585.75 and 250 x 1.9525 = 488.125 Nm, as the gains table gives them.
  lim = dict(zip(legacy.actuators, legacy.torque_limit))
  assert lim["hip_L"] == pytest.approx(legacy.gains["torque_limit.hip"], rel=1e-12) == 585.75
  assert lim["ankle_R"] == pytest.approx(legacy.gains["torque_limit.ankle"], rel=1e-12) == 488.125
  # The thesis did not compensate the back-EMF; the legacy physics did.
  assert float(np.max(honest.sea.compensate)) == 0.0 and float(np.min(legacy.sea.compensate)) == 1.0
  # Stops: honest pushes only, with 40 Nm s/rad at the human scale; legacy 50, both ways.
  assert honest.push_only_stops and not legacy.push_only_stops
  assert honest.limit_damping / legacy.limit_damping == pytest.approx(40.0 / 50.0)
  assert not honest.soft_on_joint and legacy.soft_on_joint
  # The no-load speed of type 4 at 48 V: 48 x 6.852 / 31.17 = 10.55 rad/s.
  assert honest.speed_limit[0] == pytest.approx(10.55, abs=0.01)


def test_unknown_variant_is_one_line_of_error(tmp_path):
  from typer.testing import CliRunner
  from jaxwalk import cli
  runner = CliRunner()
  result = runner.invoke(cli.app, ["rollout", "--torques", "fair"])
  assert result.exit_code == 2 and result.output.startswith("error: unknown torques variant 'fair'")
  bad = tmp_path / "p.json"
  bad.write_text('{"robot": "coman", "torques": 3, "params": {}}')
  result = runner.invoke(cli.app, ["evaluate", str(bad)])
  assert result.exit_code == 2 and "torques: must be a variant name" in result.output
  assert "Traceback" not in result.output
