"""Gait analysis of a recorded walk (thesis chapter 5, docs/model.md §12): gait events, strides,
gait-cycle averages and the comparison with adult human gait (Bovi et al. 2011).

Pure numpy.  The inputs are a trajectory dict (rollout.trajectory_dict, cut with `cut`) and
the per-foot kinematics that report.foot_kinematics computes from its qpos:
  heel_x, heel_z, toe_z, foot_x  (T, 2) [m], feet (L, R); heel and toe are the rearmost and
                                 frontmost sole points, foot_x is the ankle joint
  shank                          (T, 2) [rad], shank to vertical, distal end forward +

Conventions (thesis section 5.2; human-gait README):
  * A stride is right heel strike to the next right heel strike; strides starting before the
    end of walk initiation are ignored and the first `skip` after it left out.
  * A heel strike is the vertical ground force of a foot rising through the stance threshold
    (the controller's own, model.md §1/§5), a toe off that force falling through it.
  * Angles in the human convention, degrees: hip flexion +, knee flexion +, ankle
    dorsiflexion +.  jaxwalk's qpos (MuJoCo, about +y) has hip flexion -, knee flexion +,
    ankle dorsiflexion -, so hip = -q_hip (thigh relative to pelvis, as Bovi's LAMB angle),
    knee = q_knee, ankle = -q_ankle (0 = sole perpendicular to the shank).
  * Moments: jaxwalk's torque about +y on the child segment is hip extension, knee flexion and
    ankle plantarflexion positive; Bovi's internal moments are hip extensor, knee extensor and
    ankle plantarflexor positive, so hip = +tau, knee = -tau, ankle = +tau.
  * Human scale (thesis Table 5.1): torque_H = torque_R / (l m) with l m = ratios.torque, and
    Bovi's N m/kg is torque_H / M_H (M_H = 80 kg, the human model's mass).  That equals
    torque_R / (l M_R) with M_R the scaling mass.  Power (torque times angular rate) scales by
    l m / sqrt(l) = ratios.torque * ratios.rate, so W/kg = P_R / (ratios.torque ratios.rate M_H).
    Power is tau * qdot in one convention, so its sign (+ = generation) needs no flipping.
"""

from __future__ import annotations

import csv
import math
import pathlib
from typing import NamedTuple

import numpy as np

from jaxwalk.assembly.config import LEG_ACTUATORS
from jaxwalk.model.geometry import LEG_MUSCLES

CYCLE_POINTS = 101                     # 0, 1, ..., 100 % of the gait cycle, as Bovi's tables
JOINTS = ("hip", "knee", "ankle")
SIDES = ("L", "R")
ANGLE_SIGN = {"hip": -1.0, "knee": 1.0, "ankle": -1.0}     # qpos -> human convention
TORQUE_SIGN = {"hip": 1.0, "knee": -1.0, "ankle": 1.0}     # MuJoCo torque -> Bovi moment
# Thesis Fig. 4.1 events of the right leg over one stride, plus foot flat (Perry) so that a
# cycle gives the nine snapshots of Fig. 5.3 together with the next heel strike.
EVENTS = ("heel_strike", "foot_flat", "opposite_toe_off", "heel_rise", "opposite_heel_strike",
          "toe_off", "feet_adjacent", "tibia_vertical")
# Adult natural-speed events, mean % of the gait cycle (Bovi 2011 'Cycle Events' sheet, via
# shared/human-gait/README.md).
HUMAN_EVENTS = {"opposite_toe_off": 12.8, "opposite_heel_strike": 50.7, "toe_off": 63.2}
# Adult natural-speed walking (Bovi 2011 'Parameters' sheet, via the human-gait README).
HUMAN_GAIT = {"speed": 1.22, "stride_length": {"mean": 1.33, "sd": 0.12},
              "stride_period": {"mean": 1.10, "sd": 0.10}}
