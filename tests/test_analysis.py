"""Gait analysis (jaxwalk/analysis/gait.py) on synthetic walks whose events and strides are known."""

import math

import numpy as np
import pytest

from jaxwalk.analysis import gait as A

DT = 0.005
WEIGHT = 300.0            # [N] synthetic robot weight
THRESHOLD = 20.0          # [N]
RAMP = 0.1                # [s] force ramp from THRESHOLD to WEIGHT
LIFT = 0.002              # [m]
HEEL_SLOPE = 0.3          # [m per unit of cycle] heel rise speed after 35 %
TOE_SLOPE = 0.4           # [m per unit of cycle] toe descent speed before 5 %
SPEED = 0.5               # [m/s] COM speed
# Eleven strides; the first right heel strike at 0.3 s.  Periods are not multiples of DT.
PERIODS = [1.1903, 1.1712, 1.2107, 1.1899, 1.2311, 1.1523, 1.1950, 1.2088, 1.1777, 1.1901, 1.2003]
LENGTHS = [0.60, 0.62, 0.58, 0.61, 0.64, 0.57, 0.60, 0.63, 0.59, 0.60, 0.62]
SETTINGS = A.Settings(t_init=2.0, threshold=THRESHOLD, min_contact=0.1, min_gap=0.05,
                      lift=LIFT, skip=2, n_cycles=10)
SCALE = A.Scale(mass=30.0, weight=WEIGHT, leg_length=0.5, length=0.5, time=math.sqrt(0.5),
                speed=math.sqrt(0.5), torque=0.5, rate=1.0 / math.sqrt(0.5), human_mass=80.0)
NAMES = ["root_x", "root_z", "root_pitch", "trunk", "shoulder_L", "elbow_L", "shoulder_R",
         "elbow_R", "hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R"]
ACTS = ["hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R", "trunk", "shoulder_L",
        "elbow_L", "shoulder_R", "elbow_R"]


def _trapezoid(t, a, b):
  """Vertical force of one stance [a, b]: exactly THRESHOLD at a and b, linear in between."""
  return np.clip(THRESHOLD + WEIGHT * np.minimum(t - a, b - t) / RAMP, 0.0, WEIGHT)


def _swing(x0, x1, s):
  """Smooth move from x0 to x1 as s goes 0..1."""
  return x0 + (x1 - x0) * 0.5 * (1.0 - np.cos(np.pi * np.clip(s, 0.0, 1.0)))


