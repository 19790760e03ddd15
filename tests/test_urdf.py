"""The URDF reader (jaxwalk/assembly/urdf.py, thesis Appendix A).

NAO and Atlas against the figures of ../shared/robot-data (copied into tests/data/urdf),
synthetic robots against figures computed by hand, and bad input against UrdfError.
"""

import json
import math
import pathlib

import numpy as np
import pytest

from jaxwalk.assembly.urdf import UrdfError, figures_from_urdf
import urdf_cases as C

DATA = pathlib.Path(__file__).parent / "data" / "urdf"
# robot-data prints 6 significant digits.
REL, ABS = 6e-6, 1e-9


def _expected(robot):
  """robot-data's figures for one robot (tests/data/urdf/expected_<robot>.json)."""
  return json.loads((DATA / f"expected_{robot}.json").read_text())


def _pi_pose(pose):
  """robot-data prints pi/2 as 1.5708; its figures were computed with pi/2 itself."""
  return {k: math.copysign(math.pi / 2, v) if abs(abs(v) - 1.5708) < 1e-9 else v
          for k, v in pose.items()}


def _mismatches(ours, ref, path=""):
  """Every place where `ours` differs from `ref` beyond robot-data's rounding."""
  if isinstance(ref, dict):
    if not isinstance(ours, dict):
      return [f"{path}: {ours!r} is not a dict"]
    out = []
    for k, v in ref.items():
      out += [f"{path}/{k}: missing"] if k not in ours else _mismatches(ours[k], v, f"{path}/{k}")
    return out
  if isinstance(ref, list):
    if not isinstance(ours, list) or len(ours) != len(ref):
      return [f"{path}: {ours!r} != {ref!r}"]
    return [m for i, (a, b) in enumerate(zip(ours, ref)) for m in _mismatches(a, b, f"{path}[{i}]")]
  if isinstance(ref, float) or (isinstance(ref, int) and not isinstance(ref, bool)):
    ok = isinstance(ours, (int, float)) and ours == pytest.approx(ref, rel=REL, abs=ABS)
    return [] if ok else [f"{path}: {ours!r} != {ref!r}"]
  return [] if ours == ref else [f"{path}: {ours!r} != {ref!r}"]


def _assert_matches(ours, ref, what):
  """Fails with the first mismatches listed."""
  bad = _mismatches(ours, ref, what)
  assert not bad, f"{len(bad)} mismatch(es):\n" + "\n".join(bad[:20])


def _without(d, keys):
  """A dict without some keys."""
  return {k: v for k, v in d.items() if k not in keys}


FOOT_EXTENT = ("heel_from_ankle_x_m", "toe_from_ankle_x_m", "foot_width_m", "foot_length_m")


# ----------------------------------------------------------------------------------------
# NAO
# ----------------------------------------------------------------------------------------

def test_nao_reproduces_robot_data():
  """Every segment, joint and leg figure of NAO V5, from its URDF alone.

  The exception is the foot's footprint: robot-data takes heel -0.06, toe +0.10 and width
  0.06 m from the foot box of the older V3.2 URDF, because V5 describes the foot only by a
  mesh.  From V5 alone the reader's documented fallback uses what the file has near the
  sole: the four FSR pads (1 cm boxes) and the front bumper frames, giving heel -0.03525
  (rear FSR at -0.03025 minus half a pad), toe +0.0876 (bumpers) and width 0.063 (outer pad
  edges at y +0.0349 and -0.0281 on the left foot), with a warning.
  """
  exp = _expected("nao")
  fig, warnings = figures_from_urdf(DATA / exp["urdf"],
                                    nominal_pose=_pi_pose(exp["nominal_pose_rad"]))
  for key in ("total_mass_kg", "joints", "sole_z_in_root_frame_m", "arm_lengths_nominal_pose",
              "whole_body_com", "other_movable_joints_locked_at_nominal_pose",
              "segments_model_A_nominal_pose", "segments_model_B_nominal_pose"):
    _assert_matches(fig[key], exp[key], key)
  _assert_matches(fig["hip"]["hip_pitch_joint_in_root_frame_m"],
                  exp["hip_pitch_joint_in_root_frame_m"], "hip")
  _assert_matches(fig["hip"]["leg_line_spacing_y_m"], exp["leg_line_spacing_y_m"], "spacing")
  _assert_matches(fig["standing_height_m"]["value"], exp["standing_height_m"], "height")
  _assert_matches(_without(fig["leg_summary"], FOOT_EXTENT),
                  _without(exp["leg_summary"], FOOT_EXTENT), "leg_summary")
  for s in ("L", "R"):
    _assert_matches(_without(fig["leg_geometry_per_side"][s], FOOT_EXTENT),
                    _without(exp["leg_geometry_per_side"][s], FOOT_EXTENT), f"leg_{s}")
    g = fig["leg_geometry_per_side"][s]
    assert g["sole_z_from_frame_m"] == pytest.approx(-0.33301)       # l_sole / r_sole
    assert g["sole_z_from_collision_geometry_m"] == pytest.approx(-0.33551)   # FSR pads
    assert g["heel_from_ankle_x_m"] == pytest.approx(-0.03525)
    assert g["toe_from_ankle_x_m"] == pytest.approx(0.0876)
    assert g["foot_width_m"] == pytest.approx(0.063)
  assert exp["leg_summary"]["foot_length_m"] == 0.16             # what V3.2's box gives
  assert any("foot L" in w and "mesh" in w and "'l_sole'" in w for w in warnings)
  assert any("mimic" in w for w in warnings)
  assert any("<gazebo>" in w and "<transmission>" in w for w in warnings)
  assert json.loads(json.dumps(fig)) == fig