HUMAN_CSV = pathlib.Path(__file__).resolve().parent.parent / "data" / "human_gait_bovi2011.csv"
# Human mean curve column of each compared quantity; the ankle uses the +20 deg column
# (README "ankle caveat"), because jaxwalk's ankle is 0 with the sole square to the shank.
HUMAN_COLUMNS = {
    ("angle", "hip"): ("hip_angle_mean", "hip_angle_sd"),
    ("angle", "knee"): ("knee_angle_mean", "knee_angle_sd"),
    ("angle", "ankle"): ("ankle_angle_plus20_mean", "ankle_angle_sd"),
    ("torque", "hip"): ("hip_moment_mean", "hip_moment_sd"),
    ("torque", "knee"): ("knee_moment_mean", "knee_moment_sd"),
    ("torque", "ankle"): ("ankle_moment_mean", "ankle_moment_sd"),
    ("power", "hip"): ("hip_power_mean", "hip_power_sd"),
    ("power", "knee"): ("knee_power_mean", "knee_power_sd"),
    ("power", "ankle"): ("ankle_power_mean", "ankle_power_sd"),
    ("grf", "R"): ("vgrf_mean", "vgrf_sd"),
}


class Settings(NamedTuple):
  """How events and strides are found."""
  t_init: float          # [s] end of walk initiation; earlier heel strikes are ignored
  threshold: float       # [N] vertical force of a loaded foot
  min_contact: float     # [s] shorter contacts are touches, not stances
  min_gap: float         # [s] shorter unloaded gaps are bounces, merged into one stance
  lift: float            # [m] heel/toe height above its stance low that counts as lifted
  skip: int = 2          # strides after initiation left out
  n_cycles: int = 10     # strides averaged (thesis section 5.2)


class Scale(NamedTuple):
  """Robot numbers for body-weight and human-scale normalization (model.md §2, §12)."""
  mass: float            # [kg] robot, from the MJCF
  weight: float          # [N]
  leg_length: float      # [m] L_R
  length: float          # L_R / L_H
  time: float            # T_R / T_H
  speed: float           # V_R / V_H
  torque: float          # tau_R / tau_H
  rate: float            # omega_R / omega_H
  human_mass: float      # [kg] M_H


def settings_for(robot, skip: int = 2, n_cycles: int = 10) -> Settings:
  """Settings from a jaxwalk Robot: its stance threshold and scaled phase durations."""
  dt = robot.dt
  # Half the controller's minimum stance/swing: a real stance or swing lasts longer.
  return Settings(t_init=robot.init.duration, threshold=robot.cfg.stance_threshold,
                  min_contact=0.5 * robot.gait.min_stance_steps * dt,
                  min_gap=0.5 * robot.gait.min_swing_steps * dt,
                  lift=0.005 * robot.cfg.leg_length, skip=skip, n_cycles=n_cycles)


def scale_for(robot) -> Scale:
  """Scale from a jaxwalk Robot (robot.ratios, thesis Table 4.2)."""
  r = robot.ratios
  return Scale(mass=robot.mass, weight=robot.weight, leg_length=robot.cfg.leg_length,
               length=r.length, time=r.time, speed=r.speed, torque=r.torque, rate=r.rate,
               human_mass=robot.human.mass)


def cut(traj: dict, time_walked: float) -> dict:
  """The trajectory up to its last alive sample (after a fall the arrays are frozen)."""
  t = np.asarray(traj["time"])
  n = int(np.searchsorted(t, time_walked + 1e-9, side="right"))
  stalled = np.nonzero(np.diff(t) <= 0)[0]
  if stalled.size:
    n = min(n, int(stalled[0]) + 1)
  length = t.shape[0]
  return {k: (v[:n] if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == length else v)
          for k, v in traj.items()}


def _crossing(time, x, i, level):
  """Time [s] at which x crosses level between samples i and i + 1 (linear)."""
  return time[i] + (level - x[i]) / (x[i + 1] - x[i]) * (time[i + 1] - time[i])


def crossings(time, x, level=0.0, rising=True) -> np.ndarray:
  """Times [s] at which x passes level upward (rising) or downward, interpolated."""
  above = np.asarray(x) >= level
  i = np.nonzero(above[1:] & ~above[:-1] if rising else ~above[1:] & above[:-1])[0]
  return np.array([_crossing(time, x, k, level) for k in i])


