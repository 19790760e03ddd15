"""`jaxwalk import-urdf`: URDF -> figures -> robot folder -> a model that loads (issue 9)."""

import json
import math
import pathlib

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

import urdf_cases as C
from jaxwalk import cli
from jaxwalk.sim.robot import load_robot

DATA = pathlib.Path(__file__).parent / "data" / "urdf"
RUNNER = CliRunner()


def _import(urdf, tmp_path, name="bot"):
  out = tmp_path / name
  result = RUNNER.invoke(cli.app, ["import-urdf", str(urdf), "--name", name, "--out", str(out)])
  assert result.exit_code == 0, result.output
  return out


def _mass(folder):
  m = mujoco.MjModel.from_xml_path(str(next(folder.glob("*.xml"))))
  return float(m.body_subtreemass[1])


@pytest.mark.parametrize("urdf, mass, trunk, arms", [
    (DATA / "nao" / "nao.urdf", 5.3054, False, True),
    (DATA / "atlas" / "atlas_v5_simple_shapes.urdf", 172.8304, True, False),
])
def test_real_urdfs_give_loadable_folders(tmp_path, urdf, mass, trunk, arms):
  folder = _import(urdf, tmp_path)
  assert _mass(folder) == pytest.approx(mass, rel=1e-4)
  robot = load_robot(folder)
  assert robot.has_trunk is trunk and robot.has_arms is arms
  assert set(robot.act_kinds) == {"torque"}
  if "atlas" in urdf.name:   # the URDF's effort limits become the joints' torque limits
    assert robot.torque_limit[robot.actuators.index("hip_L")] == pytest.approx(840.0)


@pytest.mark.parametrize("case", ["rotated", "backward", "mesh", "waist"])
def test_synthetic_urdfs_give_loadable_folders(tmp_path, case):
  """Rotated joint frames with negated axes, a root facing backward, mesh-only feet with a
  sole frame, legs under a waist joint: each imports into a model MuJoCo loads with the
  URDF's mass and jaxwalk's loader accepts."""
  if case == "rotated":
    bodies, hinges = C.biped()
    names = [h.name for h in hinges]
    path = C.write_urdf(tmp_path / "r.urdf", bodies, hinges, rotations=C.random_rotations(names, 3),
                        flips=names[::2])
  elif case == "backward":
    path = C.write_urdf(tmp_path / "b.urdf", *C.biped(), root_rotation=C.rpy_matrix((0, 0, math.pi)))
  elif case == "mesh":
    path = C.write_urdf(tmp_path / "m.urdf", *C.biped("mesh", frames=("sole",)))
  else:
    path = C.write_urdf(tmp_path / "w.urdf", *C.biped(root="torso", waist="yaw"))
  bodies, _ = C.biped()
  folder = _import(path, tmp_path)
  expected = sum(b.mass or 0.0 for b in bodies)
  assert _mass(folder) == pytest.approx(expected, rel=1e-6)
  robot = load_robot(folder)
  assert robot.has_trunk is (case != "waist")     # a waist yaw is no torso pitch
  fig = json.loads((folder / "figures.json").read_text())
  assert robot.cfg.leg_length == pytest.approx(fig["leg_summary"]["root_frame_height_above_sole_m"])


@pytest.mark.parametrize("args, message", [
    (["/no/such.urdf", "--name", "x"], "no such file"),
    (["__NOTXML__", "--name", "x"], "not XML"),
    (["__OK__", "--name", "bad name!"], "--name"),
])
def test_bad_input_is_one_line(tmp_path, args, message):
  notxml = tmp_path / "n.urdf"
  notxml.write_text("this is not xml")
  ok = C.write_urdf(tmp_path / "ok.urdf", *C.biped())
  args = [str(notxml) if a == "__NOTXML__" else str(ok) if a == "__OK__" else a for a in args]
  result = RUNNER.invoke(cli.app, ["import-urdf", *args, "--out", str(tmp_path / "out")])
  assert result.exit_code == 2
  lines = [l for l in result.output.strip().splitlines() if l]
  assert len(lines) == 1 and message in lines[0], result.output