def test_nao_arms_down_finds_robot_data_nominal_pose():
  """The arms-down heuristic turns ShoulderPitch to pi/2 and ElbowYaw to -+pi/2, as robot-data."""
  exp = _expected("nao")
  fig, _ = figures_from_urdf(DATA / exp["urdf"], nominal_pose="arms_down")
  assert fig["nominal_pose"]["joint_values_rad"] == pytest.approx(_pi_pose(exp["nominal_pose_rad"]))
  _assert_matches(fig["segments_model_B_nominal_pose"], exp["segments_model_B_nominal_pose"], "B")


def test_nao_zero_pose_warns_that_the_arms_do_not_hang():
  """At the zero pose NAO's arms point forward: figures still come, with a warning."""
  fig, warnings = figures_from_urdf(DATA / "nao" / "nao.urdf")
  assert any("does not hang down" in w for w in warnings)
  assert fig["joints"]["hip_pitch"]["L"]["source_name"] == "LHipPitch"


# ----------------------------------------------------------------------------------------
# Atlas
# ----------------------------------------------------------------------------------------

def _atlas_with_head(tmp_path):
  """The Atlas URDF with the head and imu links robot-data's Atlas has added back."""
  extra = _expected("atlas")["links_outside_this_urdf"]
  lines = []
  for link in extra["links"]:
    i = link["inertia_ixx_ixy_ixz_iyy_iyz_izz"]
    lines.append(
        f'<link name="{link["link"]}"><inertial><mass value="{link["mass_kg"]!r}"/>'
        f'<origin xyz="{" ".join(map(repr, link["com_xyz_m"]))}" '
        f'rpy="{" ".join(map(repr, link["com_rpy_rad"]))}"/>'
        f'<inertia ixx="{i[0]!r}" ixy="{i[1]!r}" ixz="{i[2]!r}" iyy="{i[3]!r}" iyz="{i[4]!r}" '
        f'izz="{i[5]!r}"/></inertial></link>')
  for j in extra["joints"]:
    axis = f'<axis xyz="{" ".join(map(repr, j["axis"]))}"/>' if "axis" in j else ""
    lines.append(
        f'<joint name="{j["joint"]}" type="{j["type"]}"><parent link="{j["parent"]}"/>'
        f'<child link="{j["child"]}"/><origin xyz="{" ".join(map(repr, j["xyz_m"]))}" '
        f'rpy="{" ".join(map(repr, j["rpy_rad"]))}"/>{axis}</joint>')
  text = (DATA / "atlas" / "atlas_v5_simple_shapes.urdf").read_text()
  cut = text.rindex("</robot>")
  path = tmp_path / "atlas_with_head.urdf"
  path.write_text(text[:cut] + "\n".join(lines) + "\n" + text[cut:])
  return path


def _joints_sign_where_ranged(joints):
  """robot-data gives Atlas' shoulder roll a sign though its range is null; the reader null."""
  out = json.loads(json.dumps(joints))
  for role in out.values():
    for entry in ([] if role is None else role.values() if "L" in role else [role]):
      if entry["range_about_world_plus_y_rad"] is None:
        entry.pop("sign_source_vs_world_plus_y")
  return out