def contact_phases(time, fz, threshold, min_contact=0.0, min_gap=0.0) -> np.ndarray:
  """(n, 2) [on, off] times [s] of the phases with fz >= threshold [N].

  Unloaded gaps shorter than min_gap are merged (bounces at touchdown) and phases shorter
  than min_contact dropped (scuffs in swing).  A phase already loaded at the first sample has
  on = nan, one still loaded at the last sample off = nan.
  """
  fz = np.asarray(fz, np.float64)
  if fz.size == 0:
    return np.zeros((0, 2))
  on = list(crossings(time, fz, threshold, rising=True))
  off = list(crossings(time, fz, threshold, rising=False))
  if fz[0] >= threshold:
    on.insert(0, math.nan)
  if fz[-1] >= threshold:
    off.append(math.nan)
  phases = []
  for a, b in zip(on, off):
    if phases and a - phases[-1][1] < min_gap:
      phases[-1][1] = b
    else:
      phases.append([a, b])
  kept = [p for p in phases if not p[1] - p[0] < min_contact]   # nan durations are kept
  return np.array(kept, np.float64).reshape(-1, 2)


def strides(heel_strikes, t_start: float, skip: int = 0) -> np.ndarray:
  """(n, 2) [start, end] [s] of the strides between successive heel strikes at or after
  t_start, less the first `skip`."""
  hs = np.asarray(heel_strikes, np.float64)
  hs = hs[np.isfinite(hs) & (hs >= t_start)]
  pairs = np.stack([hs[:-1], hs[1:]], axis=1) if hs.size > 1 else np.zeros((0, 2))
  return pairs[skip:]


def _first_between(times, t0, t1) -> float:
  """The first of the sorted times in (t0, t1), else nan."""
  times = np.asarray(times, np.float64)
  inside = times[(times > t0) & (times < t1)]
  return float(inside[0]) if inside.size else math.nan


def _window(time, t0, t1):
  return np.nonzero((time >= t0) & (time <= t1))[0]


def settle_time(time, z, t0, t1, lift) -> float:
  """First time [s] in [t0, t1] at which z [m] comes within lift of its low in that window."""
  w = _window(time, t0, t1)
  if not math.isfinite(t1) or w.size < 2:
    return math.nan
  level = z[w].min() + lift
  j = w[int(np.argmax(z[w] <= level))]
  return float(time[j]) if j == w[0] else float(_crossing(time, z, j - 1, level))


def lift_time(time, z, t0, t1, lift) -> float:
  """First time [s] after the low of z [m] in [t0, t1] at which z rises lift above it."""
  w = _window(time, t0, t1)
  if not math.isfinite(t1) or w.size < 2:
    return math.nan
  k = int(np.argmin(z[w]))
  level = z[w[k]] + lift
  later = w[k:][z[w[k:]] > level]
  return float(_crossing(time, z, later[0] - 1, level)) if later.size else math.nan


def stride_events(t0, t1, right, left, time, kin, lift) -> dict:
  """Event times [s] of the right-leg stride [t0, t1] (thesis Fig. 4.1); nan where absent.

  right, left: contact phases of each foot (contact_phases); kin: foot kinematics.
  """
  k = np.nonzero(np.isclose(right[:, 0], t0))[0] if right.size else []
  toe_off = float(right[k[0], 1]) if len(k) and right[k[0], 1] < t1 else math.nan
  stance_end = toe_off if math.isfinite(toe_off) else t1
  ev = {"heel_strike": t0,
        "foot_flat": settle_time(time, kin["toe_z"][:, 1], t0, stance_end, lift),
        "opposite_toe_off": _first_between(left[:, 1], t0, t1),
        "heel_rise": lift_time(time, kin["heel_z"][:, 1], t0, toe_off, lift),
        "opposite_heel_strike": _first_between(left[:, 0], t0, t1),
        "toe_off": toe_off}
  # Feet adjacent: the swinging right foot passes the left one; tibia vertical: then the
  # right shank swings through vertical (Whittle's terminal-swing start).
  ahead = crossings(time, kin["foot_x"][:, 1] - kin["foot_x"][:, 0])
  ev["feet_adjacent"] = _first_between(ahead, toe_off, t1) if math.isfinite(toe_off) else math.nan
  after = max(toe_off, ev["feet_adjacent"]) if math.isfinite(ev["feet_adjacent"]) else toe_off
  ev["tibia_vertical"] = (_first_between(crossings(time, kin["shank"][:, 1]), after, t1)
                          if math.isfinite(after) else math.nan)
  return ev


