"""Gait analysis report of one parameter set (thesis chapter 5): an HTML page, PNG figures,
snapshots, an MP4 and report.json; and a comparison page of several robots on the human
scale (thesis Figs. 5.22-5.25).

`write_report(robot, params, out_dir)` simulates one recorded walk, analyses it
(analysis.py) and writes out_dir/index.html.  A walk that falls before any gait cycle is
analysed still gets a report that says how many cycles were found.
"""

from __future__ import annotations

import html
import json
import math
import pathlib

import numpy as np

from jaxwalk.analysis import gait as A
from jaxwalk.model.joint_log import COT_COUNTS, ECOT_COUNTS

VIDEO_SECONDS = 20.0
EVENT_LABELS = {"heel_strike": "heel strike", "foot_flat": "foot flat",
                "opposite_toe_off": "opposite toe off", "heel_rise": "heel rise",
                "opposite_heel_strike": "opposite heel strike", "toe_off": "toe off",
                "feet_adjacent": "feet adjacent", "tibia_vertical": "tibia vertical"}
# What each figure of the cycle shows: kind -> (y label, sign of each joint, human convention).
KIND_LABELS = {
    "angle": ("angle [deg]", {"hip": "flexion +", "knee": "flexion +", "ankle": "dorsiflexion +"}),
    "torque": ("moment [N m/kg, human scale]",
               {"hip": "extensor +", "knee": "extensor +", "ankle": "plantarflexor +"}),
    "power": ("power [W/kg, human scale]",
              {"hip": "generation +", "knee": "generation +", "ankle": "generation +"}),
}
ROBOT_COLOR = "tab:blue"
HUMAN_COLOR = "0.45"


# --- Simulation and kinematics -------------------------------------------------------------

def foot_kinematics(robot, qpos: np.ndarray) -> dict:
  """Per-foot heel/toe positions, ankle x [m] and shank angle [rad] of each qpos row.

  Returns analysis.py's kin dict: heel_x, heel_z, toe_z, foot_x, shank, each (T, 2) for
  feet (L, R).  Heel and toe are the mean of the rearmost and frontmost contact sites.
  """
  import mujoco
  m = robot.mj_model
  d = mujoco.MjData(m)
  sites, bodies = [], []
  for side in A.SIDES:
    ids = [i for i in range(m.nsite) if m.site(i).name.startswith(f"contact_{side}_")]
    x = np.array([m.site_pos[i][0] for i in ids])
    sites.append(([i for i, v in zip(ids, x) if v == x.min()], [i for i, v in zip(ids, x) if v == x.max()]))
    bodies.append((m.body(f"shank_{side}").id, m.body(f"foot_{side}").id))
  n = len(qpos)
  out = {k: np.zeros((n, 2)) for k in ("heel_x", "heel_z", "toe_z", "foot_x", "shank")}
  for t, q in enumerate(np.asarray(qpos, np.float64)):
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    for f, ((heel, toe), (shank, foot)) in enumerate(zip(sites, bodies)):
      h = d.site_xpos[heel].mean(axis=0)
      out["heel_x"][t, f], out["heel_z"][t, f] = h[0], h[2]
      out["toe_z"][t, f] = d.site_xpos[toe][:, 2].mean()
      knee, ankle = d.xpos[shank], d.xpos[foot]
      out["foot_x"][t, f] = ankle[0]
      # Shank to vertical, distal end forward + (Bovi's shank angle convention).
      out["shank"][t, f] = math.atan2(ankle[0] - knee[0], knee[2] - ankle[2])
  return out


def simulate_and_analyze(robot, params, *, duration=60.0, skip=2, n_cycles=10) -> dict:
  """One recorded walk and its analysis (see analyze_walk)."""
  from jaxwalk.sim.rollout import rollout
  out = rollout(robot, params, duration=duration, record=True)
  return analyze_walk(robot, out, params, duration=duration, skip=skip, n_cycles=n_cycles)


def analyze_walk(robot, out: dict, params, *, duration, skip=2, n_cycles=10) -> dict:
  """Analysis of a rollout(record=True) result: {'metrics', 'trajectory' (cut at the fall),
  'kin', 'analysis', 'params', 'duration'}."""
  out = dict(out)
  traj = A.cut(out.pop("trajectory"), out["time_walked"])
  kin = foot_kinematics(robot, traj["qpos"])
  res = A.analyze(traj, kin, A.settings_for(robot, skip, n_cycles), A.scale_for(robot))
  return {"metrics": out, "trajectory": traj, "kin": kin, "analysis": res,
          "params": np.asarray(params, np.float64), "duration": duration}


# --- Figures ---------------------------------------------------------------------------------

def _plt():
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  return plt


def _save(fig, path: pathlib.Path, rect=(0, 0, 1, 1)) -> str:
  fig.tight_layout(rect=rect)
  fig.savefig(path, dpi=110)
  _plt().close(fig)
  return path.name


def _band(ax, mean, sd, color, label):
  x = np.arange(A.CYCLE_POINTS)
  if not np.all(np.isfinite(mean)):
    return
  ax.plot(x, mean, color=color, label=label)
  ax.fill_between(x, mean - sd, mean + sd, color=color, alpha=0.2, lw=0)


