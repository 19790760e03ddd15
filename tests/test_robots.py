"""The four robots of the thesis load from their folders, are what their folders say, and
stand through walk initiation with Geyer & Herr's parameters (issue 9)."""

import json

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from conftest import DURATION
from jaxwalk.sim import rollout as R
from jaxwalk.assembly.config import ROBOTS_DIR
from jaxwalk.sim.robot import load_robot

ROBOTS = ("coman", "nao", "walkman", "atlas")


def _figures(name):
  return json.loads((ROBOTS_DIR / name / "figures.json").read_text())


@pytest.mark.parametrize("name", ROBOTS)
def test_model_is_the_figures(name):
  """The generated MJCF carries the figures' total mass and the hardware's joint ranges."""
  robot = load_robot(name)
  fig = _figures(name)
  assert robot.mass == pytest.approx(fig["total_mass_kg"], rel=1e-4)
  for j, kind in (("hip_L", "hip"), ("knee_L", "knee"), ("ankle_L", "ankle")):
    hw = fig["joints"][f"{kind}_pitch"]["L"]["range_about_world_plus_y_rad"]
    np.testing.assert_allclose(robot.limits[robot.actuators.index(j)], hw, atol=1e-5)
  # The standing pose: both soles level and on the ground.
  d = mujoco.MjData(robot.mj_model)
  d.qpos[:] = robot.qpos0
  mujoco.mj_kinematics(robot.mj_model, d)
  for foot in ("foot_L", "foot_R"):
    xmat = d.xmat[robot.mj_model.body(foot).id]
    assert abs(np.arctan2(xmat[2], xmat[0])) < 1e-9
  sites = [i for i in range(robot.mj_model.nsite) if robot.mj_model.site(i).name.startswith("contact_")]
  # ... at the static penetration of double stance, every point carrying its share.
  sink = robot.weight / (robot.contact.k_z * len(sites))
  np.testing.assert_allclose([d.site_xpos[i][2] for i in sites], -sink, atol=1e-6)


def test_each_robot_has_its_own_joints_and_actuators():
  nao, coman, walkman, atlas = (load_robot(n) for n in ("nao", "coman", "walkman", "atlas"))
  assert "trunk" not in nao.actuators and "shoulder_L" in nao.actuators     # no torso joint
  assert set(nao.act_kinds) == {"dc"}                                       # Table B.1
  # NAO type 3 (hip, knee, ankle pitch): stall torque 7.8 Nm at 17.9 V.
  i = nao.actuators.index("knee_L")
  assert nao.torque_limit[i] == pytest.approx(7.8)
  assert float(nao.dc.v_max[list(nao.dc_index).index(i)]) == pytest.approx(17.9)
  assert set(coman.act_kinds) == {"sea"} and len(coman.actuators) == 11
  for r in (walkman, atlas):    # arms lumped into the upper body, trunk joint kept
    assert r.actuators == ("hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R", "trunk")
    assert len(r.muscle_names) == 14
  # Atlas: WALK-MAN's type 4 SEA (Table 3.1) with the URDF's effort limits.
  assert float(atlas.sea.K_s[0]) == pytest.approx(10000.0)
  assert atlas.torque_limit[atlas.actuators.index("knee_L")] == pytest.approx(890.0)


@pytest.mark.parametrize("name", ROBOTS)
def test_upper_body_lean_is_the_figures_trunk_com(name):
  """trunk_lean = "com" (model.md §5's theta as GH10's trunk, whose COM is on its axis): the
  offset is the angle of the hips-to-upper-body-COM line, here from figures.json's trunk
  segment by hand (WALK-MAN: atan2(0.0689, 0.5009) = 0.1368 rad forward)."""
  from jaxwalk.sim.robot import upper_body_lean
  x, _, z = _figures(name)["segments_model_A_nominal_pose"]["trunk"]["com_m"]
  robot = load_robot(name)
  assert upper_body_lean(robot.mj_model) == pytest.approx(np.arctan2(x, z), abs=2e-4)
  # Only WALK-MAN's robot.toml asks for it; the legacy torques replay its old gaits without it.
  assert robot.lean_offset == (pytest.approx(np.arctan2(x, z), abs=2e-4) if name == "walkman" else 0.0)
  if name == "walkman":
    assert load_robot(name, torques="legacy").lean_offset == 0.0
    assert load_robot(name, torques="legacy").lean_waist == ()
  assert bool(robot.lean_waist) == (name == "walkman")


