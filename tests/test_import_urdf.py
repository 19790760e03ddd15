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
  # L_R is the height of the frame the legs branch from: the root (pelvis), or, with the
  # torso as root, the pelvis below the waist, whose frame sits at the waist point like the
  # root's: hips 0.05 below the pelvis frame (0.15 below the waist point), 0.8 m of leg, sole
  # 0.08 below the ankle.
  assert fig["hip"]["legs_branch_link"] == "pelvis"
  assert robot.cfg.leg_length == pytest.approx((0.15 if case == "waist" else 0.05) + 0.8 + 0.08)
  assert robot.cfg.leg_length == pytest.approx(fig["hip"]["legs_branch_link_height_above_sole_m"])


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


# ----------------------------------------------------------------------------------------
# Issue 17: the ways a real description differs from NAO's, on the stick biped
# ----------------------------------------------------------------------------------------

ARM_PARTS = ("shoulder", "upper_arm", "forearm", "hand", "elbow", "wrist")


def _without(bodies, hinges, drop):
  """The biped without the bodies named in `drop` and the joints leading to them."""
  return [b for b in bodies if b.name not in drop], [h for h in hinges if h.child not in drop]


def _quirk(case):
  """(bodies, hinges, what the figures must show) of one variant of the stick biped."""
  bodies, hinges = C.biped()
  by = {h.name: h for h in hinges}
  if case == "no_arms":
    drop = {b.name for b in bodies if b.name.startswith(ARM_PARTS)}
    return (*_without(bodies, hinges, drop), dict(arms=False, warn="no arms"))
  if case == "one_arm":
    drop = {b.name for b in bodies if b.name.startswith(ARM_PARTS) and b.name.endswith("_R")}
    return (*_without(bodies, hinges, drop), dict(arms=False, warn="only one arm"))
  if case == "no_wrist":
    return (*_without(bodies, hinges, {"hand_L", "hand_R"}), dict(arms=True))
  if case == "no_elbow":     # shoulders only: the elbow is locked, the arms lumped
    return (*_without(bodies, hinges, {f"{p}_{s}" for p in ("forearm", "hand") for s in "LR"}),
            dict(arms=False, warn="no elbow"))
  if case == "ankle_roll_first":   # shank -> roll -> pitch -> foot, as on Fourier N1
    for s in "LR":
      p, r = by[f"ankle_pitch_{s}"], by[f"ankle_roll_{s}"]
      by[p.name] = p._replace(axis=r.axis, lower=r.lower, upper=r.upper, name=f"ankle_roll_{s}")
      by[r.name] = r._replace(axis=p.axis, lower=p.lower, upper=p.upper, name=f"ankle_pitch_{s}")
    return bodies, list(by.values()), dict(arms=True)
  if case == "hip_pitch_first":    # pelvis -> pitch -> roll -> yaw -> thigh
    for s in "LR":
      y, r, p = by[f"hip_yaw_{s}"], by[f"hip_roll_{s}"], by[f"hip_pitch_{s}"]
      by[y.name] = y._replace(axis=p.axis, lower=p.lower, upper=p.upper, name=f"hip_pitch_{s}")
      by[p.name] = p._replace(axis=y.axis, lower=y.lower, upper=y.upper, name=f"hip_yaw_{s}")
    return bodies, list(by.values()), dict(arms=True)
  if case == "toe":   # a passive toe pitch 0.12 ahead of and 0.06 below the ankle, whose
    for s in "LR":    # pad reaches 0.005 below the sole box: the leg's chain runs through it
      y = C.SIDE_SIGN[s]
      pad = (C.Shape("box", (0.06, 0.1, 0.02), (0.03, 0.0, -0.015)),)
      bodies.append(C.Body(f"toe_{s}", 0.1, (0.03, 0.0, -0.01), (1e-5, 1e-5, 1e-5), pad))
      hinges.append(C.Hinge(f"toe_{s}", "revolute", f"foot_{s}", f"toe_{s}",
                            (0.12, 0.1 * y, -0.91)))
    return bodies, hinges, dict(arms=True, warn="locked in the foot")
  if case == "extra_knee":   # a second, unmarked knee joint 0.1 below the first (Draco 3)
    for s in "LR":
      y = C.SIDE_SIGN[s]
      k = by[f"knee_{s}"]
      bodies.append(C.Body(f"knee_link_{s}", 0.2, (0.0, 0.0, -0.05), (1e-4, 1e-4, 1e-4)))
      by[k.name] = k._replace(child=f"knee_link_{s}")
      by[f"knee2_{s}"] = C.Hinge(f"knee2_{s}", "revolute", f"knee_link_{s}", f"shank_{s}",
                                 (0.0, 0.1 * y, -0.55), (0.0, 1.0, 0.0), 0.0, 1.0)
    return bodies, list(by.values()), dict(arms=True, warn="locked 'knee2_")
  if case == "continuous_and_floating":   # continuous knees, an IMU on a floating joint
    for s in "LR":
      by[f"knee_{s}"] = by[f"knee_{s}"]._replace(kind="continuous")
    bodies.append(C.Body("imu", 0.05, (0.0, 0.0, 0.0), (1e-6, 1e-6, 1e-6)))
    by["imu"] = C.Hinge("imu", "floating", "torso", "imu", (0.0, 0.0, 0.3))
    return bodies, list(by.values()), dict(arms=True)
  raise ValueError(case)


@pytest.mark.parametrize("case", ["no_arms", "one_arm", "no_wrist", "no_elbow",
                                  "ankle_roll_first", "hip_pitch_first", "toe", "extra_knee",
                                  "continuous_and_floating"])
def test_quirks_import_into_models_that_load(tmp_path, case):
  """Each imports (exit 0) into a folder MuJoCo loads, with the URDF's whole mass, legs of
  hip_pitch/knee/ankle_pitch whatever the joint order, arms simulated only where both arms
  have shoulder and elbow, the shapes drawn joined, and a warning saying what was assumed."""
  import visual_check
  bodies, hinges, want = _quirk(case)
  path = C.write_urdf(tmp_path / f"{case}.urdf", bodies, hinges)
  result = RUNNER.invoke(cli.app, ["import-urdf", str(path), "--name", "bot", "--out",
                                   str(tmp_path / "bot")])
  assert result.exit_code == 0, result.output
  folder = tmp_path / "bot"
  assert _mass(folder) == pytest.approx(sum(b.mass or 0.0 for b in bodies), rel=1e-6)
  fig = json.loads((folder / "figures.json").read_text())
  for role, name in (("hip_pitch", "hip_pitch_L"), ("knee_pitch", "knee_L"),
                     ("ankle_pitch", "ankle_pitch_L")):
    assert fig["joints"][role]["L"]["source_name"] == name
  assert ("arms = true" in (folder / "robot.toml").read_text()) is want["arms"]
  if "warn" in want:
    assert want["warn"] in result.output, result.output
  assert visual_check.disjoint(mujoco.MjModel.from_xml_path(str(folder / "bot.xml"))) == []
