"""Muscle paths (docs/model.md §4) against hand computations, and the sign of every torque."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.model import geometry
from jaxwalk.assembly import scaling
from jaxwalk.assembly.config import load_human_model

HUMAN = load_human_model()
G = geometry.build(HUMAN.muscles)   # the unscaled human model
M = {n: i for i, n in enumerate(geometry.MUSCLES)}
J = {n: j for j, n in enumerate(geometry.MUSCLE_JOINTS)}
L_OPT = jnp.asarray([HUMAN.muscles[n.rsplit("_", 1)[0]].l_opt for n in geometry.MUSCLES])
L_SLACK = jnp.asarray([HUMAN.muscles[n.rsplit("_", 1)[0]].l_slack for n in geometry.MUSCLES])


def _phi(**deg):
  """Muscle-convention angles (rad) with the given joints set (GH degrees), others at phi_ref-ish."""
  phi = np.zeros(len(geometry.MUSCLE_JOINTS))
  defaults = {"hip": 180.0, "knee": 180.0, "ankle": 90.0, "shoulder": 0.0, "elbow": 0.0}
  for name in geometry.MUSCLE_JOINTS:
    kind = name.rsplit("_", 1)[0]
    phi[J[name]] = math.radians(deg.get(name, defaults[kind]))
  return jnp.asarray(phi, jnp.float32)


def test_angle_conventions():
  q = jnp.zeros(len(geometry.MUSCLE_JOINTS))
  phi = geometry.muscle_angles(G, q)
  assert float(phi[J["hip_L"]]) == pytest.approx(math.pi)        # straight hip: 180 deg
  assert float(phi[J["knee_L"]]) == pytest.approx(math.pi)       # straight knee: 180 deg
  assert float(phi[J["ankle_L"]]) == pytest.approx(math.pi / 2)  # foot at right angle: 90 deg
  q = q.at[J["knee_L"]].set(0.3).at[J["ankle_L"]].set(-0.2).at[J["hip_L"]].set(-0.4)
  phi = geometry.muscle_angles(G, q)
  assert float(phi[J["knee_L"]]) == pytest.approx(math.pi - 0.3)       # flexion lowers phi_k
  assert float(phi[J["ankle_L"]]) == pytest.approx(math.pi / 2 + 0.2)  # dorsiflexion raises phi_a
  assert float(phi[J["hip_L"]]) == pytest.approx(math.pi - 0.4)        # flexion lowers phi_h


def test_mtu_length_at_reference_angles():
  # SOL and TA at their phi_ref: l_mtu = l_opt + l_slack exactly.
  l = geometry.mtu_lengths(G, _phi(ankle_L=80.0), L_OPT, L_SLACK)
  assert float(l[M["SOL_L"]]) == pytest.approx(0.04 + 0.26, abs=1e-6)
  l = geometry.mtu_lengths(G, _phi(ankle_L=110.0), L_OPT, L_SLACK)
  assert float(l[M["TA_L"]]) == pytest.approx(0.06 + 0.24, abs=1e-6)
  # GLU (hip, constant lever): 10 degrees of extension past phi_ref = 150 shortens it by
  # rho r0 (10 deg) = 0.5 * 0.10 * 0.1745 m.
  l = geometry.mtu_lengths(G, _phi(hip_L=160.0), L_OPT, L_SLACK)
  assert float(l[M["GLU_L"]]) == pytest.approx(0.11 + 0.13 - 0.5 * 0.10 * math.radians(10), abs=1e-6)


def test_vas_length_by_hand():
  # VAS at phi_k = 165 (= phi_max): dl = -rho r0 [sin 0 - sin(125 - 165)] = -0.7 * 0.06 * sin 40.
  l = geometry.mtu_lengths(G, _phi(knee_L=165.0), L_OPT, L_SLACK)
  expected = 0.08 + 0.23 - 0.7 * 0.06 * math.sin(math.radians(40))
  assert float(l[M["VAS_L"]]) == pytest.approx(expected, abs=1e-6)


def test_lever_arms():
  r = geometry.pair_lever_arms(G, _phi(ankle_L=110.0, knee_L=105.0))
  pair = lambda m, j: G.pair(M[m], J[j])
  assert float(r[pair("SOL_L", "ankle_L")]) == pytest.approx(0.05, abs=1e-7)    # at phi_max: r0
  # VAS at 105 deg: 0.06 cos(105 - 165).
  assert float(r[pair("VAS_L", "knee_L")]) == pytest.approx(0.06 * math.cos(math.radians(-60)), abs=1e-7)
  assert float(r[pair("GLU_L", "hip_L")]) == pytest.approx(0.10)                # constant lever


def test_pairs_are_the_spanned_joints():
  """One pair per (muscle, joint) a muscle spans: GAS and HAM two, the rest one."""
  assert len(G.muscle) == 2 * (7 + 2) + 2 * 4
  with pytest.raises(KeyError):
    G.pair(M["SOL_L"], J["knee_L"])
  assert G.pair(M["GAS_R"], J["knee_R"]) != G.pair(M["GAS_R"], J["ankle_R"])


@pytest.mark.parametrize("name, joint, sign", [
    ("SOL", "ankle", +1), ("TA", "ankle", -1), ("GAS", "ankle", +1), ("GAS", "knee", +1),
    ("VAS", "knee", -1), ("HAM", "knee", +1), ("HAM", "hip", +1), ("GLU", "hip", +1),
    ("HFL", "hip", -1), ("SET", "shoulder", +1), ("SFL", "shoulder", -1),
    ("EFL", "elbow", -1), ("EET", "elbow", +1)])
def test_torque_signs_in_mujoco_convention(name, joint, sign):
  """A muscle's pull moves the joint the anatomical way, in MuJoCo's sign (+ = about +y):
  plantarflexion, knee flexion, hip extension, shoulder extension and elbow extension are +."""
  for side in "LR":
    force = jnp.zeros(len(geometry.MUSCLES)).at[M[f"{name}_{side}"]].set(100.0)
    tau = geometry.joint_torques(G, geometry.pair_lever_arms(G, _phi()), force)
    assert np.sign(float(tau[J[f"{joint}_{side}"]])) == sign
    others = [j for n, j in J.items() if n != f"{joint}_{side}" and
              not (name in ("GAS", "HAM") and n.endswith(side) and n.split("_")[0] in ("ankle", "knee", "hip"))]
    assert np.all(np.asarray(tau)[others] == 0.0)


def test_torque_magnitude_by_hand():
  # VAS at phi_k = 165: lever r0 = 0.06 m, so 100 N gives 6 Nm (extension: negative q torque).
  force = jnp.zeros(len(geometry.MUSCLES)).at[M["VAS_R"]].set(100.0)
  tau = geometry.joint_torques(G, geometry.pair_lever_arms(G, _phi(knee_R=165.0)), force)
  assert float(tau[J["knee_R"]]) == pytest.approx(-6.0, rel=1e-5)


def test_scaled_geometry_scales_lengths():
  r = scaling.ratios(0.52, 31.0, HUMAN)
  g = geometry.build({k: scaling.scale_muscle(v, r) for k, v in HUMAN.muscles.items()})
  np.testing.assert_allclose(np.asarray(g.r0), np.asarray(G.r0) * 0.52, rtol=1e-6)
  np.testing.assert_array_equal(np.asarray(g.phi_ref), np.asarray(G.phi_ref))
