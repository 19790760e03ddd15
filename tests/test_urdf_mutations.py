"""Issue 17, item 1: `jaxwalk import-urdf` never ends in a traceback.

Every URDF of ../shared/robot-urdf*/ (real humanoids, as people have them) is imported as it
is and after each of six mutations (arms dropped, a wrist dropped, the two joints above a
foot swapped, a mass zeroed, an inertial removed, a joint frame rotated).  Each import exits
0 (a folder MuJoCo loads) or 2 with one line `error: ...`, never with a traceback and never
through the CLI's last-resort catch ("please report").  The importer runs in-process through
typer's CliRunner, so the whole test takes seconds, not a subprocess per case.
"""

import copy
import math
import pathlib
import re
import xml.etree.ElementTree as ET

import mujoco
import pytest
from typer.testing import CliRunner

from jaxwalk import cli
from jaxwalk.assembly import urdf as U

SHARED = pathlib.Path(__file__).resolve().parents[1].parent / "shared"
URDFS = sorted(SHARED.glob("robot-urdf*/*/*.urdf"))
RUNNER = CliRunner()
ARM = re.compile(r"shoulder|elbow|wrist|hand|arm|sho_|_sh[pxyrz]?$", re.I)

pytestmark = pytest.mark.skipif(not URDFS, reason=f"no URDFs under {SHARED}")


def _run(path, out):
  """(exit code, output) of `jaxwalk import-urdf path`; an uncaught exception fails."""
  result = RUNNER.invoke(cli.app, ["import-urdf", str(path), "--name", "bot", "--out", str(out)])
  if result.exception is not None and not isinstance(result.exception, SystemExit):
    raise AssertionError(f"{path}: uncaught {result.exception!r}\n{result.output}")
  return result.exit_code, result.output


def _assert_clean(path, code, output, out):
  assert code in (0, 2), f"{path}: exit {code}\n{output}"
  assert "Traceback" not in output and "please report" not in output, output
  if code == 2:
    errors = [l for l in output.splitlines() if l.startswith("error:")]
    assert len(errors) == 1, output
    assert not (out / "robot.toml").exists()      # nothing half written
  else:
    assert mujoco.MjModel.from_xml_path(str(out / "bot.xml")).nbody >= 8


def _legs(path):
  """The reader's legs of the unmutated file at its zero pose, or None where it has none."""
  try:
    urdf, _ = U.parse_urdf(path)
    return urdf, U.find_legs(urdf, U.forward_kinematics(urdf, U.joint_angles(urdf, {})))
  except U.UrdfError:
    return None, None


def _joints(root):
  return {j.get("name"): j for j in root.findall("joint")}


def _drop_subtree(root, joint_el):
  """Removes a joint and every link and joint below its child."""
  children = {}
  for j in root.findall("joint"):
    children.setdefault(j.find("parent").get("link"), []).append(j)
  links = {l.get("name"): l for l in root.findall("link")}
  stack = [joint_el]
  while stack:
    j = stack.pop()
    if j in list(root):
      root.remove(j)
    child = j.find("child").get("link")
    if child in links and links[child] in list(root):
      root.remove(links[child])
    stack += children.get(child, [])


def _mutations(path):
  """name -> mutated XML root (those that apply to this file)."""
  base = ET.parse(path).getroot()
  urdf, legs = _legs(path)
  out = {}

  arms = copy.deepcopy(base)
  tops = [j for j in arms.findall("joint") if ARM.search(j.get("name", ""))]
  for j in tops:
    _drop_subtree(arms, j)
  if tops:
    out["drop_arms"] = arms

  wrist = copy.deepcopy(base)
  w = [j for j in wrist.findall("joint") if "wrist" in j.get("name", "").lower()]
  if w:
    _drop_subtree(wrist, w[0])
    out["drop_wrist"] = wrist
  if legs is None:
    return out

  leg = legs["L"]
  path_to_foot = [j for j in U.path_from_root(urdf, leg.foot_links[-1])
                  if urdf.joints[j].kind in ("revolute", "continuous")]
  swap = copy.deepcopy(base)
  a, b = (_joints(swap)[n] for n in path_to_foot[-2:])
  for tag in ("axis", "limit"):               # the two joints above the foot change places
    ea, eb = a.find(tag), b.find(tag)
    if ea is not None and eb is not None:
      a.remove(ea); b.remove(eb); a.append(eb); b.append(ea)
  out["reorder_ankle"] = swap

  heavy = max(leg.foot_links, key=lambda n: U._mass(urdf.links[n]))
  zero = copy.deepcopy(base)
  for link in zero.findall("link"):
    if link.get("name") == heavy and link.find("inertial/mass") is not None:
      link.find("inertial/mass").set("value", "0")
  out["zero_foot_mass"] = zero

  thigh = urdf.joints[leg.hip].child
  bare = copy.deepcopy(base)
  for link in bare.findall("link"):
    if link.get("name") == thigh and link.find("inertial") is not None:
      link.remove(link.find("inertial"))
  out["remove_thigh_inertial"] = bare

  rot = copy.deepcopy(base)
  knee = _joints(rot)[leg.knee]
  origin = knee.find("origin")
  if origin is None:
    origin = ET.SubElement(knee, "origin")
  r, p, y = (float(v) for v in (origin.get("rpy") or "0 0 0").split())
  origin.set("rpy", f"{r + 0.3} {p + 0.2} {y + math.pi / 2}")
  out["rotate_knee_frame"] = rot
  return out


@pytest.mark.parametrize("path", URDFS, ids=lambda p: p.parent.name)
def test_urdf_imports_or_refuses_in_one_line(tmp_path, path):
  code, output = _run(path, tmp_path / "plain")
  _assert_clean(path, code, output, tmp_path / "plain")
  mutations = _mutations(path)
  assert {"reorder_ankle", "zero_foot_mass"} <= set(mutations) or code == 2
  for name, root in mutations.items():
    mutated = tmp_path / f"{name}.urdf"
    ET.ElementTree(root).write(mutated)
    code, output = _run(mutated, tmp_path / name)
    _assert_clean(f"{path.parent.name} {name}", code, output, tmp_path / name)