def test_atlas_urdf_alone_legs_arms_and_trunk():
  """Atlas v5 from atlas_v5_simple_shapes.urdf alone.

  Legs, feet, arms and every joint match robot-data exactly; robot-data's trunk also holds
  the MultiSense head and imu_link of other files, so the trunk of model A is compared with
  robot-data's variant for this URDF alone.  The joint neck_ry, whose child `head` is defined
  in the head's file, is skipped with a warning.
  """
  exp = _expected("atlas")
  fig, warnings = figures_from_urdf(DATA / exp["urdf"],
                                    nominal_pose=_pi_pose(exp["nominal_pose_rad"]))
  assert any("'neck_ry'" in w and "'head'" in w for w in warnings)
  for model in ("segments_model_A_nominal_pose", "segments_model_B_nominal_pose"):
    limbs = {k: v for k, v in exp[model].items() if k[:-2] in (
        "thigh", "shank", "foot", "upper_arm", "forearm_hand")}
    _assert_matches(fig[model], limbs, model)
  _assert_matches(fig["joints"], _joints_sign_where_ranged(exp["joints"]), "joints")
  assert fig["joints"]["shoulder_pitch"]["L"]["sign_source_vs_world_plus_y"] is None
  _assert_matches(fig["leg_summary"], exp["leg_summary"], "leg_summary")
  _assert_matches(fig["leg_geometry_per_side"], exp["leg_geometry_per_side"], "legs")
  _assert_matches(fig["hip"]["hip_pitch_joint_in_root_frame_m"],
                  exp["hip_pitch_joint_in_root_frame_m"], "hip")
  _assert_matches(fig["sole_z_in_root_frame_m"], exp["sole_z_in_root_frame_m"], "sole")
  alone = exp["variant_urdf_alone"]
  assert fig["total_mass_kg"] == pytest.approx(alone["total_mass_kg"], abs=5e-3)
  _assert_matches(fig["segments_model_A_nominal_pose"]["trunk"],
                  alone["segments_model_A_nominal_pose"]["trunk"], "trunk")
  # The head (1.4776 kg) and the imu (0.1 kg) are what the trunk lacks.
  b = fig["segments_model_B_nominal_pose"]
  assert b["pelvis"]["mass_kg"] == pytest.approx(
      exp["segments_model_B_nominal_pose"]["pelvis"]["mass_kg"] - 0.1, abs=1e-4)
  assert b["upper_body_without_arms"]["mass_kg"] == pytest.approx(
      exp["segments_model_B_nominal_pose"]["upper_body_without_arms"]["mass_kg"] - 1.4776,
      abs=1e-4)


def test_atlas_with_head_and_imu_reproduces_robot_data(tmp_path):
  """With the head's and imu's inertial figures added back, every figure matches robot-data."""
  exp = _expected("atlas")
  fig, warnings = figures_from_urdf(_atlas_with_head(tmp_path),
                                    nominal_pose=_pi_pose(exp["nominal_pose_rad"]))
  for key in ("total_mass_kg", "sole_z_in_root_frame_m", "arm_lengths_nominal_pose",
              "whole_body_com", "other_movable_joints_locked_at_nominal_pose", "leg_summary",
              "leg_geometry_per_side", "segments_model_A_nominal_pose",
              "segments_model_B_nominal_pose"):
    _assert_matches(fig[key], exp[key], key)
  _assert_matches(fig["joints"], _joints_sign_where_ranged(exp["joints"]), "joints")
  _assert_matches(fig["standing_height_m"]["value"], exp["standing_height_m"], "height")
  assert not any("neck_ry" in w for w in warnings)
  # Atlas has no sagittal shoulder: the upper arm starts at the shoulder roll, as robot-data.
  assert fig["joints"]["shoulder_pitch"]["L"]["range_about_world_plus_y_rad"] is None
  assert any("no shoulder joint about y" in w for w in warnings)


def test_atlas_arms_down_finds_robot_data_nominal_pose():
  """arm_shx -+pi/2 hangs the T-pose arms down, arm_ely pi/2 turns the elbow axis into y."""
  exp = _expected("atlas")
  fig, _ = figures_from_urdf(DATA / exp["urdf"], nominal_pose="arms_down")
  assert fig["nominal_pose"]["joint_values_rad"] == pytest.approx(_pi_pose(exp["nominal_pose_rad"]))


# ----------------------------------------------------------------------------------------
# Synthetic robots, figures by hand
# ----------------------------------------------------------------------------------------

def _combine(parts):
  """Mass, COM and inertia about the COM of (mass, com, principal moments) point bodies."""
  m = sum(p[0] for p in parts)
  com = sum(p[0] * np.asarray(p[1], dtype=float) for p in parts) / m
  inertia = np.zeros((3, 3))
  for mass, c, moments in parts:
    d = np.asarray(c, dtype=float) - com
    inertia += np.diag(moments) + mass * (d @ d * np.eye(3) - np.outer(d, d))
  return m, com, inertia


