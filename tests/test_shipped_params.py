"""The parameter files the project ships walk as their files say, replayed here on the CPU."""

import json

import pytest

from jaxwalk import rollout as R
from jaxwalk.config import ROBOTS_DIR

PARAMS = ROBOTS_DIR / "coman" / "params"


def _load(name):
  return json.loads((PARAMS / name).read_text())


@pytest.mark.parametrize("name, target", [("natural.json", None), ("v0.8.json", 0.8)])
def test_shipped_gait_replays_within_two_percent(coman, name, target):
  shipped = _load(name)
  for key in ("params", "metrics", "commands", "seed", "generations", "device", "versions"):
    assert key in shipped, f"{name} lacks {key}"
  assert shipped["target_speed"] == target
  x = [shipped["params"][n] for n in coman.space.names]
  out = R.rollout(coman, x, target_speed=target, duration=shipped["duration"])
  stored = shipped["metrics"]
  assert not out["fell"] and out["time_walked"] == pytest.approx(60.0)
  assert out["distance"] >= 15.0
  for key in ("distance", "average_speed", "cost_of_transport", "fitness"):
    assert out[key] == pytest.approx(stored[key], rel=0.02), key
  if target is not None:
    assert abs(out["average_speed"] - target) < 0.05