def cycle_resample(time, signal, t0, t1, n=CYCLE_POINTS) -> np.ndarray:
  """signal (T, ...) linearly resampled at n points from t0 to t1 (0..100 % of the cycle)."""
  signal = np.asarray(signal, np.float64)
  pos = np.interp(np.linspace(t0, t1, n), time, np.arange(len(time), dtype=np.float64))
  i = np.minimum(pos.astype(int), len(time) - 2)
  w = (pos - i).reshape((-1,) + (1,) * (signal.ndim - 1))
  return signal[i] * (1.0 - w) + signal[i + 1] * w


def cycle_stack(time, signal, cycles) -> np.ndarray:
  """(n_cycles, 101, ...) of signal over each [start, end] of cycles."""
  signal = np.asarray(signal, np.float64)
  if len(cycles) == 0:
    return np.zeros((0, CYCLE_POINTS) + signal.shape[1:])
  return np.stack([cycle_resample(time, signal, a, b) for a, b in cycles])


def mean_sd(stack) -> tuple[np.ndarray, np.ndarray]:
  """Mean and sample SD over the first axis (SD 0 for one cycle, nan for none)."""
  stack = np.asarray(stack, np.float64)
  if stack.shape[0] == 0:
    nan = np.full(stack.shape[1:], np.nan)
    return nan, nan.copy()
  sd = stack.std(axis=0, ddof=1) if stack.shape[0] > 1 else np.zeros(stack.shape[1:])
  return stack.mean(axis=0), sd


def joint_angles(qpos, joint_names, side="R") -> dict:
  """Hip, knee and ankle angles [deg] of one leg in the human convention."""
  col = {n: i for i, n in enumerate(joint_names)}
  return {j: ANGLE_SIGN[j] * np.degrees(np.asarray(qpos)[:, col[f"{j}_{side}"]]) for j in JOINTS}


def joint_torques(torque, actuators, side="R") -> dict:
  """Hip, knee and ankle moments [N m] of one leg, Bovi's sign (internal extensor/plantarflexor +)."""
  col = {n: i for i, n in enumerate(actuators)}
  return {j: TORQUE_SIGN[j] * np.asarray(torque)[:, col[f"{j}_{side}"]] for j in JOINTS}


def joint_powers(torque, qvel, joint_names, actuators, side="R") -> dict:
  """Hip, knee and ankle mechanical power tau * qdot [W] of one leg, + = generation."""
  tc = {n: i for i, n in enumerate(actuators)}
  qc = {n: i for i, n in enumerate(joint_names)}
  return {j: np.asarray(torque)[:, tc[f"{j}_{side}"]] * np.asarray(qvel)[:, qc[f"{j}_{side}"]]
          for j in JOINTS}


def human_torque(tau, scale: Scale):
  """Robot torque [N m] -> human-scale moment per kg [N m/kg] (thesis Table 5.1)."""
  return np.asarray(tau) / scale.torque / scale.human_mass


def human_power(power, scale: Scale):
  """Robot joint power [W] -> human-scale power per kg [W/kg] (torque ratio times rate ratio)."""
  return np.asarray(power) / (scale.torque * scale.rate) / scale.human_mass


def electric_proxy(torque, actuators) -> np.ndarray:
  """Sum over the six leg joints of torque^2 [N^2 m^2]: the electric-loss proxy of thesis Fig. 5.9."""
  col = [list(actuators).index(a) for a in LEG_ACTUATORS]
  return np.sum(np.asarray(torque)[:, col] ** 2, axis=1)


def leg_phases(stance) -> list[dict]:
  """Per leg (L, R), boolean masks over the samples of its own phase: "swing", "single"
  (it alone in stance) and "double" (both in stance); stance (T, 2) from the state machine."""
  stance = np.asarray(stance, bool)
  return [{"swing": ~stance[:, i], "single": stance[:, i] & ~stance[:, 1 - i],
           "double": stance[:, i] & stance[:, 1 - i]} for i in range(2)]


