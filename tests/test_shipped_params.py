"""The parameter files the project ships walk as their files say, replayed here on the CPU.

Every `robots/<robot>/params/*.json` that names its producing commands is a shipped result;
its stored metrics are the nominal replay of the run that made it, so a replay here must
give the same walk (within 2%: float32 rounding differs between batch sizes and devices),
under the torque variant the file records (config.TORQUES; "legacy" for the gaits found
before issue 20) and in the layout a user's replay gets (rollout's "auto"): for a legacy
file that is the reference layout, the step those gaits were found and replayed with
before issue 18 (the new layouts round differently, and over a minute float32 chaos moves
a walk: WALK-MAN's gait, replayed as one walk with the "single" layout, falls at 37.5 s;
BENCHMARKS.md, issue 18); a gait of the honest torques was checked by `jaxwalk ship` in
the layout it replays in.
"""

import json
from types import SimpleNamespace

import pytest

from conftest import SLOW
from jaxwalk.search import ship
from jaxwalk.sim import rollout as R
from jaxwalk.assembly.config import ROBOTS_DIR
from jaxwalk.sim.robot import load_robot

SHIPPED = sorted(p for p in ROBOTS_DIR.glob("*/params/*.json")
                 if "commands" in json.loads(p.read_text()))


def test_every_robot_with_params_ships_a_natural_gait():
  robots = {p.parents[1].name for p in SHIPPED}
  assert "coman" in robots
  for name in robots:
    assert (ROBOTS_DIR / name / "params" / "natural.json").exists(), name


# make test replays each robot's natural.json, the gait users get; the files kept beside them
# for comparison (natural-legacy.json) replay in make test-all (conftest.SLOW).
@pytest.mark.parametrize("path", [pytest.param(p, marks=[] if (SLOW or p.name == "natural.json")
                                               else pytest.mark.skip(reason="a kept comparison "
                                               "file: JAXWALK_SLOW_TESTS=1 (make test-all) replays it"))
                                  for p in SHIPPED], ids=lambda p: f"{p.parents[1].name}/{p.name}")
def test_shipped_gait_replays_within_two_percent(path):
  shipped = json.loads(path.read_text())
  for key in ("params", "metrics", "commands", "seed", "generations", "popsize", "device",
              "versions"):
    assert key in shipped, f"{path.name} lacks {key}"
  robot = load_robot(path.parents[1].name, torques=shipped.get("torques"))
  assert shipped["robot"] == robot.name
  x = [shipped["params"][n] for n in robot.space.names]
  target = shipped["target_speed"]
  out = R.rollout(robot, x, target_speed=target, duration=shipped["duration"])
  stored = shipped["metrics"]
  assert bool(out["fell"]) == bool(stored["fell"])
  for key in ("time_walked", "distance", "average_speed", "cost_of_transport", "fitness"):
    assert out[key] == pytest.approx(stored[key], rel=0.02), key
  if not stored["fell"]:
    assert out["time_walked"] == pytest.approx(shipped["duration"])
  if target is not None and stored["stage"] == 4:
    assert abs(out["average_speed"] - target) < robot.cfg.v_margin
  if not robot.torques.legacy_replay:   # issue 20: its torques are its actuators'
    ship.check_actuators(out, robot)


def test_ship_refuses_a_walk_on_a_hardware_stop():
  # The numbers of walkman-natural-c's instance 3 (2026-12-18): its ankles on their stop 39% of
  # the walk, 28.7% of the right ankle's torque impulse from the stop.
  honest = SimpleNamespace(torques=SimpleNamespace(legacy_replay=False))
  joint = {"off_actuator_share": 0.0, "stop_share": 0.0, "peak_stop_torque": 0.0}
  replay = {"joints": {"hip_R": dict(joint), "ankle_R": dict(joint, off_actuator_share=0.2874,
                                                                stop_share=0.3943, peak_stop_torque=141.1)}}
  with pytest.raises(ship.ShipRefused, match="ankle_R takes 28.7%.*141.1 Nm"):
    ship.check_actuators(replay, honest)
  replay["joints"]["ankle_R"]["off_actuator_share"] = 0.0099    # a touch of the stop ships
  ship.check_actuators(replay, honest)
  replay["joints"]["ankle_R"]["off_actuator_share"] = 0.5       # the legacy physics is exempt
  ship.check_actuators(replay, SimpleNamespace(torques=SimpleNamespace(legacy_replay=True)))


def test_ship_refuses_a_walk_that_does_not_stride():
  # walkman-natural-e's instance 1 replayed for its search's 15 s (2026-12-18): the right foot
  # struck twice, then slid along the ground; no stride to analyse.  Its instance 3: 8 and 9.
  import numpy as np
  def analysis(left, right, strides):
    return {"heel_strikes": {"L": np.arange(left, dtype=float), "R": np.arange(right, dtype=float)},
            "strides": np.zeros((strides, 2))}
  with pytest.raises(ship.ShipRefused, match="heel strikes L 10, R 2, 0 strides"):
    ship.check_strides(analysis(10, 2, 0))
  ship.check_strides(analysis(9, 8, 4))
  with pytest.raises(ship.ShipRefused, match="L 2, R 9"):       # either foot
    ship.check_strides(analysis(2, 9, 3))
  with pytest.raises(ship.ShipRefused, match="0 strides"):      # strikes, but none analysed
    ship.check_strides(analysis(3, 3, 0))