def _toe_off_lines(ax, res):
  """Dashed lines at the mean toe off of robot and human (end of stance)."""
  ax.axvline(A.HUMAN_EVENTS["toe_off"], color=HUMAN_COLOR, lw=0.8, ls="--")
  to = res["summary"]["event_percent"]["toe_off"]["mean"]
  if to is not None:
    ax.axvline(to, color=ROBOT_COLOR, lw=0.8, ls="--")


def _cycle_axes(ax, title, ylabel):
  ax.set_title(title)
  ax.set_xlabel("gait cycle [%]")
  ax.set_ylabel(ylabel)
  ax.set_xlim(0, 100)
  ax.axhline(0.0, color="0.8", lw=0.5, zorder=0)


def figure_joints(res: dict, human: dict, kind: str, path: pathlib.Path, robot_label="robot") -> str:
  """Right hip/knee/ankle angle, moment or power over the cycle, robot vs human mean +- SD
  (thesis section 5.2)."""
  plt = _plt()
  fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
  ylabel, note = KIND_LABELS[kind]
  for ax, j in zip(axes, A.JOINTS):
    hm, hs = A.human_curve(human, kind, j)
    _band(ax, hm, hs, HUMAN_COLOR, "human (Bovi 2011)")
    _band(ax, *res["curves"][(kind, j)], ROBOT_COLOR, robot_label)
    _toe_off_lines(ax, res)
    _cycle_axes(ax, f"{j} {kind} ({note[j]})", ylabel)
  axes[0].legend(loc="best", fontsize=8)
  return _save(fig, path)


def figure_grf(res: dict, human: dict, path: pathlib.Path) -> str:
  """Vertical ground force per foot over the right-foot cycle in body weights (thesis Fig. 5.10)."""
  plt = _plt()
  fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
  for ax, side in zip(axes, ("R", "L")):
    _band(ax, *A.human_curve(human, "grf", side), HUMAN_COLOR, "human (Bovi 2011)")
    _band(ax, *res["curves"][("grf", side)], ROBOT_COLOR, "robot")
    _toe_off_lines(ax, res)
    _cycle_axes(ax, f"{'right' if side == 'R' else 'left'} foot", "vertical force [body weights]")
  axes[0].legend(loc="best", fontsize=8)
  return _save(fig, path)


def figure_left_right(res: dict, human: dict, path: pathlib.Path) -> str:
  """Left against right hip/knee/ankle angle over one mean cycle (thesis Fig. 5.2)."""
  plt = _plt()
  fig, axes = plt.subplots(1, 3, figsize=(13, 4.0))
  for ax, j in zip(axes, A.JOINTS):
    hm, _ = A.human_curve(human, "angle", j)
    ax.plot(hm, A.half_cycle_later(hm), color=HUMAN_COLOR, label="human (left = right 50 % later)")
    r, l = res["curves"][("angle", j)][0], res["curves"][("angle_L", j)][0]
    if np.all(np.isfinite(r)):
      ax.plot(r, l, color=ROBOT_COLOR, label="robot")
      ax.plot(r[0], l[0], "o", color=ROBOT_COLOR)     # right heel strike
    ax.set_title(f"{j} angle [deg]")
    ax.set_xlabel("right")
    ax.set_ylabel("left")
    ax.set_aspect("equal", adjustable="datalim")
  axes[0].legend(loc="best", fontsize=8)
  return _save(fig, path)


def figure_energy(res: dict, path: pathlib.Path) -> str:
  """Metabolic power and the electric proxy sum of T^2 over the six leg joints, each over its
  cycle mean (thesis Figs. 5.5 and 5.9)."""
  plt = _plt()
  fig, ax = plt.subplots(figsize=(7, 3.6))
  _band(ax, *res["curves"][("metabolic", "normalized")], "tab:red", "metabolic power")
  _band(ax, *res["curves"][("electric", "normalized")], "tab:green", "sum of leg torques squared")
  _cycle_axes(ax, "energy over the cycle", "over its cycle mean [-]")
  ax.axhline(1.0, color="0.6", lw=0.5, ls="--")
  if ax.get_legend_handles_labels()[0]:
    ax.legend(loc="best", fontsize=8)
  else:
    ax.text(50, 1.0, "no complete gait cycle", ha="center", va="bottom")
  return _save(fig, path)


def figure_strides(res: dict, path: pathlib.Path) -> str:
  """Stride length and period of every analysed stride (section 5.2)."""
  plt = _plt()
  fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
  start = res["strides"][:, 0] if len(res["strides"]) else np.zeros(0)
  axes[0].plot(start, res["stride_length"], "o-", color=ROBOT_COLOR, label="heel to heel")
  axes[0].plot(start, res["stride_com"], "x", color="tab:orange", label="COM travel")
  axes[0].set_ylabel("stride length [m]")
  axes[0].legend(loc="best", fontsize=8)
  axes[1].plot(start, res["stride_period"], "o-", color=ROBOT_COLOR)
  axes[1].set_ylabel("stride period [s]")
  for ax in axes:
    ax.set_xlabel("right heel strike [s]")
  return _save(fig, path)


