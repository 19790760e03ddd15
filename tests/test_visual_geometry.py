"""Item 7 of issue 17: the MJCF generator draws every segment joined to the next.

For each bundled robot, every body's visual shapes and its parent's reach the joint between
them (the pelvis drawn between the hips, the trunk from the hip midpoint or the waist up to
the shoulders' bar, the foot plate joined to the shank's end by an ankle post).
"""

import pathlib

import mujoco
import pytest

import visual_check

ROBOTS = pathlib.Path(__file__).resolve().parents[1] / "robots"


@pytest.mark.parametrize("robot", ["nao", "coman", "walkman", "atlas"])
def test_bundled_robots_are_drawn_joined(robot):
  model = mujoco.MjModel.from_xml_path(str(ROBOTS / robot / f"{robot}.xml"))
  assert visual_check.disjoint(model) == []


def test_the_check_sees_a_gap():
  """A foot box hung 5 cm below the ankle, which nothing reaches, is reported."""
  xml = """<mujoco><worldbody><body name="a"><freejoint/>
    <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02"/>
    <body name="b" pos="0 0 -0.3"><joint type="hinge" axis="0 1 0"/>
      <geom type="box" size="0.1 0.05 0.01" pos="0 0 -0.05"/></body></body></worldbody></mujoco>"""
  gaps = visual_check.visual_gaps(mujoco.MjModel.from_xml_string(xml))
  # parent capsule ends at the joint: inside by its radius; own box top is 0.05 - 0.01 below
  assert gaps["b"][0] == pytest.approx(-0.02) and gaps["b"][1] == pytest.approx(0.04)
  assert len(visual_check.disjoint(mujoco.MjModel.from_xml_string(xml))) == 1