def muscle_effort(traj: dict, t_start: float, s_max: float = 1.0, tol: float = 1e-3) -> dict:
  """Where a walk's metabolic energy goes, after t_start (the end of initiation).

  Returns {"muscles": {name: {"energy_share", "time_at_max", "phase_share"}}, "phase_time"}:
  a muscle's share of all muscles' metabolic energy, the share of the time its stimulation
  sits at S_MAX, and, for a leg muscle, its energy share in each phase of its own leg (swing,
  single support, double support); "phase_time" is the share of time each leg phase lasts,
  averaged over the legs.  A cost of transport far above the thesis's is read off here: a
  muscle held at S_MAX through a phase is co-contraction the gait pays for."""
  time = np.asarray(traj["time"], np.float64)
  keep = time >= t_start
  power = np.asarray(traj["muscle_power"], np.float64)[keep]
  stim = np.asarray(traj["stim"], np.float64)[keep]
  stance = np.asarray(traj["stance"], bool)[keep]
  total = float(power.sum())
  share = lambda e: float(e / total) if total > 0 else 0.0

  phases = leg_phases(stance)
  muscles = {}
  for j, name in enumerate(traj["muscles"]):
    e = {"energy_share": share(power[:, j].sum()),
         "time_at_max": float(np.mean(stim[:, j] >= s_max - tol)) if len(stim) else 0.0}
    side = name.rsplit("_", 1)[-1]
    if name.split("_")[0] in LEG_MUSCLES and side in SIDES:
      e["phase_share"] = {ph: share(power[m, j].sum()) for ph, m in phases[SIDES.index(side)].items()}
    muscles[name] = e
  phase_time = {ph: float(np.mean([leg[ph].mean() for leg in phases])) if len(stance) else 0.0
                for ph in ("swing", "single", "double")}
  return {"muscles": muscles, "phase_time": phase_time}


def curve_match(robot_mean, human_mean) -> dict:
  """Pearson correlation and RMSE (units of the curves) of two cycle curves; None if undefined."""
  a, b = np.asarray(robot_mean, np.float64), np.asarray(human_mean, np.float64)
  if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
    return {"correlation": None, "rmse": None}
  rmse = float(np.sqrt(np.mean((a - b) ** 2)))
  if a.std() == 0.0 or b.std() == 0.0:
    return {"correlation": None, "rmse": rmse}
  return {"correlation": float(np.corrcoef(a, b)[0, 1]), "rmse": rmse}


def load_human(path=HUMAN_CSV) -> dict:
  """Bovi 2011 adult natural-speed curves: column name -> (101,) array (units in the CSV header)."""
  with open(path, newline="") as f:
    rows = list(csv.reader(line for line in f if not line.startswith("#")))
  header, data = rows[0], np.array(rows[1:], np.float64)
  return {name: data[:, i] for i, name in enumerate(header)}