def strides_window(traj: dict, res: dict, span: float | None = 3.0) -> tuple[float, float]:
  """The first analysed strides, else the walk's last `span` seconds (None: all of it): a walk
  that falls shows what its joints asked for and got just before."""
  t, cyc = traj["time"], res["cycles"]
  if len(cyc):
    return float(cyc[0, 0] - 0.3), float(cyc[min(2, len(cyc) - 1), 1] + 0.3)
  return float(t[0] if span is None else max(t[0], t[-1] - span)), float(t[-1])


def figure_timeline(traj: dict, res: dict, scale: A.Scale, path: pathlib.Path) -> str:
  """Vertical force of each foot over time with the detected events (thesis Fig. 4.1)."""
  plt = _plt()
  fig, ax = plt.subplots(figsize=(12, 3.4))
  t = traj["time"]
  lo, hi = strides_window(traj, res, span=None)
  w = (t >= lo) & (t <= hi)
  for f, (side, color) in enumerate((("L", "tab:orange"), ("R", ROBOT_COLOR))):
    ax.plot(t[w], traj["foot_force"][w, f, 1] / scale.weight, color=color, label=f"{side} foot")
  for k, e in enumerate(A.EVENTS):
    v = res["events"][e]
    v = v[(v >= lo) & (v <= hi)]
    ax.plot(v, np.full(v.shape, 1.35 + 0.06 * k), "|", ms=10, label=EVENT_LABELS[e])
  ax.set_xlim(lo, hi)
  ax.set_ylim(-0.05, 1.9)      # impact spikes beyond this would flatten the stance curves
  ax.set_xlabel("time [s]")
  ax.set_ylabel("vertical force [body weights]")
  ax.legend(loc="upper left", fontsize=7, ncol=5)
  return _save(fig, path)


def figure_actuators(traj: dict, res: dict, torque_limit, path: pathlib.Path) -> str:
  """Per actuated joint of the right leg and the trunk: the controller's torque reference
  (muscles and soft limit, clipped at the rating), the torque the actuator delivered, the
  hardware-stop torque and the rating (issue 20: every torque through the actuator)."""
  plt = _plt()
  names = [n for n in traj["actuators"] if n.endswith("_R") or n == "trunk"]
  fig, axes = plt.subplots(len(names), 1, figsize=(12, 1.9 * len(names) + 0.6), sharex=True,
                           squeeze=False)
  t = traj["time"]
  lo, hi = strides_window(traj, res)
  w = (t >= lo) & (t <= hi)
  for ax, name in zip(axes[:, 0], names):
    j = traj["actuators"].index(name)
    lim = float(torque_limit[j])
    ax.plot(t[w], traj["torque_ref"][w, j], color="tab:orange", lw=1.0, ls="--", label="reference")
    ax.plot(t[w], traj["torque"][w, j], color=ROBOT_COLOR, lw=1.0, label="actuator")
    if np.any(traj["limit_torque"][w, j] != 0):
      ax.plot(t[w], traj["limit_torque"][w, j], color="tab:red", lw=1.0, label="hardware stop")
    for v in (-lim, lim):
      ax.axhline(v, color="0.5", lw=0.6, ls=":")
    ax.set_ylabel(f"{name} [Nm]")
    ax.text(1.0, 1.0, f"rating {lim:g} Nm", transform=ax.transAxes, ha="right", va="bottom",
            fontsize=7, color="0.4")
  axes[0, 0].legend(loc="upper left", fontsize=7, ncol=3)
  axes[-1, 0].set_xlim(lo, hi)
  axes[-1, 0].set_xlabel("time [s]")
  return _save(fig, path)


# --- Pictures -------------------------------------------------------------------------------

def snapshot_times(res: dict) -> list[tuple[str, float]]:
  """(event, time [s]) of the first analysed cycle's events and its closing heel strike."""
  if not len(res["cycles"]):
    return []
  rows = [(e, float(res["events"][e][0])) for e in A.EVENTS]
  rows.append(("heel_strike", float(res["cycles"][0, 1])))
  return sorted([r for r in rows if math.isfinite(r[1])], key=lambda r: r[1])


def _attempt(what: str, make, notes: list) -> bool:
  """Run make(); on failure add a one-line note instead (a report never dies for a picture)."""
  try:
    make()
    return True
  except Exception as e:  # noqa: BLE001 -- no renderer or encoder: the report goes on without
    notes.append(f"{what} not rendered: {str(e).splitlines()[0] if str(e) else type(e).__name__}")
    return False


def _pictures(robot, traj, res, out_dir: pathlib.Path, video: bool) -> dict:
  """Snapshots at the events of one cycle (thesis Fig. 5.3) and an MP4 of the walk."""
  from jaxwalk.analysis import render
  pics = {"snapshots": None, "snapshot_events": [], "video": None, "notes": []}
  shots = snapshot_times(res)
  t, qpos = traj["time"], np.asarray(traj["qpos"], np.float64)
  if shots:
    rows = [int(np.argmin(np.abs(t - s))) for _, s in shots]
    if _attempt("snapshots", lambda: render.strip(robot, qpos[rows], out_dir / "snapshots.png"),
                pics["notes"]):
      t0, period = res["cycles"][0, 0], res["cycles"][0, 1] - res["cycles"][0, 0]
      pics["snapshots"] = "snapshots.png"
      pics["snapshot_events"] = [(EVENT_LABELS[e], 100.0 * (s - t0) / period) for e, s in shots]
  if video and len(t) > 1 and _attempt(
      "video", lambda: render.video(robot, qpos, traj["dt"], out_dir / "walk.mp4",
                                    max_seconds=VIDEO_SECONDS), pics["notes"]):
    pics["video"] = "walk.mp4"
  return pics


