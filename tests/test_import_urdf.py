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
SHARED = pathlib.Path(__file__).resolve().parents[1].parent / "shared"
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


# ----------------------------------------------------------------------------------------
# Issue 17: a model MuJoCo loads, and is physical
# ----------------------------------------------------------------------------------------

def test_valid_inertia_meets_the_triangle_inequality():
  """Principal moments 1, 2, 4 (1 + 2 < 4 by 1): the two smaller are raised by half the
  excess each, plus the 1e-5 x 4 margin: 1.50002, 2.50002, 4 -- and nothing is lowered."""
  from jaxwalk.assembly.import_urdf import valid_inertia
  fixed, raised = valid_inertia(np.diag([1.0, 2.0, 4.0]))
  w = np.linalg.eigvalsh(np.asarray(fixed))
  assert w == pytest.approx([1.50002, 2.50002, 4.0], rel=1e-9)
  assert [d for _, d in raised] == pytest.approx([0.50002, 0.50002], rel=1e-9)
  same, none = valid_inertia(np.diag([2.0, 3.0, 4.0]))      # already valid: untouched
  assert none == [] and np.allclose(same, np.diag([2.0, 3.0, 4.0]))


def test_draco_lumped_inertias_load():
  """Draco 3's link r_knee_fe_lp breaks the triangle inequality (moments 0.000309 +
  0.000356 < 0.001); the import raises the segment moments, says so, and MuJoCo loads it."""
  path = SHARED / "robot-urdf-extra" / "draco3" / "draco3.urdf"
  if not path.exists():
    pytest.skip(f"{path} absent")
  from jaxwalk.assembly.import_urdf import import_urdf
  import tempfile
  with tempfile.TemporaryDirectory() as d:
    folder, warnings = import_urdf(path, "draco", pathlib.Path(d) / "draco")
    fig = json.loads((folder / "figures.json").read_text())
    for seg in fig["segments_model_B_nominal_pose"].values():
      w = np.linalg.eigvalsh(np.asarray(seg["inertia_com_kgm2"]))
      assert w[0] + w[1] >= w[2]
    assert "r_knee_fe_lp" in " ".join(warnings)
    assert _mass(folder) == pytest.approx(fig["total_mass_kg"], rel=1e-5)


@pytest.mark.parametrize("scale, message", [(0.005, "total mass"), (0.05, "leg")])
def test_implausible_robots_are_refused(tmp_path, scale, message):
  """The stick biped (57 kg, legs 0.4 + 0.4 m hip to ankle) with masses x 0.005 (0.285 kg
  < 0.5 kg), and with lengths x 0.05 (a 0.04 m leg < 0.05 m, the mass kept)."""
  bodies, hinges = C.biped()
  if message == "total mass":
    bodies = [b._replace(mass=None if b.mass is None else b.mass * scale) for b in bodies]
    path = C.write_urdf(tmp_path / "light.urdf", bodies, hinges)
  else:
    path = C.write_urdf(tmp_path / "tiny.urdf", *C.scaled(bodies, hinges, scale))
  result = RUNNER.invoke(cli.app, ["import-urdf", str(path), "--name", "x", "--out", str(tmp_path / "o")])
  assert result.exit_code == 2
  lines = [l for l in result.output.strip().splitlines() if l]
  assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], result.output


def test_zero_length_segment_gets_a_shape(tmp_path):
  """A capsule from a point to itself is refused by MuJoCo; the generator writes a sphere."""
  from jaxwalk.assembly.mjcf import _capsule
  xml = _capsule("x", [0.1, 0, 0], [0.1, 0, 0], 0.02, "1 1 1 1")
  assert 'type="sphere"' in xml and 'pos="0.1 0 0"' in xml
  m = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{xml}</worldbody></mujoco>")
  assert m.ngeom == 1
