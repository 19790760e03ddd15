"""Every controller gain is a human-scale value scaled by MODEL.md section 2 (issue 9)."""

import math
import shutil

import numpy as np
import pytest

from jaxwalk.assembly import scaling
from jaxwalk.assembly.config import ROBOTS_DIR, ConfigError, load_controller_table, load_human_model
from jaxwalk.sim.robot import load_robot

TABLE = load_controller_table()
HUMAN = load_human_model()


def test_every_kind_scales_as_model_section_2_says():
  l, m = 0.25, 0.5
  r = scaling.ratios(l, m * 80.0, HUMAN)
  by_hand = {"dimensionless": 1.0, "angle": 1.0, "time": math.sqrt(l), "frequency": 1 / math.sqrt(l),
             "speed": math.sqrt(l), "torque": l * m, "rot_stiffness": l * m,
             "rot_damping": l * m * math.sqrt(l), "torque_per_length": m,
             "torque_per_speed": m * math.sqrt(l), "inertia": m * l * l, "length": l}
  for kind, f in by_hand.items():
    assert scaling.factor(kind, r) == pytest.approx(f, rel=1e-12), kind
  gains = scaling.controller_gains(TABLE, r)
  assert gains["trunk.kd"] == pytest.approx(100.0 * 0.125 * 0.5)        # Nm s/rad: l m sqrt(l)
  assert gains["initiation.com_kd"] == pytest.approx(1070.0 * 0.5 * 0.5)  # Nm s/m: m sqrt(l)
  assert gains["actuators.leg_bandwidth"] == pytest.approx(22.0 / 0.5)   # Hz: 1/sqrt(l)
  assert gains["arms.kp"] == TABLE["arms.kp"][0]                         # stimulation per rad


def test_a_scaled_robot_gets_exactly_the_scaled_gains(tmp_path):
  """CoMan's folder with leg length and mass changed: every gain moves by its kind's
  factor between the two, whatever the robot."""
  dst = tmp_path / "big"
  shutil.copytree(ROBOTS_DIR / "coman", dst, ignore=shutil.ignore_patterns("params"))
  toml = dst / "robot.toml"
  toml.write_text(toml.read_text().replace("leg_length = 0.52", "leg_length = 1.04")
                  .replace("scaling_mass = 31.0", "scaling_mass = 124.0"))
  coman, big = load_robot("coman"), load_robot(dst)
  assert big.ratios.length == pytest.approx(1.04) and big.ratios.mass == pytest.approx(1.55)
  for key, (value, kind) in TABLE.items():
    assert coman.gains[key] == pytest.approx(value * scaling.factor(kind, coman.ratios), rel=1e-12)
    expect = coman.gains[key] * scaling.factor(kind, big.ratios) / scaling.factor(kind, coman.ratios)
    assert big.gains[key] == pytest.approx(expect, rel=1e-12), key
  # ... and reach the controller: the initiation impedance and the soft limits.
  assert float(big.init.kp[0]) == pytest.approx(1500.0 * 1.04 * 1.55, rel=1e-6)
  # The hardware stops (controller.toml [stops]: 40 Nm s/rad at the human scale).
  assert big.limit_damping == pytest.approx(40.0 * 1.04 * 1.55 * math.sqrt(1.04))


def test_an_override_replaces_one_entry_and_an_unknown_one_is_refused(tmp_path):
  nao = load_robot("nao")
  # robots/nao/robot.toml sets fall.min_hip_height (with the reason next to it).
  assert nao.gains["fall.min_hip_height"] == 0.45
  assert nao.fall.min_hip_height == pytest.approx(0.45 * 0.33)
  dst = tmp_path / "bad"
  shutil.copytree(ROBOTS_DIR / "coman", dst, ignore=shutil.ignore_patterns("params"))
  (dst / "robot.toml").write_text((dst / "robot.toml").read_text() + "\n[overrides.trunk]\nkq = 3.0\n")
  with pytest.raises(ConfigError, match="unknown controller constants overridden: trunk.kq"):
    load_robot(dst)


def test_soft_limits_are_the_human_ranges_with_scaled_spring_dampers(coman):
  # MODEL §4: a spring-damper beyond the musculoskeletal model's ranges (human.toml), human
  # k = 1000 Nm/rad, d = 50 Nm s/rad, scaled by l m and l m sqrt(l).
  from jaxwalk.sim.walker import _spring_limit
  lm = coman.ratios.length * coman.ratios.mass
  assert coman.soft_stiffness == pytest.approx(1000.0 * lm)
  assert coman.soft_damping == pytest.approx(50.0 * lm * math.sqrt(coman.ratios.length))
  knee = list(coman.muscle_dof).index(coman.dof["knee_L"])
  assert coman.soft_limits[knee].tolist() == [0.0, 1.9]
  # knee 0.1 rad hyperextended and still: +0.1 k; flexing back at 1 rad/s inside: nothing.
  tau = _spring_limit(np.array([-0.1, 0.5]), np.array([0.0, 1.0]),
                      np.array([[0.0, 1.9], [0.0, 1.9]]), 1000.0, 50.0)
  assert np.asarray(tau).tolist() == pytest.approx([100.0, 0.0])
  # 0.2 rad beyond the hip's extension limit 0.5, still moving outward at 2 rad/s:
  tau = _spring_limit(np.array([0.7]), np.array([2.0]), np.array([[-1.5, 0.5]]), 1000.0, 50.0)
  assert float(tau[0]) == pytest.approx(-200.0 - 100.0)
