"""`jaxwalk evaluate`: every condition of the robustness table, in one batched call (issue 10).
Short walks here (the table itself walks 60 and 90 s)."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import DURATION
from jaxwalk import cli
from jaxwalk.model import contact
from jaxwalk.analysis import evaluate as ev


def test_conditions_scale_with_the_robot(coman):
  rows = ev.conditions(coman, pushes=3)
  labels = [r[0] for r in rows]
  assert labels[0].startswith("flat") and sum(l.startswith("push") for l in labels) == 3
  bumps = [g for l, g, _ in rows if l.startswith("bumps")]
  # 0.02, 0.04, 0.06 L_R: 1.04, 2.08 and 3.12 cm on CoMan (L_R 0.52 m).
  np.testing.assert_allclose([g["height"] for g in bumps], [0.0104, 0.0208, 0.0312])
  assert {g["slope"] for l, g, _ in rows if l.startswith("slope")} == {0.02, -0.02}
  g = ev._batched_ground(rows)
  assert g.height.shape == (len(rows),)
  # The ground of the first bump row, 0.3 L_R ahead: 1.04 cm at its top.
  i = labels.index([l for l in labels if l.startswith("bumps")][0])
  top = contact.ground_height(np.float32(0.3 * 0.52), contact.Ground(*(f[i] for f in g)))
  assert float(top) == pytest.approx(0.0104, rel=1e-5)


def test_shifted_bump_rows(coman):
  """--bump-phases 4: the lowest row again, moved on by 1/8, 3/8, 5/8, 7/8 of its 0.6 L_R
  period (0.039, 0.117, 0.195, 0.273 m on CoMan), none on the standard row."""
  base = ev.conditions(coman, pushes=0)
  rows = ev.conditions(coman, pushes=0, bump_phases=4)
  assert rows[:len(base)] == base and len(rows) == len(base) + 4
  shifted = [g for l, g, _ in rows[len(base):]]
  np.testing.assert_allclose([g["phase"] - 0.3 * 0.52 for g in shifted], [0.039, 0.117, 0.195, 0.273],
                             atol=1e-12)
  assert {g["height"] for g in shifted} == {0.02 * 0.52}
  # a bump's top moved on with its row: 1.04 cm at 0.3 L_R + 0.039 m
  g = ev._batched_ground(rows)
  i = len(base)
  top = contact.ground_height(np.float32(0.3 * 0.52 + 0.039), contact.Ground(*(f[i] for f in g)))
  assert float(top) == pytest.approx(0.0104, rel=1e-4)
  result = CliRunner().invoke(cli.app, ["evaluate", "gh10", "--bump-phases", "-2"])
  assert result.exit_code == 2 and "--bump-phases" in result.output


def test_table_rows_and_cli(coman):
  rows = ev.evaluate(coman, coman.space.gh10, pushes=2, duration=DURATION, long_duration=DURATION + 0.5)
  assert len(rows) == 1 + 1 + 2 + 3 + 2
  assert all(r["survived"] == (not r["fell"]) for r in rows)
  assert rows[1]["condition"] == f"flat {DURATION + 0.5:g} s"
  text = ev.table(rows)
  assert text.count("\n| ") == len(rows) and f"of {len(rows)} walks survived" in text
  assert "electrical CoT" in text and "metabolic" in text
  joints = ev.joint_table(rows[0])
  assert all(f"| {j} |" in joints for j in coman.actuators) and "off actuator" in joints
  assert set(rows[0]["joints"]) == set(coman.actuators)
  result = CliRunner().invoke(cli.app, ["evaluate", "gh10", "--pushes", "-1"])
  assert result.exit_code == 2 and "--pushes" in result.output