def synthetic_walk(periods=PERIODS, lengths=LENGTHS, t_first=0.3, t_end=None):
  """A trajectory and foot kinematics of a walk with known heel strikes and stride lengths.

  Right stride k runs over [h_k, h_k+1], phase phi in [0, 1): right stance 0..60 %, left
  toe off 10 %, left heel strike 50 %, right heel rise 35 %, toe down 5 %, feet adjacent 80 %,
  tibia vertical 87 %.  The walk ends half way through one more stride.
  """
  h = t_first + np.concatenate([[0.0], np.cumsum(periods)])
  t_end = h[-1] + 0.5 * periods[-1] if t_end is None else t_end
  time = np.arange(0.0, t_end, DT)
  P = np.append(periods, periods[-1])               # the unfinished stride has the last period
  k = np.clip(np.searchsorted(h, time, side="right") - 1, 0, len(P) - 1)
  phi = np.where(time < h[0], (time - h[0]) / P[0] + 1.0, (time - h[k]) / P[k])
  k = np.where(time < h[0], -1, k)
  X = np.concatenate([[-lengths[0]], [0.0], np.cumsum(lengths), [sum(lengths) + lengths[-1]]])
  Xk, Xn = X[k + 1], X[k + 2]                          # right foot at this and the next strike
  right_x = np.where(phi < 0.6, Xk, _swing(Xk, Xn, (phi - 0.6) / 0.4))
  Xp = X[np.maximum(k, 0)]
  left_x = np.where(phi < 0.1, 0.5 * (Xp + Xk), np.where(
      phi < 0.5, _swing(0.5 * (Xp + Xk), 0.5 * (Xk + Xn), (phi - 0.1) / 0.4), 0.5 * (Xk + Xn)))
  fr = np.zeros_like(time)
  fl = np.zeros_like(time)
  for i in range(len(h)):
    a = h[i]
    fr = np.maximum(fr, _trapezoid(time, a, a + 0.6 * P[i]))
    fl = np.maximum(fl, _trapezoid(time, a + 0.5 * P[i], h[i] + P[i] + 0.1 * P[min(i + 1, len(P) - 1)]))
  fl = np.maximum(fl, _trapezoid(time, -1.0, h[0] + 0.1 * P[0]))   # loaded from the start
  phi_l = (phi + 0.5) % 1.0
  heel_z = lambda ph: np.where(ph < 0.35, 0.0, np.where(ph < 0.8, HEEL_SLOPE * (ph - 0.35),
                                                          HEEL_SLOPE * 0.45 * (1.0 - ph) / 0.2))
  toe_z = lambda ph: np.where(ph < 0.05, TOE_SLOPE * (0.05 - ph), np.where(
      ph < 0.6, 0.0, 0.05 * np.sin(np.pi * (ph - 0.6) / 0.4)))
  shank = lambda ph: 0.5 * np.sin(2 * np.pi * (ph - 0.87))
  w = 2 * np.pi
  n = len(time)
  qpos = np.zeros((n, 14))
  qvel = np.zeros((n, 14))
  col = {nm: i for i, nm in enumerate(NAMES)}
  period = P[np.maximum(k, 0)]
  for side, ph in (("R", phi), ("L", phi_l)):
    qpos[:, col[f"hip_{side}"]] = -0.4 * np.sin(w * ph)
    qvel[:, col[f"hip_{side}"]] = -0.4 * w * np.cos(w * ph) / period
    qpos[:, col[f"knee_{side}"]] = 0.5 * (1.0 - np.cos(w * ph))
    qpos[:, col[f"ankle_{side}"]] = 0.2 * np.sin(2 * w * ph)
  torque = np.zeros((n, 11))
  torque[:, ACTS.index("hip_R")] = 10.0 * np.cos(w * phi)
  torque[:, ACTS.index("knee_R")] = 5.0 * np.sin(w * phi)
  torque[:, ACTS.index("ankle_R")] = 2.0
  foot_force = np.zeros((n, 2, 2))
  foot_force[:, 0, 1], foot_force[:, 1, 1] = fl, fr
  com = np.zeros((n, 3))
  com[:, 0] = SPEED * time
  traj = {"time": time, "joint_names": NAMES, "actuators": ACTS, "qpos": qpos, "qvel": qvel,
          "torque": torque, "torque_ref": torque.copy(), "limit_torque": np.zeros_like(torque),
          "foot_force": foot_force, "com": com,
          "metabolic_power": 100.0 + 50.0 * np.sin(w * phi), "dt": DT}
  kin = {"heel_x": np.stack([left_x, right_x], 1) - 0.04, "foot_x": np.stack([left_x, right_x], 1),
         "heel_z": np.stack([heel_z(phi_l), heel_z(phi)], 1),
         "toe_z": np.stack([toe_z(phi_l), toe_z(phi)], 1), "shank": np.stack([shank(phi_l), shank(phi)], 1)}
  return traj, kin, h


@pytest.fixture(scope="module")
def walk():
  traj, kin, h = synthetic_walk()
  return traj, kin, h, A.analyze(traj, kin, SETTINGS, SCALE)


def test_heel_strikes_and_toe_offs_are_found_between_samples(walk):
  _, _, h, res = walk
  hs, to = res["heel_strikes"]["R"], res["toe_offs"]["R"]
  np.testing.assert_allclose(hs, h, atol=1e-9)
  np.testing.assert_allclose(to[:-1], h[:-1] + 0.6 * np.array(PERIODS), atol=1e-9)
  # The left foot bears weight from the first sample: its first stance has no heel strike.
  assert math.isnan(res["heel_strikes"]["L"][0])
  np.testing.assert_allclose(res["heel_strikes"]["L"][1:4], h[:3] + 0.5 * np.array(PERIODS[:3]), atol=1e-9)