def _biped_expected(mimic=False, foot_com_x=0.04):
  """The stick biped's segments (world positions with the pelvis frame at the origin)."""
  finger = {}
  for s, y in (("L", 0.2), ("R", -0.2)):
    # the finger turns by 2 x 0 + 0.5 rad about y: its COM 0.03 below the joint swings back
    finger[s] = (0.2, (-0.03 * math.sin(0.5), y, -0.04 - 0.03 * math.cos(0.5)), (1e-5,) * 3)
  arm = {s: [(2.0, (0.0, y, 0.38), (0.02, 0.021, 0.002)),
             (1.5, (0.0, y, 0.15), (0.01, 0.011, 0.001)),
             (0.5, (0.0, y, -0.02), (0.001, 0.0012, 0.0005))] + ([finger[s]] if mimic else [])
         for s, y in (("L", 0.2), ("R", -0.2))}
  pelvis = (10.0, (0.0, 0.0, 0.05), (0.1, 0.12, 0.08))
  torso = (20.0, (0.0, 0.0, 0.3), (0.5, 0.4, 0.3))
  head = (2.0, (0.0, 0.0, 0.68), (0.01, 0.012, 0.008))
  seg = {"trunk": _combine([pelvis, torso, head] + arm["L"] + arm["R"]),
         "pelvis": _combine([pelvis]), "upper_body_without_arms": _combine([torso, head]),
         "trunk_without_arms": _combine([pelvis, torso, head])}
  for s, y in (("L", 0.1), ("R", -0.1)):
    seg[f"thigh_{s}"] = _combine([(4.0, (0.0, y, -0.25), (0.05, 0.06, 0.01))])
    seg[f"shank_{s}"] = _combine([(3.0, (0.01, y, -0.63), (0.04, 0.045, 0.005))])
    seg[f"foot_{s}"] = _combine([(0.5, (0.0, y, -0.85), (1e-4,) * 3),
                                 (1.0, (foot_com_x, y, -0.89), (0.002, 0.005, 0.006))])
    seg[f"upper_arm_{s}"] = _combine(arm[s][:1])
    seg[f"forearm_hand_{s}"] = _combine(arm[s][1:])
  origin = {"trunk": (0, 0, -0.05), "pelvis": (0, 0, -0.05), "upper_body_without_arms": (0, 0, 0.1),
            "trunk_without_arms": (0, 0, -0.05)}
  for s, y in (("L", 1.0), ("R", -1.0)):
    origin.update({f"thigh_{s}": (0, 0.1 * y, -0.05), f"shank_{s}": (0, 0.1 * y, -0.45),
                   f"foot_{s}": (0, 0.1 * y, -0.85), f"upper_arm_{s}": (0, 0.2 * y, 0.5),
                   f"forearm_hand_{s}": (0, 0.2 * y, 0.25)})
  return seg, origin


