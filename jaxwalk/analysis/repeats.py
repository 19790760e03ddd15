"""The repeats of one experiment side by side: every instance's best re-evaluated (issue 21).

    jaxwalk repeats RUN_DIR [--pushes 8] [--out FILE.json]

The thesis reports its natural gaits as the mean and SD over 4 independent optimizations
(its Fig. 5.1).  For each instance of a run folder this takes the instance's re-evaluated best
(best.json; of an unfinished run, its best sample so far, marked as such), then

- `jaxwalk evaluate`'s set (flat 60 and 90 s, the random pushes, the bump rows, both slopes),
- the gait of the flat 60 s walk on the robot and the human scale (report.py's analysis:
  stride length and period, the correlation of hip, knee and ankle angle curves with the
  human means) and the knee's flexion in early stance,

and the mean, SD and count of each number over the instances (gait.stat).  Which instance
ships is decided by `choose`: a gait on its actuators first (joint_log.OFF_ACTUATOR_MAX, as
`jaxwalk ship` demands), then the issue's targets, then the cost of transport.
"""

from __future__ import annotations

import pathlib

import numpy as np

from jaxwalk.analysis import evaluate as ev
from jaxwalk.analysis import gait as A
from jaxwalk.analysis import report as rep
from jaxwalk.model.joint_log import OFF_ACTUATOR_MAX, worst_off_actuator

# The conditions the robustness target names (issue 21 "Targets"): a walk counts
# towards `targets_survived` when its label starts with one of these.
TARGET_CONDITIONS = ("flat", "push", "slope")
TARGET_BUMP = "(0.02 L_R)"

# The numbers of one instance that get a mean and SD (key, label, unit, digits).
COLUMNS = (("time_walked", "flat walk", "s", 1),
           ("speed", "speed", "m/s", 3),
           ("cot", "CoT", "J/(m kg)", 2),
           ("ecot", "electrical CoT", "J/(m kg)", 2),
           ("stride_length", "stride length", "m", 3),
           ("stride_period", "stride period", "s", 3),
           ("human_stride_length", "stride length, human scale", "m", 2),
           ("human_stride_period", "stride period, human scale", "s", 2),
           ("human_speed", "speed, human scale", "m/s", 2),
           ("hip_r", "hip r", "", 2),
           ("knee_r", "knee r", "", 2),
           ("ankle_r", "ankle r", "", 2),
           ("knee_flexion", "early-stance knee flexion", "rad", 3),
           ("survived", "evaluate walks survived", "", 0),
           ("targets_survived", "target walks survived", "", 0),
           ("off_actuator", "most off-actuator torque of a joint", "%", 1))


def is_target(condition: str) -> bool:
  return condition.startswith(TARGET_CONDITIONS) or TARGET_BUMP in condition


def off_actuator(rows: list[dict]):
  """Percent of the torque impulse of the joint that takes most of it from outside its actuator
  (a hardware stop), over the flat 60 s walk of `jaxwalk evaluate`'s rows; None if unknown."""
  flat = next((r for r in rows if r["condition"].startswith("flat")), None)
  worst = worst_off_actuator(flat.get("joints")) if flat else None
  return None if worst is None else 100.0 * worst[1]


def instance_row(robot, params, *, pushes: int = 8, seed: int = 0) -> dict:
  """One instance's numbers: the evaluate rows and the flat walk's gait."""
  rows = ev.evaluate(robot, params, pushes=pushes, seed=seed)
  walk = rep.simulate_and_analyze(robot, np.asarray(params, np.float64), duration=60.0)
  res, m = walk["analysis"], walk["metrics"]
  s, match = res["summary"], res["match"]
  knee = A.early_stance_knee(walk["trajectory"])
  speed = m.get("average_speed")
  scale = res["scale"]
  targets = [r for r in rows if is_target(r["condition"])]
  return {
      "speed": speed, "cot": m.get("cost_of_transport"),
      "ecot": m.get("electrical_cost_of_transport"),
      "distance": m.get("distance"), "time_walked": m.get("time_walked"), "fell": m.get("fell"),
      "stride_length": s["stride_length"]["mean"], "stride_period": s["stride_period"]["mean"],
      "human_stride_length": s["human_scale"]["stride_length"],
      "human_stride_period": s["human_scale"]["stride_period"],
      "human_speed": speed / scale.speed if speed is not None else None,
      "hip_r": match[("angle", "hip")]["correlation"],
      "knee_r": match[("angle", "knee")]["correlation"],
      "ankle_r": match[("angle", "ankle")]["correlation"],
      "knee_flexion": knee[2] if knee is not None else None,
      "survived": int(sum(r["survived"] for r in rows)), "walks": len(rows),
      "targets_survived": int(sum(r["survived"] for r in targets)), "targets": len(targets),
      "failed": [r["condition"] for r in rows if not r["survived"]],
      "off_actuator": off_actuator(rows),
      "evaluate": rows,
  }