def test_strides_skip_initiation_and_the_first_two(walk):
  _, _, h, res = walk
  # Heel strikes at 0.3, 1.49, 2.66, ...: the first after 2 s is h[2]; two are skipped.
  first = 2 + 2
  np.testing.assert_allclose(res["strides"][:, 0], h[first:-1], atol=1e-9)
  np.testing.assert_allclose(res["stride_period"], PERIODS[first:], atol=1e-9)
  # Heel x at the strike is interpolated between the last swing sample and the first stance one.
  np.testing.assert_allclose(res["stride_length"], LENGTHS[first:], atol=1e-4)
  np.testing.assert_allclose(res["stride_com"], SPEED * np.array(PERIODS[first:]), atol=1e-9)
  s = res["summary"]
  assert s["n_strides"] == len(PERIODS) - first == 7
  assert s["n_cycles"] == 7            # fewer than the 10 asked for
  assert s["stride_period"]["mean"] == pytest.approx(np.mean(PERIODS[first:]), abs=1e-9)
  assert s["stride_length"]["mean"] == pytest.approx(np.mean(LENGTHS[first:]), abs=1e-4)
  assert s["stride_length"]["sd"] == pytest.approx(np.std(LENGTHS[first:], ddof=1), abs=1e-4)
  # Human scale (thesis Table 5.2): L_H = L_R / 0.5, T_H = T_R / sqrt(0.5).
  assert s["human_scale"]["stride_length"] == pytest.approx(np.mean(LENGTHS[first:]) / 0.5, abs=2e-4)
  assert s["human_scale"]["stride_period"] == pytest.approx(np.mean(PERIODS[first:]) / math.sqrt(0.5), abs=1e-8)


def test_skip_is_a_parameter(walk):
  traj, kin, h, _ = walk
  res = A.analyze(traj, kin, SETTINGS._replace(skip=0, n_cycles=3), SCALE)
  np.testing.assert_allclose(res["strides"][:, 0], h[2:-1], atol=1e-9)
  assert len(res["cycles"]) == 3


def test_event_timing_in_percent_of_the_cycle(walk):
  _, _, _, res = walk
  expected = {"heel_strike": 0.0, "foot_flat": 5.0 - 100 * LIFT / TOE_SLOPE,
              "opposite_toe_off": 10.0, "heel_rise": 35.0 + 100 * LIFT / HEEL_SLOPE,
              "opposite_heel_strike": 50.0, "toe_off": 60.0, "feet_adjacent": 80.0,
              "tibia_vertical": 87.0}
  for e, v in expected.items():
    np.testing.assert_allclose(res["event_percent"][e], v, atol=0.02, err_msg=e)
  assert res["summary"]["event_percent"]["toe_off"]["mean"] == pytest.approx(60.0, abs=1e-6)


def test_cycle_curves_in_human_convention_and_scale(walk):
  _, _, _, res = walk
  c = res["curves"]
  p = np.linspace(0.0, 1.0, 101)
  w = 2 * np.pi
  # hip_h = -q_hip = 0.4 sin, knee_h = q_knee, ankle_h = -q_ankle, in degrees.
  np.testing.assert_allclose(c[("angle", "hip")][0], np.degrees(0.4 * np.sin(w * p)), atol=0.02)
  np.testing.assert_allclose(c[("angle", "knee")][0], np.degrees(0.5 * (1 - np.cos(w * p))), atol=0.02)
  np.testing.assert_allclose(c[("angle", "ankle")][0], np.degrees(-0.2 * np.sin(2 * w * p)), atol=0.05)
  assert np.max(c[("angle", "hip")][1]) < 0.02           # every cycle the same shape
  np.testing.assert_allclose(c[("angle_L", "hip")][0], np.degrees(0.4 * np.sin(w * ((p + 0.5) % 1))), atol=0.02)
  # Moments: hip +tau, knee -tau, divided by the torque ratio 0.5 and by 80 kg.
  np.testing.assert_allclose(c[("torque", "hip")][0], 10 * np.cos(w * p) / 40, atol=1e-3)
  np.testing.assert_allclose(c[("torque", "knee")][0], -5 * np.sin(w * p) / 40, atol=1e-3)
  np.testing.assert_allclose(c[("torque", "ankle")][0], 2.0 / 40, atol=1e-9)
  # Hip power tau * qdot = -0.4 * 2 pi * 10 cos^2 / P per stride, over torque*rate ratios and 80 kg.
  inv_p = np.mean(1.0 / np.array(PERIODS[4:]))
  hip_power = -0.4 * w * 10 * np.cos(w * p) ** 2 * inv_p / (0.5 / math.sqrt(0.5)) / 80
  # (0 % and 100 % straddle two strides whose synthetic rates differ, so they are left out.)
  np.testing.assert_allclose(c[("power", "hip")][0][1:-1], hip_power[1:-1], atol=1e-3)
  # Right vGRF in body weights: carrying the weight at 30 %, unloaded in swing.
  assert c[("grf", "R")][0][30] == pytest.approx(1.0)
  assert c[("grf", "R")][0][80] == 0.0
  # Metabolic power 100 + 50 sin normalized to its cycle mean; 100 W over 30 kg.
  np.testing.assert_allclose(c[("metabolic", "normalized")][0], 1 + 0.5 * np.sin(w * p), atol=2e-3)
  assert res["summary"]["metabolic_per_kg"] == pytest.approx(100 / 30, rel=1e-3)
  assert res["summary"]["metabolic_per_kg_m"] == pytest.approx(100 / 15, rel=1e-3)


