"""Dynamic scaling (docs/model.md §2) against the thesis's Table 4.2 and Appendix C."""

import math

import pytest

from jaxwalk.assembly import scaling
from jaxwalk.assembly.config import load_human_model

HUMAN = load_human_model()
ROBOTS = {"NAO": (0.33, 5.0), "CoMan": (0.52, 31.0), "WalkMan": (1.10, 142.0), "Atlas": (0.94, 172.0)}

# Table 4.2: F ratio, torque ratio, speed ratio, rate ratio.
TABLE_4_2 = {"NAO": (0.0625, 0.0206, 0.5744, 1.7409), "CoMan": (0.3875, 0.2015, 0.7211, 1.3867),
             "WalkMan": (1.77, 1.947, 1.048, 0.9541), "Atlas": (2.15, 2.021, 0.9695, 1.0314)}

# Appendix C (Tables C.3-C.10): muscle -> (F_max N, v_max l_opt/s, l_opt cm, l_slack cm, r0 cm
# of the first joint, mass kg), each with the decimals the thesis printed.
APPENDIX_C = {
    "NAO": {"SOL": ((250, 0), (10.4, 1), (1.3, 1), (8.5, 1), (1.6, 1), (0.04, 2)),
            "TA": ((50, 0), (20.8, 1), (1.9, 1), (7.9, 1), (1.3, 1), (0.01, 2)),
            "VAS": ((375, 0), (20.8, 1), (2.6, 1), (7.5, 1), (1.9, 1), (0.12, 2)),
            "HAM": ((187.5, 1), (20.8, 1), (3.3, 1), (10.2, 1), (1.6, 1), (0.07, 2)),
            "GLU": ((93.75, 2), (20.8, 1), (3.6, 1), (4.2, 1), (3.3, 1), (0.04, 2)),
            "HFL": ((125, 0), (20.8, 1), (3.6, 1), (3.3, 1), (3.3, 1), (0.05, 2))},
    "CoMan": {"SOL": ((1550, 0), (8.3, 1), (2.0, 1), (13.5, 1), (2.6, 1), (0.26, 2)),
              "TA": ((310, 0), (16.6, 1), (3.1, 1), (12.4, 1), (2.0, 1), (0.07, 2)),
              "GAS": ((581.2, 1), (16.6, 1), (2.6, 1), (20.8, 1), (2.6, 1), (0.12, 2)),
              "VAS": ((2325, 0), (16.6, 1), (4.1, 1), (11.9, 1), (3.1, 1), (0.79, 2)),
              "HAM": ((1162.5, 1), (16.6, 1), (5.2, 1), (16.1, 1), (2.6, 1), (0.49, 2)),
              "GLU": ((581.2, 1), (16.6, 1), (5.7, 1), (6.7, 1), (5.2, 1), (0.27, 2)),
              "HFL": ((775, 0), (16.6, 1), (5.7, 1), (5.2, 1), (5.2, 1), (0.36, 2))},
    "WalkMan": {"SOL": ((7100, 0), (5.7, 1), (4.4, 1), (28.6, 1), (5.5, 1), (1.20, 2)),
                "GAS": ((2662.5, 1), (11.4, 1), (5.5, 1), (44.0, 1), (5.5, 1), (0.56, 2)),
                "VAS": ((10650, 0), (11.4, 1), (8.8, 1), (25.3, 1), (6.6, 1), (3.62, 2)),
                "HAM": ((5325, 0), (11.4, 1), (11.0, 1), (34.1, 1), (5.5, 1), (2.25, 2)),
                "HFL": ((3550, 0), (11.4, 1), (12.1, 1), (11.0, 1), (11.0, 1), (1.6, 1))},
    "Atlas": {"SOL": ((8600, 0), (6.1, 1), (3.7, 1), (24.4, 1), (4.7, 1), (1.4, 1)),
              "TA": ((1720, 0), (12.3, 1), (5.6, 1), (22.5, 1), (3.7, 1), (0.4, 1)),
              "VAS": ((12900, 0), (12.3, 1), (7.5, 1), (21.6, 1), (5.6, 1), (4.3, 1)),
              "GLU": ((3225, 0), (12.3, 1), (10.3, 1), (12.2, 1), (9.4, 1), (1.5, 1)),
              "HFL": ((4300, 0), (12.3, 1), (10.3, 1), (9.4, 1), (9.4, 1), (1.9, 1))},
}


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_ratios_match_table_4_2(robot):
  r = scaling.ratios(*ROBOTS[robot], HUMAN)
  force, torque, speed, rate = TABLE_4_2[robot]
  assert r.force == pytest.approx(force, abs=0.006)   # the thesis rounds WalkMan's 1.775 to 1.77
  assert r.torque == pytest.approx(torque, rel=0.005)
  assert r.speed == pytest.approx(speed, rel=1e-3)
  assert r.rate == pytest.approx(rate, rel=1e-3)
  assert r.time == pytest.approx(math.sqrt(ROBOTS[robot][0]))


def _within_print(value, printed, decimals):
  # The thesis rounds or truncates to the printed decimals: allow one unit of the last digit.
  return abs(value - printed) <= 10.0 ** (-decimals) + 1e-9


@pytest.mark.parametrize("robot", list(APPENDIX_C))
def test_scaled_muscles_match_appendix_c(robot):
  r = scaling.ratios(*ROBOTS[robot], HUMAN)
  for name, expected in APPENDIX_C[robot].items():
    s = scaling.scale_muscle(HUMAN.muscles[name], r)
    ours = (s.F_max, s.v_max, 100 * s.l_opt, 100 * s.l_slack, 100 * s.joints[0][2], s.mass)
    labels = ("F_max", "v_max", "l_opt", "l_slack", "r0", "mass")
    for label, value, (printed, dec) in zip(labels, ours, expected):
      tol_ok = _within_print(value, printed, dec) or abs(value - printed) <= 0.006 * printed
      assert tol_ok, f"{robot} {name} {label}: {value:.4f} vs Appendix C {printed}"


def test_angles_rho_lambda_unchanged():
  r = scaling.ratios(0.52, 31.0, HUMAN)
  for name, spec in HUMAN.muscles.items():
    s = scaling.scale_muscle(spec, r)
    assert s.lam == spec.lam
    for a, b in zip(s.joints, spec.joints):
      assert a[3] == b[3] and a[4] == b[4] and a[5] == b[5]