# --- JSON -------------------------------------------------------------------------------------

def _plain(x):
  """JSON-ready copy: numpy to lists, nan and inf to None, tuple keys joined by '/'."""
  if isinstance(x, dict):
    return {("/".join(k) if isinstance(k, tuple) else str(k)): _plain(v) for k, v in x.items()}
  if isinstance(x, (list, tuple)):
    return [_plain(v) for v in x]
  if isinstance(x, np.ndarray):
    return _plain(x.tolist())
  if isinstance(x, (np.floating, float)):
    return float(x) if math.isfinite(x) else None
  if isinstance(x, (np.integer, np.bool_)):
    return x.item()
  return x


def report_data(robot, params, metrics: dict, res: dict, *, duration: float, title: str) -> dict:
  """Everything report.json holds: metrics, strides, human-scale numbers, curve matches."""
  from jaxwalk.assembly.params import to_named
  scale = res["scale"]
  s = res["summary"]
  stride_rows = []
  for k, (a, b) in enumerate(res["strides"]):
    stride_rows.append({"start": a, "end": b, "period": res["stride_period"][k],
                        "length": res["stride_length"][k], "com_travel": res["stride_com"][k],
                        "averaged": k < len(res["cycles"]),
                        "events_percent": {e: res["event_percent"][e][k] for e in A.EVENTS}})
  speed = metrics.get("average_speed")
  curves = {f"{kind}/{key}": {"mean": m, "sd": sd} for (kind, key), (m, sd) in res["curves"].items()}
  return _plain({
      "title": title, "robot": robot.name, "duration": duration,
      "params": to_named(params),
      "metrics": metrics,
      "settings": res["settings"]._asdict(), "scale": scale._asdict(),
      "time_analyzed": res["time_analyzed"],
      "n_strides": s["n_strides"], "n_cycles": s["n_cycles"],
      "strides": stride_rows,
      "stride_length": s["stride_length"], "stride_period": s["stride_period"],
      "stride_com_travel": s["stride_com"], "stride_speed": s["stride_speed"],
      # Thesis Table 5.2: V_H = V_R / ratios.speed, L_H = L_R / ratios.length, T_H = T_R / ratios.time.
      "human_scale": dict(s["human_scale"], average_speed=speed / scale.speed if speed is not None else None),
      "event_percent": s["event_percent"], "human_event_percent": A.HUMAN_EVENTS,
      "match": {kind: {j: res["match"][(kind, j)] for j in A.JOINTS} for kind in ("angle", "torque", "power")},
      "torques": metrics.get("torques"),
      "torque_chatter": res.get("chatter", {}),
      "joints": metrics.get("joints"),
      "energy": {"cost_of_transport": metrics.get("cost_of_transport"),
                 "cost_of_transport_counts": COT_COUNTS,
                 "electrical_cost_of_transport": metrics.get("electrical_cost_of_transport"),
                 "electrical_cost_of_transport_counts": ECOT_COUNTS,
                 "metabolic_rate_w": s["metabolic_rate"],
                 "metabolic_per_kg": s["metabolic_per_kg"],
                 "metabolic_per_kg_m": s["metabolic_per_kg_m"]},
      "curves": curves,
      "conventions": {
          "angle": "deg; hip = -q_hip (thigh to pelvis), knee = q_knee, ankle = -q_ankle; "
                   "flexion and dorsiflexion +",
          "torque": "N m/kg on the human scale: tau_R / ratios.torque / human mass (80 kg); "
                    "hip +tau, knee -tau, ankle +tau",
          "power": "W/kg on the human scale: tau_R qdot_R / (ratios.torque ratios.rate) / human mass; "
                   "generation +",
          "grf": "body weights of the robot",
          "human": "Bovi et al. 2011, adults, natural speed; ankle angle +20 deg (SCONE offset); "
                   "Bovi's hip angle includes about 9 deg of anterior pelvic tilt",
          "events": "heel strike / toe off: vertical foot force through the stance threshold; "
                    "event percentages over the averaged cycles"},
  })