def test_contact_phases_merge_bounces_and_drop_scuffs():
  t = np.arange(0.0, 2.0, DT)
  fz = np.where((t > 0.5012) & (t < 1.2013), 100.0, 0.0)
  fz[(t > 0.7012) & (t < 0.7213)] = 0.0      # a 20 ms bounce inside the stance
  fz[(t > 1.6012) & (t < 1.6313)] = 100.0    # a 30 ms scuff in swing
  ph = A.contact_phases(t, fz, THRESHOLD, min_contact=0.1, min_gap=0.05)
  # Crossings interpolated between a 0 N and a 100 N sample: 20 % and 80 % of a sample step.
  np.testing.assert_allclose(ph, [[0.5 + 0.2 * DT, 1.2 + 0.8 * DT]], atol=1e-9)
  # Without the filters the bounce splits the stance and the scuff counts.
  assert A.contact_phases(t, fz, THRESHOLD).shape == (3, 2)


def test_walk_cut_at_the_fall_and_too_short_for_a_cycle():
  traj, kin, h = synthetic_walk()
  # Freeze everything after 4.3 s as a fallen walk does (time included).
  n = int(4.3 / DT)
  frozen = {k: (np.concatenate([v[:n], np.repeat(v[n - 1:n], len(v) - n, 0)])
                if isinstance(v, np.ndarray) else v) for k, v in traj.items()}
  cut = A.cut(frozen, time_walked=4.3)
  assert len(cut["time"]) == n and cut["qpos"].shape == (n, 14) and cut["joint_names"] == NAMES
  kin_cut = {k: v[:n] for k, v in kin.items()}
  res = A.analyze(cut, kin_cut, SETTINGS, SCALE)
  # Strikes after 2 s: 2.66 and 3.87; the one stride between them is skipped.
  assert res["summary"]["n_strides"] == 0 and res["summary"]["n_cycles"] == 0
  assert np.all(np.isnan(res["curves"][("angle", "hip")][0]))
  assert res["summary"]["stride_length"]["mean"] is None
  assert res["summary"]["human_scale"]["stride_speed"] is None
  assert res["match"][("angle", "knee")] == {"correlation": None, "rmse": None}


def test_curve_match_against_hand_numbers():
  a = np.array([0.0, 1.0, 2.0, 3.0])
  m = A.curve_match(a, a + 2.0)
  assert m["correlation"] == pytest.approx(1.0) and m["rmse"] == pytest.approx(2.0)
  assert A.curve_match(a, -a)["correlation"] == pytest.approx(-1.0)
  assert A.curve_match(a, np.ones(4))["correlation"] is None


def test_human_data_file():
  hum = A.load_human()
  assert len(hum["gait_cycle_percent"]) == 101 and hum["gait_cycle_percent"][-1] == 100
  assert hum["hip_angle_mean"][0] == 33.00 and hum["ankle_power_mean"][0] == -0.018
  np.testing.assert_allclose(hum["ankle_angle_plus20_mean"], hum["ankle_angle_mean"] + 20, atol=1e-9)
  # Ensemble-mean vGRF peaks of 1.055 BW at 14 % and 1.142 BW at 48 % (README).
  assert np.argmax(hum["vgrf_mean"][:30]) == 14 and hum["vgrf_mean"].max() == pytest.approx(1.142)
  left, _ = A.human_curve(hum, "grf", "L")
  assert left[64] == hum["vgrf_mean"][14]