def _check_biped(fig, *, shift=(0.0, 0.0, 0.0), foot=(-0.07, 0.17, 0.1, 0.08), mimic=False,
                 torso=True, names=None, foot_com_x=0.04):
  """Compares the figures with the hand-computed ones.

  shift: the root frame's origin in the pelvis-origin coordinates of _biped_expected.
  foot: heel x, toe x, width and ankle height expected.
  torso: whether model B splits the trunk at the waist pitch.
  names: the renaming applied to the URDF, if any.
  """
  n = (lambda x: x) if names is None else (lambda x: names.get(x, x))
  shift = np.asarray(shift)
  seg, origin = _biped_expected(mimic, foot_com_x)
  assert seg["trunk"][0] == pytest.approx(40.0 + (0.4 if mimic else 0.0))
  if not mimic:
    assert seg["trunk"][1][2] == pytest.approx(9.81 / 40.0)   # (0.5+6+1.36+1.95)/40
  a, b = fig["segments_model_A_nominal_pose"], fig["segments_model_B_nominal_pose"]
  want_b = ["pelvis", "upper_body_without_arms"] if torso else ["trunk_without_arms"]
  assert sorted(a) == sorted(["trunk"] + [f"{p}_{s}" for p in ("thigh", "shank", "foot")
                                          for s in "LR"])
  assert sorted(b) == sorted(want_b + [k for k in a if k != "trunk"] +
                             [f"{p}_{s}" for p in ("upper_arm", "forearm_hand") for s in "LR"])
  for block, key in [(a, k) for k in a] + [(b, k) for k in b]:
    mass, com, inertia = seg[key]
    e = block[key]
    assert e["mass_kg"] == pytest.approx(mass), key
    assert e["com_world_m"] == pytest.approx(com - shift, abs=1e-9), key
    assert e["com_m"] == pytest.approx(com - np.asarray(origin[key]), abs=1e-9), key
    assert np.asarray(e["inertia_com_kgm2"]) == pytest.approx(inertia, abs=1e-9), key
    assert e["Iyy_com_kgm2"] == pytest.approx(inertia[1, 1], abs=1e-9), key
  for s, y in (("L", 1.0), ("R", -1.0)):
    assert a[f"thigh_{s}"]["distal_joint"]["name"] == n(f"knee_{s}")
    assert a[f"thigh_{s}"]["distal_joint"]["position_m"] == pytest.approx([0.0, 0.0, -0.4])
    assert a[f"thigh_{s}"]["segment_length_sagittal_m"] == pytest.approx(0.4)
    assert a[f"shank_{s}"]["distal_joint"]["position_m"] == pytest.approx([0.0, 0.0, -0.4])
    assert a[f"foot_{s}"]["sole_point_m"] == pytest.approx([0.0, 0.0, -foot[3]])
    assert a[f"thigh_{s}"]["links"] == [n(f"thigh_{s}")]
    assert b[f"upper_arm_{s}"]["distal_joint"]["position_m"] == pytest.approx([0, 0, -0.25])
    assert b[f"upper_arm_{s}"]["segment_length_sagittal_m"] == pytest.approx(0.25)
    assert b[f"forearm_hand_{s}"]["wrist_joint"]["position_m"] == pytest.approx([0, 0, -0.22])
    assert b[f"forearm_hand_{s}"]["wrist_joint"]["name"] == n(f"wrist_{s}")
    trunk_b = b["upper_body_without_arms" if torso else "trunk_without_arms"]
    base = np.array([0, 0, 0.1]) if torso else np.array([0, 0, -0.05])
    assert trunk_b[f"shoulder_joint_{s}"]["position_m"] == pytest.approx(
        np.array([0, 0.2 * y, 0.5]) - base)
    g = fig["leg_geometry_per_side"][s]
    assert g["hip_pitch_joint_m"] == pytest.approx(np.array([0, 0.1 * y, -0.05]) - shift)
    assert g["heel_from_ankle_x_m"] == pytest.approx(foot[0])
    assert g["toe_from_ankle_x_m"] == pytest.approx(foot[1])
    assert g["foot_width_m"] == pytest.approx(foot[2])
    assert g["ankle_height_above_sole_m"] == pytest.approx(foot[3])
    j = fig["joints"]
    for role, name, rng in (("hip_pitch", "hip_pitch", [-2.0, 0.5]),
                            ("knee_pitch", "knee", [0.0, 2.2]),
                            ("ankle_pitch", "ankle_pitch", [-0.8, 0.6]),
                            ("shoulder_pitch", "shoulder_pitch", [-3.0, 1.0]),
                            ("elbow_pitch", "elbow", [-2.0, 0.0])):
      assert j[role][s]["source_name"] == n(f"{name}_{s}")
      assert j[role][s]["range_about_world_plus_y_rad"] == pytest.approx(rng)
  assert fig["total_mass_kg"] == pytest.approx(sum(seg[k][0] for k in a))
  assert fig["sole_z_in_root_frame_m"] == pytest.approx(-0.85 - foot[3] - shift[2])
  if torso:
    assert b["pelvis"]["distal_joint"]["name"] == n("waist")
    assert b["pelvis"]["distal_joint"]["position_m"] == pytest.approx([0.0, 0.0, 0.15])


def test_biped_plain(tmp_path):
  """The stick biped as written plainly: every figure as computed by hand."""
  fig, warnings = figures_from_urdf(C.write_urdf(tmp_path / "b.urdf", *C.biped()))
  _check_biped(fig)
  assert fig["joints"]["torso_pitch"]["source_name"] == "waist"
  assert fig["joints"]["torso_pitch"]["range_about_world_plus_y_rad"] == [-0.3, 0.6]
  assert fig["leg_summary"]["hip_pitch_axis_height_above_sole_m"] == pytest.approx(0.88)
  assert fig["leg_summary"]["root_frame_height_above_sole_m"] == pytest.approx(0.93)
  assert fig["other_movable_joints_locked_at_nominal_pose"] == sorted(
      ["neck"] + [f"{j}_{s}" for j in ("hip_yaw", "hip_roll", "ankle_roll", "shoulder_roll",
                                         "wrist") for s in "LR"])
  assert warnings == []          # a box foot, no meshes: nothing left open
  assert json.loads(json.dumps(fig)) == fig                  # plain JSON, no numpy types
  # links without <inertial> or with zero mass are massless: in no segment's list
  assert "hip_yaw_link_L" not in fig["segments_model_A_nominal_pose"]["trunk"]["links"]
  # the arms already hang: the heuristic leaves the pose alone
  again, _ = figures_from_urdf(tmp_path / "b.urdf", nominal_pose="arms_down")
  assert again["nominal_pose"]["joint_values_rad"] == {}