def summary_lines(data: dict) -> list[str]:
  """Plain-text key numbers of a report.json dict, for a terminal."""
  hs = data["human_scale"]
  lines = [f"{data['title']}: {data['n_strides']} strides, {data['n_cycles']} of "
           f"{data['settings']['n_cycles']} cycles averaged; walked {data['metrics']['time_walked']:.2f} s"
           f"{' (fell)' if data['metrics']['fell'] else ''}"]
  if data["stride_length"]["mean"] is not None:
    lines.append(f"stride {data['stride_length']['mean']:.3f} m in {data['stride_period']['mean']:.3f} s; "
                 f"human scale {hs['stride_length']:.2f} m in {hs['stride_period']:.2f} s")
  for j in A.JOINTS:
    m = data["match"]["angle"][j]
    if m["rmse"] is not None:
      r = "-" if m["correlation"] is None else f"{m['correlation']:.2f}"
      lines.append(f"{j} angle vs human: correlation {r}, RMSE {m['rmse']:.1f} deg")
  ch = {k: v for k, v in (data.get("torque_chatter") or {}).items() if v is not None}
  if ch:
    lines.append("torque chatter (power 6-30 Hz / 0.2-6 Hz, human scale): "
                 + ", ".join(f"{k} {v:.2f}" for k, v in ch.items()))
  e = data["energy"]
  if e.get("cost_of_transport") is not None:
    ecot = e.get("electrical_cost_of_transport")
    lines.append(f"CoT {e['cost_of_transport']:.2f} J/(m kg) ({COT_COUNTS}); electrical CoT "
                 + (f"{ecot:.2f}" if ecot is not None else "-") + f" J/(m kg) ({ECOT_COUNTS})")
  return lines


# --- HTML -------------------------------------------------------------------------------------

_CSS = ("body{font-family:sans-serif;max-width:1400px;margin:1em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 8px;"
        "text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}"
        "img{max-width:100%}.warn{color:#a00;font-weight:bold}.note{color:#555;font-size:90%}")


def _fmt(x, digits=3) -> str:
  """A number for the page: `digits` significant digits, a dash for none."""
  if x is None or (isinstance(x, float) and not math.isfinite(x)):
    return "&ndash;"
  if isinstance(x, (bool, np.bool_)):
    return "yes" if x else "no"
  if isinstance(x, (int, np.integer)):
    return str(int(x))
  return "0" if abs(x) < 5e-7 else f"{x:.{digits}g}"


def _pm(stat: dict, digits=3) -> str:
  """mean +- SD of an analysis stat dict."""
  if stat["mean"] is None:
    return "&ndash;"
  return f"{_fmt(stat['mean'], digits)} &plusmn; {_fmt(stat['sd'], 2)}"


def _table(header, rows) -> str:
  head = "".join(f"<th>{h}</th>" for h in header)
  body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
  return f"<table><tr>{head}</tr>{body}</table>"


def _img(name, caption) -> str:
  return (f'<figure><img src="{html.escape(name)}" alt="{html.escape(caption)}">'
          f'<figcaption class="note">{caption}</figcaption></figure>')


def _page(title, body) -> str:
  return (f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
          f"<style>{_CSS}</style></head><body>\n<h1>{html.escape(title)}</h1>\n{body}\n</body></html>\n")


def cycles_sentence(data: dict) -> str:
  """How many strides and cycles were found, and why there are fewer than wanted."""
  st = data["settings"]
  n, m, want = data["n_strides"], data["n_cycles"], st["n_cycles"]
  walked = data["metrics"]["time_walked"]
  fell = data["metrics"]["fell"]
  text = (f"{n} complete stride{'s' if n != 1 else ''} found after the {st['t_init']:g} s "
          f"initiation (the first {st['skip']} left out); {m} gait cycle{'s' if m != 1 else ''} "
          f"averaged ({want} wanted).")
  if m < want:
    why = f"the robot fell after {walked:.2f} s" if fell else f"the walk lasted {walked:.2f} s"
    return f'<p class="warn">Only {m} of {want} gait cycles: {why}. {text}</p>'
  return f"<p>{text}</p>"


def _key_numbers(data: dict) -> str:
  m, s, hs = data["metrics"], data, data["human_scale"]
  rows = [
      ("time walked [s]", _fmt(m["time_walked"]), "&ndash;", "&ndash;"),
      ("fell", _fmt(m["fell"]), "&ndash;", "&ndash;"),
      ("distance [m]", _fmt(m["distance"]), "&ndash;", "&ndash;"),
      ("average speed after initiation [m/s]", _fmt(m["average_speed"]), _fmt(hs["average_speed"]),
       _fmt(A.HUMAN_GAIT["speed"])),
      ("stride length [m]", _pm(s["stride_length"]), _fmt(hs["stride_length"]),
       _pm(A.HUMAN_GAIT["stride_length"])),
      ("stride period [s]", _pm(s["stride_period"]), _fmt(hs["stride_period"]),
       _pm(A.HUMAN_GAIT["stride_period"])),
      ("stride length / period [m/s]", _fmt(s["stride_speed"]), _fmt(hs["stride_speed"]), "&ndash;"),
      ("COM travel per stride [m]", _pm(s["stride_com_travel"]), "&ndash;", "&ndash;"),
      # Energy over distance and mass scales as l m / (l m): the same on both scales.
      (f"cost of transport [J/(m kg)]: {COT_COUNTS}", _fmt(data["energy"]["cost_of_transport"]),
       _fmt(data["energy"]["cost_of_transport"]), "&ndash;"),
      (f"electrical cost of transport [J/(m kg)]: {ECOT_COUNTS}",
       _fmt(data["energy"].get("electrical_cost_of_transport")), "&ndash;", "&ndash;"),
      ("metabolic rate [W/kg]", _fmt(data["energy"]["metabolic_per_kg"]), _fmt(hs["metabolic_per_kg"]),
       "&ndash;"),
      ("metabolic rate / leg length [W/(kg m)]", _fmt(data["energy"]["metabolic_per_kg_m"]),
       "&ndash;", "&ndash;"),
      ("fitness (stage)", f"{_fmt(m['fitness'])} ({m['stage']})", "&ndash;", "&ndash;"),
  ]
  return _table(["", "robot", "human scale", "human (Bovi 2011)"], rows)