def test_sign_conventions_by_hand():
  q = np.zeros((1, 14))
  q[0, NAMES.index("hip_R")], q[0, NAMES.index("knee_R")], q[0, NAMES.index("ankle_R")] = -0.5, 0.5, -0.1
  ang = A.joint_angles(q, NAMES, "R")
  assert ang["hip"][0] == pytest.approx(np.degrees(0.5))     # flexion +
  assert ang["knee"][0] == pytest.approx(np.degrees(0.5))    # flexion +
  assert ang["ankle"][0] == pytest.approx(np.degrees(0.1))   # dorsiflexion +
  tau = np.zeros((1, 11))
  tau[0, 3:6] = [4.0, 4.0, 4.0]
  mom = A.joint_torques(tau, ACTS, "R")
  assert (mom["hip"][0], mom["knee"][0], mom["ankle"][0]) == (4.0, -4.0, 4.0)
  assert A.human_torque(4.0, SCALE) == pytest.approx(0.1)     # 4 / 0.5 / 80
  assert A.electric_proxy(tau, ACTS)[0] == pytest.approx(48.0)


def test_muscle_effort_by_hand():
  """Two muscles of the left leg, 1 W and 3 W after initiation: shares 1/4 and 3/4; SOL
  saturated half of that time; what happens before t_start does not count; the phases of
  the left leg: swing, single support, double support, double support."""
  time = np.arange(8) * 0.5                      # 0 .. 3.5 s, t_start 2 s keeps the last 4
  power = np.array([[100.0, 100.0]] * 4 + [[1.0, 3.0]] * 4)
  stim = np.array([[1.0, 1.0]] * 4 + [[1.0, 0.2], [0.9995, 0.5], [0.5, 0.5], [0.01, 0.99]])
  stance = np.array([[1, 1]] * 4 + [[0, 1], [1, 0], [1, 1], [1, 1]])     # (L, R)
  e = A.muscle_effort({"time": time, "muscle_power": power, "stim": stim, "stance": stance,
                       "muscles": ["SOL_L", "TA_L"]}, t_start=2.0)
  m = e["muscles"]
  assert m["SOL_L"]["energy_share"] == pytest.approx(0.25)
  assert m["TA_L"]["energy_share"] == pytest.approx(0.75)
  assert m["SOL_L"]["time_at_max"] == pytest.approx(0.5)   # 1.0 and 0.9995 (within 1e-3 of S_MAX)
  assert m["TA_L"]["time_at_max"] == 0.0                    # 0.99 is not saturated
  assert m["TA_L"]["phase_share"] == pytest.approx({"swing": 3 / 16, "single": 3 / 16, "double": 6 / 16})
  # L: swing 1/4, single 1/4, double 1/2; R: swing 1/4, single 1/4 (its own), double 1/2.
  assert e["phase_time"] == pytest.approx({"swing": 0.25, "single": 0.25, "double": 0.5})


def test_torque_chatter_is_the_power_ratio_above_and_below_the_split():
  """A 1 Hz torque of amplitude 1 plus a 12 Hz one of amplitude 0.5 (below and above the 6 Hz
  human-scale split at time ratio 1): power goes with amplitude squared, so the ratio is
  0.25; a pure 1 Hz torque has none above.  The bands scale with the robot's time ratio: at
  1 a 9 Hz term is above the split and a 40 Hz one above the 30 Hz top; at 0.5 (split 12 Hz,
  top 60 Hz) the 9 Hz term is below the split and the 40 Hz one counts."""
  t = np.arange(0.0, 10.0, 0.001)
  base = np.sin(2 * np.pi * 1.0 * t)
  one = A.Scale(mass=80.0, weight=785.0, leg_length=1.0, length=1.0, time=1.0, speed=1.0,
                torque=1.0, rate=1.0, human_mass=80.0)
  x = np.stack([base + 0.5 * np.sin(2 * np.pi * 12.0 * t), base], axis=1)
  got = A.torque_chatter(t, x, 0.0, one)
  assert got[0] == pytest.approx(0.25, rel=1e-3)
  assert got[1] == pytest.approx(0.0, abs=1e-6)
  y = np.stack([base + 0.5 * np.sin(2 * np.pi * 9.0 * t), base + 0.5 * np.sin(2 * np.pi * 40.0 * t)], axis=1)
  assert A.torque_chatter(t, y, 0.0, one) == pytest.approx([0.25, 0.0], abs=1e-3)
  assert A.torque_chatter(t, y, 0.0, one._replace(time=0.5)) == pytest.approx([0.0, 0.25], abs=1e-3)
  assert np.isnan(A.torque_chatter(t[:500], x[:500], 0.0, one)).all()
