"""`make demo`: replay a parameter file for 60 s and show the gait.

Prints distance, average speed, cost of transport, stride length and period, and writes into
the output folder a plot of the right hip, knee and ankle angles over time, an image strip
of one gait cycle and an MP4 of the walk (rendered offscreen), plus the metrics as JSON.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from jaxwalk.analysis import gait as A
from jaxwalk.analysis import render
from jaxwalk.analysis import report as report_mod
from jaxwalk.sim.rollout import rollout


def _plot_angles(traj, path: pathlib.Path, robot_name: str):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  names = traj["joint_names"]
  t = traj["time"]
  fig, axes = plt.subplots(3, 1, figsize=(10, 6), sharex=True)
  for ax, joint in zip(axes, ("hip", "knee", "ankle")):
    for side, color in (("L", "tab:blue"), ("R", "tab:orange")):
      ax.plot(t, np.degrees(traj["qpos"][:, names.index(f"{joint}_{side}")]), color=color,
              lw=0.8, label=f"{joint} {side}")
    ax.set_ylabel(f"{joint} [deg]")
    ax.legend(loc="upper right", fontsize=8)
  axes[0].set_title(f"{robot_name}: joint angles (MuJoCo signs: hip flexion -, knee flexion +, "
                    "ankle dorsiflexion -)")
  axes[-1].set_xlabel("time [s]")
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)


def run_demo(robot, params, out_dir: pathlib.Path, *, duration=60.0, video_seconds=20.0, echo=print):
  out_dir = pathlib.Path(out_dir)
  out_dir.mkdir(parents=True, exist_ok=True)
  walk = rollout(robot, params, duration=duration, record=True)
  res = report_mod.analyze_walk(robot, walk, params, duration=duration)
  m, a, traj = res["metrics"], res["analysis"], res["trajectory"]
  s = a["summary"]
  lines = [f"distance           {m['distance']:.2f} m in {m['time_walked']:.2f} s"
           + (" (fell)" if m["fell"] else " (no fall)"),
           f"average speed      {m['average_speed']:.3f} m/s",
           "cost of transport  " + ("n/a" if m["cost_of_transport"] is None
                                    else f"{m['cost_of_transport']:.2f} J/(m kg)"),
           f"fitness            {m['fitness']:.2f} (stage {m['stage']})"]
  if s["stride_length"]["mean"] is not None:
    pm = lambda st: f"{st['mean']:.3f}" + ("" if st["sd"] is None else f" +- {st['sd']:.3f}")
    lines += [f"stride length      {pm(s['stride_length'])} m ({s['n_strides']} strides)",
              f"stride period      {pm(s['stride_period'])} s"]
  else:
    lines.append("stride length      n/a (fewer than two strides after initiation)")
  for line in lines:
    echo(line)
  _plot_angles(traj, out_dir / "joint_angles.png", robot.name)
  files = ["joint_angles.png"]
  snaps = report_mod.snapshot_times(a)
  if snaps:
    idx = [min(int(round(t / traj["dt"])), len(traj["qpos"]) - 1) for _, t in snaps]
  else:
    idx = np.linspace(0, len(traj["qpos"]) - 1, 9).astype(int).tolist()
  render.strip(robot, traj["qpos"][idx], out_dir / "gait_strip.png", width=240, height=320)
  files.append("gait_strip.png")
  render.video(robot, traj["qpos"], traj["dt"], out_dir / "walk.mp4", max_seconds=video_seconds)
  files.append("walk.mp4")
  summary = {"metrics": m, "stride_length": s["stride_length"], "stride_period": s["stride_period"],
             "n_strides": s["n_strides"]}
  (out_dir / "demo.json").write_text(json.dumps(report_mod._plain(summary), indent=1) + "\n")
  files.append("demo.json")
  echo(f"wrote {', '.join(str(out_dir / f) for f in files)}")
  return summary