def _joint_table(data: dict) -> str:
  """Per actuated joint what it went through while walking (rollout.joint_dict)."""
  joints = data.get("joints") or {}
  chatter = data.get("torque_chatter") or {}
  pct = lambda v: "&ndash;" if v is None else f"{100 * v:.1f} %"
  ratio = lambda v: "&ndash;" if v is None else f"{v:.2f}"
  rows = [(name, pct(j["soft_share"]), pct(j["stop_share"]),
           f"{_fmt(j['peak_stop_torque'])} / {_fmt(j['torque_limit'])}", _fmt(j["peak_soft_torque"]),
           pct(j["saturation_share"]), pct(j["torque_limit_share"]),
           f"{_fmt(j['peak_speed'])} / {_fmt(j['speed_limit'])}", pct(j["off_actuator_share"]),
           ratio(chatter.get(name)))
          for name, j in joints.items()]
  return _table(["joint", "on soft limit", "on hardware stop", "peak stop / rating [Nm]",
                 "peak soft limit [Nm]", "at supply voltage", "at torque limit",
                 "peak speed / no-load speed [rad/s]", "torque impulse not from the actuator",
                 "torque chatter (6-30 Hz / 0.2-6 Hz power, human scale)"], rows)


def _event_table(data: dict) -> str:
  rows = []
  for e in A.EVENTS[1:]:
    h = A.HUMAN_EVENTS.get(e)
    rows.append((EVENT_LABELS[e], _pm(data["event_percent"][e], 3), _fmt(h)))
  return _table(["event", "robot [% of cycle]", "human [% of cycle]"], rows)


def _match_table(data: dict) -> str:
  rows = []
  for kind, unit in (("angle", "deg"), ("torque", "N m/kg"), ("power", "W/kg")):
    for j in A.JOINTS:
      mt = data["match"][kind][j]
      rows.append((f"{j} {kind}", _fmt(mt["correlation"]), f"{_fmt(mt['rmse'])} {unit}"))
  return _table(["robot mean vs human mean", "correlation", "RMSE"], rows)


def report_html(data: dict, figs: dict, pics: dict, *, compare_link: str | None = None) -> str:
  """The static report page (relative links to the PNGs, MP4 and report.json)."""
  b = [f"<p>Robot <b>{html.escape(data['robot'])}</b>, {data['duration']:g} s simulated. "
       f"Numbers: <a href='report.json'>report.json</a>.</p>", cycles_sentence(data)]
  if compare_link:
    b.append(f"<p><a href='{compare_link}'>Comparison with the other parameter sets on the "
             "human scale</a></p>")
  b += [f"<p class='warn'>{html.escape(n)}</p>" for n in pics["notes"]]
  b.append("<h2>Key numbers</h2>" + _key_numbers(data) + "<p class='note'>Human scale: speed / "
           "ratios.speed, length / ratios.length, period / ratios.time (thesis Table 5.2, docs/model.md "
           "&sect;12), metabolic power / (ratios.torque ratios.rate) per 80 kg; the human model has "
           "a 1 m leg and 80 kg.  Bovi's adults: 1.71 m tall, 68.5 kg.</p>")
  if data.get("joints"):
    b.append("<h2>Joints and actuators</h2><p class='note'>Shares of the walking time after "
             f"initiation; torques variant {html.escape(str(data.get('torques')))} "
             "(docs/MODELLING.md \"Torques\").</p>" + _joint_table(data)
             + _img(figs["actuators"], "Torque reference of the controller (muscles and soft "
                    "limit, clipped at the rating), torque the actuator delivered and hardware-stop "
                    "torque, right leg and trunk, over the first analysed strides (a walk that falls: "
                    "its last 3 s); dotted: the rating."))
  b.append("<h2>1. Gait events and strides</h2>" + _img(figs["timeline"], "Vertical foot forces and "
           "the detected events of the first analysed strides (thesis Fig. 4.1).") + _event_table(data)
           + _img(figs["strides"], "Stride length (right heel to right heel) and period per analysed stride."))
  b.append("<h2>2. Gait-cycle curves of the right leg</h2><p class='note'>Mean &plusmn; 1 SD over "
           f"{data['n_cycles']} cycles from right heel strike; human: Bovi et al. 2011 adults at natural "
           "speed, mean &plusmn; 1 SD (ankle angle +20&deg;, see the human-gait README).</p>"
           + _img(figs["angle"], "Joint angles (thesis section 5.2).") + _match_table(data)
           + _img(figs["torque"], "Joint moments on the human scale: robot torque / (l m) / 80 kg (thesis "
                  "Table 5.1).")
           + _img(figs["power"], "Joint power torque &times; angular velocity on the human scale, "
                  "/ (ratios.torque ratios.rate) / 80 kg.")
           + _img(figs["grf"], "Vertical ground force per foot in body weights (thesis Fig. 5.10).")
           + _img(figs["left_right"], "Left against right joint angles over the mean cycle (thesis Fig. 5.2); "
                  "the dot is the right heel strike."))
  b.append("<h2>3. Energy</h2>" + _img(figs["energy"], "Metabolic power and the electric proxy "
           "&Sigma; T&sup2; over the six leg joints, each over its cycle mean (thesis Figs. 5.5, 5.9).")
           + f"<p>Cost of transport {_fmt(data['energy']['cost_of_transport'])} J/(m kg); mean metabolic "
           f"power over the cycles {_fmt(data['energy']['metabolic_rate_w'])} W.</p>")
  pic = ""
  if pics["snapshots"]:
    labels = ", ".join(f"{html.escape(l)} ({p:.0f} %)" for l, p in pics["snapshot_events"])
    pic += _img(pics["snapshots"], f"One gait cycle at its events (thesis Fig. 5.3): {labels}.")
  elif not data["n_cycles"]:
    pic += "<p>No complete gait cycle to take snapshots of.</p>"
  if pics["video"]:
    pic += (f"<video controls width='640' src='{pics['video']}'></video><p class='note'>The first "
            f"{VIDEO_SECONDS:g} s of the walk.</p>")
  b.append("<h2>4. Pictures</h2>" + pic)
  conv = "".join(f"<li><b>{k}</b>: {html.escape(v)}</li>" for k, v in data["conventions"].items())
  b.append(f"<h2>Conventions</h2><ul>{conv}</ul>")
  return _page(data["title"], "\n".join(b))