def _com_line_by_mujoco(m, q_trunk):
  """The hips-to-upper-body-COM line's lean with the trunk joint at q_trunk, from MuJoCo's own
  subtree COMs of the bent model (pelvis level, legs at zero)."""
  d = mujoco.MjData(m)
  d.qpos[m.jnt_qposadr[m.joint("trunk").id]] = q_trunk
  mujoco.mj_kinematics(m, d)
  mujoco.mj_comPos(m, d)
  pelvis = m.body("pelvis").id
  mass, moment = m.body_subtreemass[pelvis], m.body_subtreemass[pelvis] * d.subtree_com[pelvis]
  for side in "LR":
    t = m.body(f"thigh_{side}").id
    mass, moment = mass - m.body_subtreemass[t], moment - m.body_subtreemass[t] * d.subtree_com[t]
  c = moment / mass - 0.5 * (d.xanchor[m.joint("hip_L").id] + d.xanchor[m.joint("hip_R").id])
  return np.arctan2(c[0], c[2])


@pytest.mark.parametrize("q", [-0.3, 0.0, 0.25])
def test_com_line_lean_turns_with_the_waist(q):
  """WALK-MAN's theta follows the COM line as the waist bends: com_line_lean of the trunk
  joint's angle against MuJoCo's COM of the bent upper body, and its slope against a central
  difference of the same (about 0.29 rad of lean per rad of waist: the torso's COM sits only
  0.15 m above the waist's axis, the pelvis's mass does not turn)."""
  from jaxwalk.model.upper_body import com_line_lean
  robot = load_robot("walkman")
  d, sign, base, arm = robot.lean_waist
  assert d == robot.dof["trunk"]
  lean, slope = com_line_lean(sign * q, base, arm)
  assert float(lean) == pytest.approx(_com_line_by_mujoco(robot.mj_model, q), abs=1e-5)
  eps = 1e-3
  numeric = (_com_line_by_mujoco(robot.mj_model, q + eps) - _com_line_by_mujoco(robot.mj_model, q - eps)) / (2 * eps)
  assert sign * float(slope) == pytest.approx(numeric, rel=1e-3)
  assert 0.25 < float(slope) < 0.33


@pytest.mark.parametrize("name", ROBOTS)
def test_gh10_stands_through_initiation_and_steps(name):
  """With GH10's values every robot is still up after the 2 s of initiation and lifts a
  foot once the reflexes take over."""
  robot = load_robot(name)
  s = R.simulate(robot, np.asarray([robot.space.gh10]), duration=DURATION)
  steps_alive = int(s.steps_alive[0])
  assert steps_alive > robot.steps(robot.init.duration + 0.1)
  assert int(jnp.sum(s.gait.swings)) >= 1
  assert np.all(np.isfinite(np.asarray(s.qpos)))


def test_reflexes_theta_is_the_pelvis_pitch_plus_the_turning_line():
  """walker.trunk_lean on WALK-MAN with the pelvis pitched and the waist bent: theta is the
  pelvis's forward pitch plus MuJoCo's COM-line lean of the bent upper body, dtheta the pelvis
  rate plus that lean's slope (central difference) times the waist's rate.  On CoMan (the
  IMU's pitch, no offset) theta is the pelvis pitch alone."""
  from jaxwalk.sim.walker import trunk_lean
  robot = load_robot("walkman")
  (pitch_dof, pitch_sign), = robot.imu_dofs
  q, qd = np.zeros(robot.mj_model.nq), np.zeros(robot.mj_model.nv)
  waist = robot.dof["trunk"]
  q[pitch_dof], q[waist], qd[pitch_dof], qd[waist] = 0.07, 0.2, 0.3, 0.5
  theta, dtheta = trunk_lean(robot, jnp.asarray(q), jnp.asarray(qd))
  lean = _com_line_by_mujoco(robot.mj_model, 0.2)
  eps = 1e-3
  slope = (_com_line_by_mujoco(robot.mj_model, 0.2 + eps) - _com_line_by_mujoco(robot.mj_model, 0.2 - eps)) / (2 * eps)
  assert float(theta) == pytest.approx(pitch_sign * 0.07 + lean, abs=1e-5)
  assert float(dtheta) == pytest.approx(pitch_sign * 0.3 + slope * 0.5, rel=1e-4)
  coman = load_robot("coman")
  (cdof, csign), = coman.imu_dofs
  qc = np.zeros(coman.mj_model.nq)
  qc[cdof], qc[coman.dof["trunk"]] = 0.07, 0.2
  theta, _ = trunk_lean(coman, jnp.asarray(qc), jnp.asarray(np.zeros(coman.mj_model.nv)))
  assert float(theta) == pytest.approx(csign * 0.07, abs=1e-7)