def test_biped_rotated_frames_and_negative_axes(tmp_path):
  """Every joint frame turned at random (rpy on every origin), half the axes negated."""
  bodies, hinges = C.biped()
  names = [h.name for h in hinges]
  rotations = C.random_rotations(names, seed=3)
  flips = names[::2]
  path = C.write_urdf(tmp_path / "r.urdf", bodies, hinges, rotations=rotations, flips=flips,
                      inertial_rpy=[b.name for b in bodies][::2])
  fig, _ = figures_from_urdf(path)
  _check_biped(fig)
  knee = fig["joints"]["knee_pitch"]
  assert knee["L"]["sign_source_vs_world_plus_y"] == (-1 if "knee_L" in flips else 1)
  assert knee["R"]["sign_source_vs_world_plus_y"] == (-1 if "knee_R" in flips else 1)
  assert knee["L"]["source_range_rad"] == ([-2.2, 0.0] if "knee_L" in flips else [0.0, 2.2])


@pytest.mark.parametrize("foot, foot_com_x", [("box", 0.04), ("mesh", 0.0)],
                         ids=["knees-and-feet", "knees-only"])
def test_biped_root_facing_backward(tmp_path, foot, foot_com_x):
  """A root frame turned by pi about z: detected, figures in the forward frame, a warning.

  The knees (flexing backward) tell, and the feet (reaching forward); with a mesh foot whose
  mass sits under the ankle, the knees alone.
  """
  yaw = C.rpy_matrix((0.0, 0.0, math.pi))
  path = C.write_urdf(tmp_path / "back.urdf", *C.biped(foot, frames=("sole",),
                                                         foot_com_x=foot_com_x),
                      root_rotation=yaw)
  fig, warnings = figures_from_urdf(path)
  extent = (-0.07, 0.17, 0.1, 0.08) if foot == "box" else (
      -0.25 * HUMAN_LENGTH, 0.75 * HUMAN_LENGTH, 0.055 / 0.152 * HUMAN_LENGTH, 0.08)
  _check_biped(fig, foot=extent, foot_com_x=foot_com_x)
  assert any("faces backward" in w for w in warnings)
  assert "turned 180 deg" in fig["hip"]["root_frame"]


def test_biped_numbered_joints(tmp_path):
  """Joints j1..j28 and links l1..l31 in an order that says nothing about sides or roles."""
  bodies, hinges = C.biped()
  order = np.random.default_rng(7).permutation(len(hinges))
  names = {h.name: f"j{k + 1}" for h, k in zip(hinges, order)}
  names.update({b.name: f"l{k + 1}" for k, b in enumerate(reversed(bodies))})
  fig, _ = figures_from_urdf(C.write_urdf(tmp_path / "n.urdf", *C.renamed(bodies, hinges, names)))
  _check_biped(fig, names=names)


def test_biped_mimic_joints_are_locked(tmp_path):
  """Mimic joints are locked at multiplier x leader + offset and never take a role.

  A finger (about y) follows the wrist, 2 x 0 + 0.5 rad; a second knee joint (about y)
  follows the knee, which would otherwise be taken for the ankle.
  """
  fig, warnings = figures_from_urdf(C.write_urdf(tmp_path / "m.urdf", *C.biped(mimic=True)))
  _check_biped(fig, mimic=True)
  assert any("mimic" in w and "finger_L" in w for w in warnings)
  assert {"finger_L", "knee2_L"} <= set(fig["other_movable_joints_locked_at_nominal_pose"])


def test_biped_legs_below_a_waist_yaw(tmp_path):
  """The root is the torso; the pelvis hangs off a waist yaw joint, the legs off the pelvis."""
  path = C.write_urdf(tmp_path / "w.urdf", *C.biped(root="torso", waist="yaw"))
  fig, _ = figures_from_urdf(path)
  _check_biped(fig, shift=(0.0, 0.0, 0.1), torso=False)
  assert fig["joints"]["torso_pitch"] is None        # the neck pitch is no torso joint
  assert "waist" in fig["other_movable_joints_locked_at_nominal_pose"]


def test_biped_torso_root_with_waist_pitch_to_the_pelvis(tmp_path):
  """The waist pitch joint points from the torso (root) to the pelvis: its range turns over.

  The joint turns the pelvis by q about +y relative to the torso, so the upper body turns by
  -q relative to the pelvis: source range [-0.3, 0.6] is [-0.6, 0.3] about +y, sign -1.
  """
  path = C.write_urdf(tmp_path / "wp.urdf", *C.biped(root="torso", waist="pitch"))
  fig, _ = figures_from_urdf(path)
  _check_biped(fig, shift=(0.0, 0.0, 0.1))
  t = fig["joints"]["torso_pitch"]
  assert t["range_about_world_plus_y_rad"] == pytest.approx([-0.6, 0.3])
  assert t["sign_source_vs_world_plus_y"] == -1