# --- Entry points -----------------------------------------------------------------------------

def _figures(traj, res, out_dir: pathlib.Path, human: dict, torque_limit) -> dict:
  figs = {kind: figure_joints(res, human, kind, out_dir / f"{kind}s.png")
          for kind in ("angle", "torque", "power")}
  figs["grf"] = figure_grf(res, human, out_dir / "grf.png")
  figs["left_right"] = figure_left_right(res, human, out_dir / "left_right.png")
  figs["energy"] = figure_energy(res, out_dir / "energy.png")
  figs["strides"] = figure_strides(res, out_dir / "strides.png")
  figs["timeline"] = figure_timeline(traj, res, res["scale"], out_dir / "timeline.png")
  figs["actuators"] = figure_actuators(traj, res, torque_limit, out_dir / "actuators.png")
  return figs


def write_report(robot, params, out_dir, *, duration=60.0, title: str = "", video: bool = True,
                 skip: int = 2, n_cycles: int = 10) -> pathlib.Path:
  """Simulate, analyse and write out_dir/index.html with its figures and report.json.
  Returns the index.html path.  (Several walks side by side: write_comparison.)"""
  run = simulate_and_analyze(robot, np.asarray(params, np.float64), duration=duration, skip=skip,
                             n_cycles=n_cycles)
  return write_walk_report(robot, run, out_dir, title=title, video=video)


def write_walk_report(robot, run: dict, out_dir, *, title: str = "", video: bool = True,
                      compare: list | None = None) -> pathlib.Path:
  """write_report for an analysed walk (analyze_walk); compare: (label, Robot, run) rows."""
  out_dir = pathlib.Path(out_dir)
  out_dir.mkdir(parents=True, exist_ok=True)
  title = title or f"{robot.name}: gait analysis"
  traj, res = run["trajectory"], run["analysis"]
  human = A.load_human()
  data = report_data(robot, run["params"], run["metrics"], res, duration=run["duration"], title=title)
  figs = _figures(traj, res, out_dir, human, robot.torque_limit)
  pics = _pictures(robot, traj, res, out_dir, video)
  link = None
  if compare:
    page = _write_comparison_page([(title, robot, run)] + list(compare), out_dir / "compare", human)
    link = page.relative_to(out_dir).as_posix()
  (out_dir / "report.json").write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
  path = out_dir / "index.html"
  path.write_text(report_html(data, figs, pics, compare_link=link))
  return path


def figure_compare(rows, human: dict, kind: str, path: pathlib.Path) -> str:
  """Each robot's right-leg mean curve on the human scale beside the human band
  (thesis Figs. 5.22-5.25)."""
  plt = _plt()
  # A comparison of sweeps has a curve per target speed (17 for three sweeps): past the
  # default cycle's 10 colours curves would share one, and past a few labels the legend
  # hides the curves, so it goes under the panels.
  many = len(rows) > 5
  legend_lines = -(-(len(rows) + 1) // 3) if many else 0
  height = 3.8 + 0.2 * legend_lines
  fig, axes = plt.subplots(1, 3, figsize=(13, height))
  ylabel, note = KIND_LABELS[kind]
  colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
  if len(rows) > len(colors):
    colors = [plt.get_cmap("tab20")(k % 20) for k in range(20)]
  for ax, j in zip(axes, A.JOINTS):
    _band(ax, *A.human_curve(human, kind, j), HUMAN_COLOR, "human (Bovi 2011)")
    for k, (label, _, run) in enumerate(rows):
      mean = run["analysis"]["curves"][(kind, j)][0]
      if np.all(np.isfinite(mean)):
        ax.plot(np.arange(A.CYCLE_POINTS), mean, color=colors[k % len(colors)], label=label)
    _cycle_axes(ax, f"{j} {kind} ({note[j]})", ylabel)
  if not many:
    axes[0].legend(loc="best", fontsize=8)
    return _save(fig, path)
  fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=7,
             frameon=False)
  return _save(fig, path, rect=(0, (0.2 * legend_lines + 0.1) / height, 1, 1))