def half_cycle_later(curve) -> np.ndarray:
  """The 101-point cycle curve of the other leg of a symmetric gait: shifted by 50 %."""
  c = np.roll(np.asarray(curve)[:-1], (CYCLE_POINTS - 1) // 2)   # 0 % and 100 % are one instant
  return np.append(c, c[0])


def human_curve(human: dict, kind: str, key: str) -> tuple[np.ndarray, np.ndarray]:
  """Human mean and SD of ('angle'|'torque'|'power', joint) or ('grf', 'R'|'L').

  The left-foot vGRF is the right one half a cycle later (symmetric gait).
  """
  if kind == "grf" and key == "L":
    m, s = human_curve(human, "grf", "R")
    return half_cycle_later(m), half_cycle_later(s)
  m, s = HUMAN_COLUMNS[(kind, key)]
  return human[m], human[s]


def _percent(t, t0, t1):
  return (np.asarray(t, np.float64) - t0) / (t1 - t0) * 100.0


CHATTER_SPLIT_HZ = 6.0     # human scale: a stride's torque lives below it (its sixth harmonic)
CHATTER_TOP_HZ = 30.0


def torque_chatter(time, torque, t0: float, scale: Scale) -> np.ndarray:
  """Per actuator column of `torque`, from t0 to the end: the torque's power between 6 and
  30 Hz over its power between 0.2 and 6 Hz (human scale; on the robot divided by its time
  ratio, T_R / T_H).  A walk's torques repeat with its stride, so their power sits below the
  split; a loop that shakes (WALK-MAN's waist and stance hip at 12 Hz, docs/MODELLING.md
  "Reflexes and upper body") puts more above it than below.  NaN where less than a second
  remains.  A plain periodogram of the recorded samples (every rollout.RECORD_EVERY steps, no
  window, no anti-aliasing filter) up to the cut, so a fall's last instants count and some
  of a stride's harmonics leak above the split: the shipped gaits' leg joints read
  0.02-0.23."""
  time = np.asarray(time, np.float64)
  x = np.asarray(torque, np.float64)[time >= t0]
  if x.shape[0] < 2 or time[-1] - t0 < 1.0:
    return np.full(x.shape[1] if x.ndim == 2 else 0, np.nan)
  x = x - x.mean(axis=0)
  f = np.fft.rfftfreq(x.shape[0], float(np.median(np.diff(time))))
  p = np.abs(np.fft.rfft(x, axis=0)) ** 2
  split, top, low = (CHATTER_SPLIT_HZ / scale.time, CHATTER_TOP_HZ / scale.time, 0.2 / scale.time)
  hi = p[(f > split) & (f < top)].sum(axis=0)
  lo = p[(f > low) & (f <= split)].sum(axis=0)
  return hi / np.maximum(lo, 1e-12)


def analyze(traj: dict, kin: dict, settings: Settings, scale: Scale, human: dict | None = None) -> dict:
  """Events, strides, cycle curves and human comparison of one cut trajectory.

  Returns a dict of numpy arrays and numbers (see report.py for the JSON it becomes).
  """
  time = np.asarray(traj["time"], np.float64)
  fz = np.asarray(traj["foot_force"])[:, :, 1]
  phases = {s: contact_phases(time, fz[:, f], settings.threshold, settings.min_contact,
                              settings.min_gap) for f, s in enumerate(SIDES)}
  hs = phases["R"][:, 0] if phases["R"].size else np.zeros(0)
  st = strides(hs, settings.t_init, settings.skip)
  per_stride = [stride_events(a, b, phases["R"], phases["L"], time, kin, settings.lift)
                for a, b in st]
  events = {e: np.array([ev[e] for ev in per_stride], np.float64) for e in EVENTS}
  percent = {e: _percent(v, st[:, 0], st[:, 1]) if len(st) else v for e, v in events.items()}
  heel_x = kin["heel_x"][:, 1]
  com_x = np.asarray(traj["com"])[:, 0]
  res = {
      "settings": settings, "scale": scale,
      "time_analyzed": float(time[-1]) if time.size else 0.0,
      "phases": phases,
      "heel_strikes": {s: phases[s][:, 0] for s in SIDES},
      "toe_offs": {s: phases[s][:, 1] for s in SIDES},
      "strides": st,
      "stride_length": np.interp(st[:, 1], time, heel_x) - np.interp(st[:, 0], time, heel_x),
      "stride_com": np.interp(st[:, 1], time, com_x) - np.interp(st[:, 0], time, com_x),
      "stride_period": st[:, 1] - st[:, 0],
      "events": events,
      "event_percent": percent,
  }
  cycles = st[:settings.n_cycles]
  res["cycles"] = cycles
  res["curves"] = cycle_curves(traj, cycles, scale)
  res["match"] = match_human(res["curves"], human if human is not None else load_human())
  res["summary"] = summarize(res, scale)
  # After initiation and its first half second, where the reflexes take over.
  res["chatter"] = dict(zip(traj["actuators"], torque_chatter(
      time, traj["torque"], settings.t_init + 0.5, scale).tolist())) if "torque" in traj else {}
  return res


def cycle_curves(traj: dict, cycles, scale: Scale) -> dict:
  """Mean and SD over cycles of every curve of the report, keyed (kind, key).

  angle/angle_L [deg], torque [N m/kg human scale], power [W/kg human scale], grf [body
  weights] per foot, metabolic and electric [cycle mean = 1], plus their raw cycle means.
  """
  time = np.asarray(traj["time"], np.float64)
  names, acts = traj["joint_names"], traj["actuators"]
  signals = {}
  for j, v in joint_angles(traj["qpos"], names, "R").items():
    signals[("angle", j)] = v
  for j, v in joint_angles(traj["qpos"], names, "L").items():
    signals[("angle_L", j)] = v
  for j, v in joint_torques(traj["torque"], acts, "R").items():
    signals[("torque", j)] = human_torque(v, scale)
  for j, v in joint_powers(traj["torque"], traj["qvel"], names, acts, "R").items():
    signals[("power", j)] = human_power(v, scale)
  for f, s in enumerate(SIDES):
    signals[("grf", s)] = np.asarray(traj["foot_force"])[:, f, 1] / scale.weight
  curves = {k: mean_sd(cycle_stack(time, v, cycles)) for k, v in signals.items()}
  # Thesis Figs. 5.5 and 5.9: each cycle normalized to its own mean, then averaged.
  for kind, sig in (("metabolic", traj["metabolic_power"]),
                    ("electric", electric_proxy(traj["torque"], acts))):
    stack = cycle_stack(time, sig, cycles)
    level = stack.mean(axis=1) if len(stack) else np.zeros(0)
    curves[(kind, "normalized")] = mean_sd(stack / np.where(level > 0, level, np.nan)[:, None])
    curves[(kind, "cycle_mean")] = mean_sd(level[:, None])
  return curves


def match_human(curves: dict, human: dict) -> dict:
  """Correlation and RMSE of each robot mean curve against Bovi's mean, keyed (kind, joint)."""
  return {(kind, j): curve_match(curves[(kind, j)][0], human_curve(human, kind, j)[0])
          for kind in ("angle", "torque", "power") for j in JOINTS}


def stat(values) -> dict:
  """Mean, sample standard deviation and count of the finite values (None entries are
  skipped); the SD is None for fewer than two values, the mean None for none.  The one
  summary of a sample: strides of a walk here, repeats of a sweep in search/sweep.py."""
  x = np.asarray([v for v in values if v is not None], np.float64)
  x = x[np.isfinite(x)]
  if x.size == 0:
    return {"mean": None, "sd": None, "n": 0}
  return {"mean": float(x.mean()), "sd": float(x.std(ddof=1)) if x.size > 1 else None,
          "n": int(x.size)}


def summarize(res: dict, scale: Scale) -> dict:
  """Mean stride numbers on the robot and the human scale (thesis Table 5.2), event timing
  [% of cycle], and the mean metabolic rate [W] per kg and per kg and m of leg length (the
  robots' stand-in for height)."""
  length, period = stat(res["stride_length"]), stat(res["stride_period"])
  out = {"n_strides": int(len(res["strides"])), "n_cycles": int(len(res["cycles"])),
         "stride_length": length, "stride_period": period,
         "stride_com": stat(res["stride_com"]),
         "event_percent": {e: stat(v[:len(res["cycles"])]) for e, v in res["event_percent"].items()
                           if e != "heel_strike"}}
  ok = length["mean"] is not None
  speed = length["mean"] / period["mean"] if ok else None
  out["stride_speed"] = speed
  out["human_scale"] = {
      "stride_length": length["mean"] / scale.length if ok else None,
      "stride_period": period["mean"] / scale.time if ok else None,
      "stride_speed": speed / scale.speed if ok else None}
  rate = res["curves"][("metabolic", "cycle_mean")][0][0]
  has = bool(np.isfinite(rate))
  out["metabolic_rate"] = float(rate) if has else None
  out["metabolic_per_kg"] = float(rate / scale.mass) if has else None
  out["metabolic_per_kg_m"] = float(rate / (scale.mass * scale.leg_length)) if has else None
  # Metabolic power scales as joint power does (force times speed, m sqrt(l)).
  out["human_scale"]["metabolic_per_kg"] = float(human_power(rate, scale)) if has else None
  return out


def early_stance_knee(tr):
  """(strikes, knee at heel strike, flexion within 0.2 s after it, lowest knee angle within
  0.4 s) averaged over both legs' heel strikes after 4 s of a recorded walk [rad]."""
  t, q, st, names = tr["time"], tr["qpos"], tr["stance"], list(tr["joint_names"])
  n02, n04 = (int(round(w / (t[1] - t[0]))) for w in (0.2, 0.4))
  rows = []
  for i, side in enumerate("LR"):
    k = q[:, names.index(f"knee_{side}")]
    for s in np.where((st[1:, i] == 1) & (st[:-1, i] == 0))[0] + 1:
      if t[s] >= 4.0 and s + n04 < len(t):
        rows.append((k[s], k[s:s + n02].max() - k[s], k[s:s + n04].min()))
  if not rows:
    return None
  a = np.mean(rows, axis=0)
  return len(rows), float(a[0]), float(a[1]), float(a[2])