@pytest.mark.parametrize("foot, extent", [
    ("box", (-0.07, 0.17, 0.1, 0.08)),
    ("spheres", (-0.07, 0.17, 0.12, 0.08)),
    ("cylinders", (-0.07, 0.17, 0.1, 0.08)),
])
def test_biped_primitive_feet(tmp_path, foot, extent):
  """Footprints of boxes, spheres and cylinders within a quarter ankle height of the sole."""
  fig, _ = figures_from_urdf(C.write_urdf(tmp_path / f"{foot}.urdf", *C.biped(foot)))
  _check_biped(fig, foot=extent)
  assert fig["leg_summary"]["foot_length_m"] == pytest.approx(0.24)


# Human proportions (Winter) for a foot without geometry: the hip-to-ankle length is 0.8 m.
HUMAN_LENGTH = 0.152 / (0.530 - 0.039) * 0.8


HUMAN_FOOT = (-0.25 * HUMAN_LENGTH, 0.75 * HUMAN_LENGTH, 0.055 / 0.152 * HUMAN_LENGTH)
HUMAN_ANKLE = 0.039 / (0.530 - 0.039) * 0.8


@pytest.mark.parametrize("frames, extent", [
    # a sole frame 0.08 below the ankle, and a bumper frame in front, not under the ankle
    (("sole", "bumper"), HUMAN_FOOT + (0.08,)),
    # heel and toe frames on the sole as well: they give the length, not the width
    (("sole", "heel_toe"), (-0.06, 0.16, 0.055 / 0.152 * 0.22, 0.08)),
    # only the bumper, which is no sole frame: the ankle height is human too
    (("bumper",), HUMAN_FOOT + (HUMAN_ANKLE,)),
    # nothing at all
    ((), HUMAN_FOOT + (HUMAN_ANKLE,)),
], ids=["sole", "sole-heel-toe", "bumper-only", "bare"])
def test_biped_mesh_feet(tmp_path, frames, extent):
  """Mesh-only feet: sole frame, frames on the sole, else human proportions; a warning."""
  bodies, hinges = C.biped("mesh", frames=frames)
  fig, warnings = figures_from_urdf(C.write_urdf(tmp_path / "mesh.urdf", bodies, hinges))
  _check_biped(fig, foot=extent)
  assert any(w.startswith("foot L: 1 collision mesh") for w in warnings)
  g = fig["leg_geometry_per_side"]["L"]
  assert g["sole_z_from_frame_m"] == (pytest.approx(-0.93) if "sole" in frames else None)
  assert g["sole_z_from_collision_geometry_m"] is None


def test_biped_unknown_elements_and_xacro_leftovers(tmp_path):
  """<gazebo>, <transmission>, an unknown element, a xacro property and ${pi/2} angles."""
  bodies, hinges = C.biped()
  quarter = C.rpy_matrix((0.0, 0.0, math.pi / 2))
  extra = ('  <gazebo reference="pelvis"><plugin filename="${plugin_dir}/x.so"/></gazebo>\n'
           '  <transmission name="t"><joint name="knee_L"/></transmission>\n'
           '  <foo bar="1"/>\n  <xacro:property name="width" value="0.1"/>')
  path = C.write_urdf(tmp_path / "x.urdf", bodies, hinges, extra=extra, xacro=True,
                      rotations={"knee_L": quarter, "knee_R": quarter})
  assert "${pi/2}" in path.read_text()
  fig, warnings = figures_from_urdf(path)
  _check_biped(fig)
  text = "\n".join(warnings)
  for part in ("<gazebo>", "<transmission>", "<foo>", "xacro:property", "evaluated leftover"):
    assert part in text


def test_biped_under_a_world_dummy(tmp_path):
  """A massless `world` link holding the pelvis 1 m up by a fixed joint: the pelvis frame is
  the world frame, as if `world` were not there."""
  bodies, hinges = C.biped()
  up = np.array([0.0, 0.0, 1.0])
  hinges = [h._replace(position=tuple(np.asarray(h.position) + up)) for h in hinges]
  bodies = [C.Body("world", None)] + bodies
  hinges = [C.Hinge("world_joint", "fixed", "world", "pelvis", tuple(up))] + hinges
  fig, _ = figures_from_urdf(C.write_urdf(tmp_path / "w.urdf", bodies, hinges))
  _check_biped(fig)
  assert fig["hip"]["root_frame"] == "pelvis"


def test_biped_missing_child_link_is_skipped(tmp_path):
  """A joint to a link the file does not define: warned about and dropped."""
  extra = ('  <joint name="camera" type="revolute"><parent link="head"/><child link="camera"/>'
           '<axis xyz="0 1 0"/><limit lower="0" upper="1"/></joint>')
  fig, warnings = figures_from_urdf(C.write_urdf(tmp_path / "c.urdf", *C.biped(), extra=extra))
  _check_biped(fig)
  assert any("'camera'" in w and "not defined" in w for w in warnings)