def figure_compare_metabolic(rows, path: pathlib.Path) -> str:
  """Mean metabolic rate per kg and per kg and m of leg length of each robot (thesis Figs. 5.22-5.25)."""
  plt = _plt()
  fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
  labels = [label for label, _, _ in rows]
  for ax, key, unit in ((axes[0], "metabolic_per_kg", "W/kg"),
                        (axes[1], "metabolic_per_kg_m", "W/(kg m)")):
    vals = [run["analysis"]["summary"][key] for _, _, run in rows]
    ax.bar(range(len(rows)), [v if v is not None else 0.0 for v in vals], color=ROBOT_COLOR)
    ax.set_xticks(range(len(rows)), labels, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(f"metabolic rate [{unit}]")
  return _save(fig, path)


def _write_comparison_page(rows, out_dir: pathlib.Path, human: dict,
                           sweeps: list | None = None) -> pathlib.Path:
  """sweeps: (label, summary.json data) of the finished sweeps among the entries, drawn
  together on the human scale (thesis Fig. 5.26b/d/f)."""
  out_dir = pathlib.Path(out_dir)
  out_dir.mkdir(parents=True, exist_ok=True)
  figs = {kind: figure_compare(rows, human, kind, out_dir / f"compare_{kind}s.png")
          for kind in ("angle", "torque", "power")}
  figs["metabolic"] = figure_compare_metabolic(rows, out_dir / "compare_metabolic.png")
  sweep_fig = ""
  if sweeps:
    from jaxwalk.search.sweep import plot_compare
    name = plot_compare(sweeps, out_dir / "sweeps_human_scale.png").name
    sweep_fig = _img(name, "The sweeps on the human scale (thesis Fig. 5.26b/d/f): achieved speed, "
                           "stride length and period against the target speed, mean &plusmn; SD over "
                           "each speed's repeats, from each sweep's summary.json.")
  table, entries = [], []
  for label, robot, run in rows:
    d = report_data(robot, run["params"], run["metrics"], run["analysis"],
                    duration=run["duration"], title=label)
    entries.append(d)
    hs, corr = d["human_scale"], d["match"]["angle"]
    table.append((html.escape(label), html.escape(robot.name), _fmt(d["n_cycles"]),
                  _fmt(d["metrics"]["average_speed"]), _fmt(hs["average_speed"]),
                  _fmt(hs["stride_length"]), _fmt(hs["stride_period"]),
                  _fmt(d["energy"]["cost_of_transport"]), _fmt(d["energy"]["metabolic_per_kg"]),
                  _fmt(d["energy"]["metabolic_per_kg_m"]), _fmt(hs["metabolic_per_kg"]),
                  " / ".join(_fmt(corr[j]["correlation"], 2) for j in A.JOINTS)))
  hum = A.HUMAN_GAIT
  table.append(("human (Bovi 2011)", "&ndash;", "&ndash;", _fmt(hum["speed"]), _fmt(hum["speed"]),
                _fmt(hum["stride_length"]["mean"]), _fmt(hum["stride_period"]["mean"])) + ("&ndash;",) * 5)
  header = ["entry", "robot", "cycles", "speed [m/s]", "speed, human scale [m/s]",
            "stride, human scale [m]", "period, human scale [s]", "CoT [J/(m kg)]",
            "metabolic [W/kg]", "metabolic [W/(kg m)]", "metabolic, human scale [W/kg]",
            "angle correlation hip / knee / ankle"]
  body = (_table(header, table)
          + "<p class='note'>Human scale: thesis Table 5.2; curves of the right leg, mean over each "
            "entry's cycles; human: Bovi et al. 2011 adults, mean &plusmn; 1 SD.</p>"
          + _img(figs["angle"], "Joint angles.")
          + _img(figs["torque"], "Joint moments over the torque ratio l m and 80 kg (thesis Table 5.1).")
          + _img(figs["power"], "Joint powers on the human scale.")
          + _img(figs["metabolic"], "Metabolic rate per kg and per kg and m of leg length (the "
                 "robots' stand-in for height).")
          + sweep_fig
          + "<p>Numbers: <a href='comparison.json'>comparison.json</a>.</p>")
  (out_dir / "comparison.json").write_text(json.dumps(entries, indent=1, allow_nan=False) + "\n")
  path = out_dir / "index.html"
  path.write_text(_page("Gait comparison on the human scale", body))
  return path


def write_comparison(entries: list, out_dir, *, duration=60.0, skip: int = 2,
                     n_cycles: int = 10, sweeps: list | None = None) -> pathlib.Path:
  """Simulate each (label, Robot, params) entry and write out_dir/index.html comparing them
  with each other and with human gait on the human scale (and the finished sweeps `sweeps`,
  see _write_comparison_page).  Returns the index.html path."""
  rows = [(label, robot, simulate_and_analyze(robot, np.asarray(p, np.float64), duration=duration,
                                              skip=skip, n_cycles=n_cycles))
          for label, robot, p in entries]
  return _write_comparison_page(rows, out_dir, A.load_human(), sweeps)
