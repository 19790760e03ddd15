"""The gait report (jaxwalk/analysis/report.py): a synthetic walk with cycles, and a real walk that falls."""

import json
import re

import numpy as np
import pytest

from conftest import DURATION
from jaxwalk.analysis import gait as A
from jaxwalk.analysis import report
from test_analysis import PERIODS, synthetic_walk


def _strict(text):
  """report.json must be strict JSON: no NaN or Infinity."""
  def bad(name):
    raise AssertionError(f"{name} in report JSON")
  return json.loads(text, parse_constant=bad)


def _links(page):
  return re.findall(r"""(?:src|href)=["']([^"']+)["']""", page.read_text())


def test_report_of_a_synthetic_walk(coman, tmp_path):
  traj, kin, _ = synthetic_walk()
  res = A.analyze(traj, kin, A.settings_for(coman), A.scale_for(coman))
  metrics = {"distance": 6.0, "time_walked": float(traj["time"][-1]), "average_speed": 0.5,
             "cost_of_transport": 6.0, "fitness": 3.0, "stage": 3, "steps": 0, "fell": False}
  run = {"metrics": metrics, "trajectory": traj, "kin": kin, "analysis": res,
         "params": coman.space.gh10, "duration": 14.0}
  page = report.write_walk_report(coman, run, tmp_path, video=False, compare=[("again", coman, run)])
  data = _strict((tmp_path / "report.json").read_text())
  assert data["n_strides"] == 7 and data["n_cycles"] == 7
  assert data["stride_period"]["mean"] == pytest.approx(np.mean(PERIODS[4:]), abs=1e-6)
  assert data["event_percent"]["toe_off"]["mean"] == pytest.approx(60.0, abs=1e-6)
  # Human-scale speed: 0.5 m/s over sqrt(0.52) (thesis Table 5.2).
  assert data["human_scale"]["average_speed"] == pytest.approx(0.5 / np.sqrt(0.52), rel=1e-6)
  assert len(data["curves"]["angle/hip"]["mean"]) == 101
  assert set(data["match"]["angle"]) == {"hip", "knee", "ankle"}
  assert "Only 7 of 10 gait cycles" in page.read_text()
  for link in _links(page):
    assert (tmp_path / link).is_file(), link
  compare = tmp_path / "compare" / "index.html"
  assert len(_strict((tmp_path / "compare" / "comparison.json").read_text())) == 2
  for link in _links(compare):
    assert (compare.parent / link).is_file(), link


def test_report_of_a_walk_that_falls(coman, tmp_path):
  page = report.write_report(coman, coman.space.mid, tmp_path, duration=DURATION, video=False)
  data = _strict((tmp_path / "report.json").read_text())
  # A 3 s rollout ends within a second of the 2 s initiation: no complete stride after it.
  assert data["n_strides"] == 0 and data["n_cycles"] == 0
  assert data["stride_length"]["mean"] is None and data["match"]["angle"]["hip"]["rmse"] is None
  assert data["metrics"]["time_walked"] <= DURATION
  text = page.read_text()
  assert "Only 0 of 10 gait cycles" in text and "walk.mp4" not in text
  # Every actuated joint's log and both costs of transport, each saying what it counts.
  assert set(data["joints"]) == set(coman.actuators) and data["torques"] == "honest"
  # Less than a second after initiation + 0.5 s: no chatter ratio, and none as a JSON NaN.
  assert set(data["torque_chatter"]) == set(coman.actuators)
  assert all(v is None for v in data["torque_chatter"].values())
  assert not any("chatter" in line for line in report.summary_lines(data))
  assert "Joints and actuators" in text and "electrical cost of transport" in text
  assert "actuators.png" in _links(page)     # reference against delivered torque, per joint
  assert "metabolic" in data["energy"]["cost_of_transport_counts"]
  for link in _links(page):
    assert (tmp_path / link).is_file(), link