def test_biped_nominal_pose_given(tmp_path):
  """Joint values given by the caller: the elbow bent by -pi/2 puts the hand forward."""
  path = C.write_urdf(tmp_path / "p.urdf", *C.biped())
  fig, _ = figures_from_urdf(path, nominal_pose={"elbow_L": -math.pi / 2})
  fh = fig["segments_model_B_nominal_pose"]["forearm_hand_L"]
  # forearm COM 0.1 and hand COM 0.27 from the elbow, now along +x
  assert fh["com_m"] == pytest.approx([(1.5 * 0.1 + 0.5 * 0.27) / 2.0, 0.0, 0.0], abs=1e-9)
  assert fig["nominal_pose"]["joint_values_rad"] == {"elbow_L": pytest.approx(-math.pi / 2)}


# ----------------------------------------------------------------------------------------
# Bad input
# ----------------------------------------------------------------------------------------

def _tiny(links, joints):
  """A URDF of bare links joined by fixed joints (name, parent, child)."""
  body = "".join(f'<link name="{n}"/>' for n in links)
  body += "".join(f'<joint name="{n}" type="fixed"><parent link="{p}"/><child link="{c}"/></joint>'
                  for n, p, c in joints)
  return f"<robot name='t'>{body}</robot>"


def _one_leg(tmp_path):
  """The biped without its right leg."""
  return C.write_urdf(tmp_path / "bad.urdf", *C.biped(legs=("L",)))


def _no_ankle_pitch(tmp_path):
  """The biped with its right ankle pitch turned into a roll."""
  bodies, hinges = C.biped()
  hinges = [h._replace(axis=(1.0, 0.0, 0.0)) if h.name == "ankle_pitch_R" else h for h in hinges]
  return C.write_urdf(tmp_path / "bad.urdf", bodies, hinges)


def _negative_mass(tmp_path):
  """The biped with a shank of -1 kg."""
  bodies, hinges = C.biped()
  bodies = [b._replace(mass=-1.0) if b.name == "shank_L" else b for b in bodies]
  return C.write_urdf(tmp_path / "bad.urdf", bodies, hinges)


def _bad_inertia(tmp_path):
  """The biped with a shank whose Iyy is negative."""
  bodies, hinges = C.biped()
  bodies = [b._replace(inertia=(0.04, -0.045, 0.005)) if b.name == "shank_L" else b for b in bodies]
  return C.write_urdf(tmp_path / "bad.urdf", bodies, hinges)


def _text(content):
  """A maker of a file holding `content`."""
  def write(tmp_path):
    """Writes the file."""
    path = tmp_path / "bad.urdf"
    path.write_text(content)
    return path
  return write


@pytest.mark.parametrize("make, message", [
    (lambda tmp: tmp / "nowhere.urdf", "no such file"),
    (_text("<robot><link name='a'></robot"), "not XML"),
    (_text("<robot><xacro:property name='a' value='1'/></robot>"), "run xacro"),
    (_text("<sdf version='1.6'><model/></sdf>"), "not a URDF"),
    (_text(_tiny(["a", "b", "c"], [("j1", "a", "b"), ("j2", "b", "c"), ("j3", "c", "b")])),
     "two parents"),
    (_text(_tiny(["r", "a", "b"], [("j1", "a", "b"), ("j2", "b", "a")])), "cycle"),
    (_text(_tiny(["a", "b"], [])), "2 root links"),
    (_text(_tiny(["a"], [("j1", "b", "a")])), "parent link 'b'"),
    (_one_leg, "found 1 leg"),
    (_no_ankle_pitch, "no ankle pitch"),
    (_negative_mass, "negative mass"),
    (_bad_inertia, "not positive semi-definite"),
], ids=["missing", "not-xml", "xacro-file", "not-urdf", "two-parents", "cycle", "two-roots",
        "no-parent", "one-leg", "no-ankle", "negative-mass", "bad-inertia"])
def test_bad_input(tmp_path, make, message):
  """Each bad file gives one line of UrdfError that names the problem."""
  with pytest.raises(UrdfError) as info:
    figures_from_urdf(make(tmp_path))
  text = str(info.value)
  assert message in text
  assert "\n" not in text


def test_bad_nominal_pose_and_xacro_expression(tmp_path):
  """A mistyped joint in nominal_pose; a ${property} no arithmetic can evaluate."""
  path = C.write_urdf(tmp_path / "b.urdf", *C.biped())
  with pytest.raises(UrdfError, match="nominal_pose names joint 'elbo'"):
    figures_from_urdf(path, nominal_pose={"elbo": 1.0})
  text = path.read_text().replace('<mass value="4.0"/>', '<mass value="${thigh_mass}"/>', 1)
  path.write_text(text)
  with pytest.raises(UrdfError, match=r"mass: unexpanded xacro expression '\$\{thigh_mass\}'"):
    figures_from_urdf(path)