def leans_on_stops(row: dict) -> bool:
  """Whether an instance's flat walk takes more of a joint's torque from outside its actuator
  than a shipped gait may (joint_log.OFF_ACTUATOR_MAX)."""
  oa = _filled(row)["off_actuator"]
  return oa is not None and oa > 100.0 * OFF_ACTUATOR_MAX


def choose(instances: list[dict]) -> int:
  """The instance to ship: one whose torques are its actuators' (else `jaxwalk ship` refuses
  it), then one that strides (its flat walk has strides: walkman-natural-e's instance 1 walked
  60 s with its right foot never leaving the ground), then most target walks survived, then
  most walks of the whole set, then the lowest cost of transport; where the nominal walk
  falls, the longest walk."""
  def key(k):
    r = instances[k]
    leans = int(leans_on_stops(r))
    if r["fell"] or r["cot"] is None:
      return (leans, 1, -r["targets_survived"], -r["survived"], 1, -(r.get("time_walked") or 0.0))
    shuffles = int(not r.get("stride_length"))
    return (leans, shuffles, -r["targets_survived"], -r["survived"], 0, r["cot"])
  return min(range(len(instances)), key=key)


def _filled(r: dict) -> dict:
  """An instance row with the numbers a row kept before they existed derived from its evaluate
  rows (off_actuator, added 2026-12-18) or left unknown."""
  if "off_actuator" in r:
    return r
  return {**r, "off_actuator": off_actuator(r.get("evaluate", []))}


def summarize(instances: list[dict]) -> dict:
  """Mean, SD and count over the instances of every COLUMNS number."""
  rows = [_filled(r) for r in instances]
  return {key: A.stat([r.get(key) for r in rows]) for key, *_ in COLUMNS}


def repeats(robot, entries: list[dict], *, pushes: int = 8, seed: int = 0, echo=None) -> dict:
  """entries: snapshot_best / finished_best dicts of one run folder (one per instance)."""
  rows = []
  for k, e in enumerate(entries):
    x = robot.space.check([e["params"][n] for n in robot.space.names], where=f"instance {k}")
    row = instance_row(robot, x, pushes=pushes, seed=seed)
    row.update(instance=k, seed=e.get("seed"), generation=e.get("generation", e.get("generations")),
               best_fitness_during_search=e.get("best_fitness_during_search"),
               finished="unfinished" not in e.get("note", ""))
    rows.append(row)
    if echo:
      echo(f"instance {k}: {row['survived']}/{row['walks']} walks survived, "
           f"v {row['speed']:.3f} m/s, CoT {row['cot'] if row['cot'] is not None else float('nan'):.2f}")
  return {"robot": robot.name, "torques": robot.torques.name, "pushes": pushes, "seed": seed,
          "instances": rows, "summary": summarize(rows), "chosen": choose(rows)}


def _cell(v, digits):
  return "-" if v is None else f"{v:.{digits}f}"


def table(result: dict) -> str:
  """Markdown: one row per instance, then mean +- SD (Fig. 5.1's form); "(best)" marks the
  instance `choose` picks (and says so where even it leans on a hardware stop)."""
  head = ["instance"] + [f"{label}" + (f" [{unit}]" if unit else "") for _, label, unit, _ in COLUMNS]
  lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * len(COLUMNS)]
  # Recomputed, not read: a result kept before a rule of `choose` or a column existed.
  rows = [_filled(r) for r in result["instances"]]
  chosen, summary = choose(rows), summarize(rows)
  for r in rows:
    mark = "" if r["instance"] != chosen else (
        " (best; on a hardware stop, so not shipped)" if leans_on_stops(r) else " (best)")
    lines.append(f"| {r['instance']}{mark} | " +
                 " | ".join(_cell(r[k], d) for k, _, _, d in COLUMNS) + " |")
  cells = []
  for k, _, _, d in COLUMNS:
    st = summary[k]
    d = max(d, 1)   # a mean of counts keeps a decimal
    cells.append("-" if st["mean"] is None else
                 f"{st['mean']:.{d}f}" + (f" +- {st['sd']:.{d}f}" if st["sd"] is not None else ""))
  lines.append("| mean +- SD | " + " | ".join(cells) + " |")
  n = result["instances"][0]
  lines.append(f"\nEach instance: its best re-evaluated over the {n['walks']} walks of `jaxwalk "
               f"evaluate` ({result['pushes']} pushes, seed {result['seed']}); the target walks are "
               f"the {n['targets']} flat, pushed, 0.02 L_R bump and slope walks.  Gait numbers from "
               "the flat 60 s walk.")
  for r in result["instances"]:
    if r["failed"]:
      lines.append(f"Instance {r['instance']} fell on: " + ", ".join(r["failed"]) + ".")
    if not r["finished"]:
      lines.append(f"Instance {r['instance']}: an unfinished run's best sample, not re-evaluated.")
  return "\n".join(lines)


def entries_of(run_dir: str | pathlib.Path) -> list[dict]:
  """A finished run's re-evaluated results, else an unfinished run's best samples so far."""
  from jaxwalk.search.run import snapshot_best
  return snapshot_best(run_dir)
