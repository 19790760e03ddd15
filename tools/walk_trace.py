"""A recorded walk in numbers: where each muscle's energy goes and how it is stimulated.

    python tools/walk_trace.py ROBOT PARAMS [--duration 20] [--start 2] [--end T] [--trace]

Per muscle, over start..end (default: after initiation to the end of the walk or the fall):
its share of all muscles' metabolic energy, in each phase of its leg (swing, single, double
support) its energy share and the share of that phase's time its stimulation sits at S_MAX,
and how often a second it switches from one bound (S_MIN or S_MAX) to the other (counted on
the 5 ms record).  --trace adds every 50 ms (--every) the joint angles, each leg's state and foot
load, and the stimulations.  The figures of docs/MODELLING.md ("Where the cost of transport
goes") and of robots/*/params/README.md come from this script.

Not a jaxwalk command: a model developer's diagnostic behind the figures quoted in
robots/*/params/README.md and docs/MODELLING.md; `jaxwalk report` is the user's gait analysis.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from jaxwalk.analysis import gait as analysis  # noqa: E402
from jaxwalk.sim import rollout as R  # noqa: E402
from jaxwalk.assembly.params import load_params_file  # noqa: E402
from jaxwalk.sim.robot import load_robot  # noqa: E402

PHASES = ("swing", "single", "double")


def switches_per_second(stim, s_min, s_max, seconds, tol=1e-3):
  """Bound-to-bound switches of one stimulation signal per second."""
  level = np.where(stim >= s_max - tol, 1, np.where(stim <= s_min + tol, -1, 0))
  level = level[level != 0]
  return np.count_nonzero(np.diff(level)) / seconds if seconds > 0 else 0.0


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  ap.add_argument("robot")
  ap.add_argument("params")
  ap.add_argument("--duration", type=float, default=20.0)
  ap.add_argument("--start", type=float, default=None, help="default: the end of initiation")
  ap.add_argument("--end", type=float, default=None, help="default: the end of the walk")
  ap.add_argument("--trace", action="store_true")
  ap.add_argument("--every", type=float, default=0.05, help="seconds between --trace rows")
  args = ap.parse_args(argv)
  robot = load_robot(args.robot)
  out = R.rollout(robot, load_params_file(args.params, robot.space), duration=args.duration, record=True)
  tr = analysis.cut(out["trajectory"], out["time_walked"])
  t0 = robot.cfg.init_duration if args.start is None else args.start
  t1 = tr["time"][-1] if args.end is None else args.end
  keep = (tr["time"] >= t0) & (tr["time"] <= t1)
  window = {k: (v[keep] if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == keep.shape[0] else v)
            for k, v in tr.items()}
  effort = analysis.muscle_effort(window, t0, robot.reflex.s_max)
  stance = np.asarray(window["stance"], bool)
  print(f"{args.robot}: walked {out['time_walked']:.2f} s, {out['distance']:.2f} m, fell {bool(out['fell'])}; "
        f"window {t0:g}-{t1:.2f} s")
  print("phase time per leg: " + ", ".join(f"{ph} {100 * effort['phase_time'][ph]:.0f}%" for ph in PHASES))
  print(f"{'muscle':8s} {'energy':>7s} " + " ".join(f"{ph + ' E/sat':>15s}" for ph in PHASES) + "  switches/s")
  phases = analysis.leg_phases(stance)
  for j, name in enumerate(window["muscles"]):
    e = effort["muscles"][name]
    stim = window["stim"][:, j]
    cells = []
    for ph in PHASES:
      if "phase_share" not in e:
        cells.append(f"{'-':>15s}")
        continue
      m = phases[analysis.SIDES.index(name.rsplit("_", 1)[-1])][ph]
      sat = np.mean(stim[m] >= robot.reflex.s_max - 1e-3) if m.any() else 0.0
      cells.append(f"{100 * e['phase_share'][ph]:6.1f}%/{100 * sat:5.0f}%  ")
    sw = switches_per_second(stim, robot.reflex.s_min, robot.reflex.s_max, t1 - t0)
    print(f"{name:8s} {100 * e['energy_share']:6.1f}% " + " ".join(cells) + f"  {sw:6.1f}")
  if args.trace:
    names = list(tr["joint_names"])
    every = max(1, int(round(args.every / tr["dt"])))
    print("t " + " ".join(f"{n:>9s}" for n in names) + "  stance L R  load L R  | stimulations "
          + " ".join(tr["muscles"]))
    for k in range(0, len(tr["time"]), every):
      q = " ".join(f"{tr['qpos'][k, robot.mj_model.jnt_qposadr[i]]:9.3f}" for i in range(len(names)))
      st = " ".join(str(int(v)) for v in tr["stance"][k])
      load = " ".join(f"{v:6.0f}" for v in tr["foot_force"][k, :, 1])
      print(f"{tr['time'][k]:5.2f} {q}  {st}  {load}  | " + " ".join(f"{v:4.2f}" for v in tr["stim"][k]))


if __name__ == "__main__":
  main()
