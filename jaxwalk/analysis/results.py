"""docs/results.md: every robot's shipped natural gait next to the thesis's numbers
(`jaxwalk results`).

For each robot with robots/<robot>/params/natural.json: the 60 s replay's speed, cost of
transport, stride length and period (robot and human scale, docs/model.md §12, from the gait
report's analysis), share of walking time on each joint's stop, the correlation of its hip,
knee and ankle angle curves with the human means (Bovi 2011), its `jaxwalk evaluate` table,
the four repeats of its thesis-scale experiment where `jaxwalk repeats --out` kept them in
docs/provenance/<robot>/natural-repeats.json, and the thesis's figures (robot.toml
`[thesis]`, model.md §12).  Robots without a shipped gait are listed with what Geyer & Herr's
values do.  Every number printed comes from a replay made on the machine it runs on.

The last section, "Speed sweeps", is read from the finished sweeps in sweeps/<robot>/ (their
summary.json, written by the sweep's own re-evaluation), not replayed: per target speed the
repeats that reached it, the speed, strides and CoT over the repeats on the robot's and the
human scale, and the sweep's Fig. 5.26 plots; issue 21's target is 3 of 4 repeats at every
speed.
"""

from __future__ import annotations

import datetime
import json
import os
import pathlib
import tempfile

import numpy as np

from jaxwalk.analysis import evaluate as ev
from jaxwalk.analysis import gait as analysis
from jaxwalk.analysis import report as rep
from jaxwalk.assembly.config import ROBOTS_DIR, THESIS_TEXT, ConfigError, resolve_robot_dir
from jaxwalk.assembly.params import load_params_file
from jaxwalk.sim import rollout as R
from jaxwalk.sim.robot import load_robot

DOCS_DIR = ROBOTS_DIR.parent / "docs"
DEFAULT_OUT = DOCS_DIR / "results.md"
SWEEPS_DIR = ROBOTS_DIR.parent / "sweeps"
ALL_ROBOTS = ("coman", "nao", "walkman", "atlas")
TITLE = "# Results: the shipped gaits next to the thesis"
SWEEPS_TITLE = "Speed sweeps"
MIN_REACHED = 3        # of 4 repeats at every target speed (issue 21's target)
# `jaxwalk report A --compare SWEEP ...` of the finished sweeps, written here (sweeps/README.md)
COMPARE_DIR, COMPARE_PLOT = "human-scale", "sweeps_human_scale.png"


def thesis_figures(name: str) -> dict:
  """robot.toml's [thesis] table: the thesis's natural-speed results for this robot as
  printed (strings such as "~6" or "0.8 (0.95)"; "-" where it gives none) and cot_target,
  the cost of transport issue 21 holds the shipped gait to (None where the table is absent,
  e.g. an imported robot)."""
  import tomllib
  path = resolve_robot_dir(name) / "robot.toml"
  table = tomllib.loads(path.read_text()).get("thesis", {})
  out = {}
  for key in THESIS_TEXT:
    value = table.get(key, "-")
    if not isinstance(value, str):
      raise ConfigError(f"{path} [thesis]: {key}: expected the thesis's figure as text, got {value!r}")
    out[key] = value
  target = table.get("cot_target")
  if target is not None and (isinstance(target, bool) or not isinstance(target, (int, float)) or target <= 0):
    raise ConfigError(f"{path} [thesis]: cot_target: expected a positive number, got {target!r}")
  out["cot_target"] = None if target is None else float(target)
  return out


def _f(x, digits=2):
  return "-" if x is None else f"{x:.{digits}f}"


def recorded_walk(robot, x, duration: float = 20.0):
  """One recorded walk: (early_stance_knee, muscle effort by muscle, both sides together)."""
  tr = R.rollout(robot, x, duration=duration, record=True)["trajectory"]
  e = analysis.muscle_effort(tr, robot.cfg.init_duration, robot.reflex.s_max)
  effort = {}
  for name, m in e["muscles"].items():
    d = effort.setdefault(name.rsplit("_", 1)[0], {"energy_share": 0.0, "time_at_max": [], "phase_share": {}})
    d["energy_share"] += m["energy_share"]
    d["time_at_max"].append(m["time_at_max"])
    for ph, v in m.get("phase_share", {}).items():
      d["phase_share"][ph] = d["phase_share"].get(ph, 0.0) + v
  for d in effort.values():
    d["time_at_max"] = float(np.mean(d["time_at_max"]))
  return analysis.early_stance_knee(tr), {"muscles": effort, "phase_time": e["phase_time"]}


# Bovi 2011 (shared/human-gait/README.md): contralateral foot-off at 12.8 % and foot-strike at
# 50.7 %, ipsilateral foot-off at 63.2 % of the cycle.
HUMAN_PHASES = {"swing": 100 - 63.2, "single": 50.7 - 12.8, "double": 12.8 + 63.2 - 50.7}


def effort_line(effort: dict) -> str:
  top = sorted(effort["muscles"].items(), key=lambda kv: -kv[1]["energy_share"])
  pt = effort["phase_time"]
  phase_energy = {ph: sum(v.get("phase_share", {}).get(ph, 0.0) for v in effort["muscles"].values())
                  for ph in pt}
  return ("Where the metabolic energy goes (20 s walk after initiation, both sides together; "
          "share of the energy, and of the time the stimulation sits at S_MAX): " +
          ", ".join(f"{k} {100 * v['energy_share']:.0f}% ({100 * v['time_at_max']:.0f}%)" for k, v in top) +
          ".  Per leg, swing / single / double support take " +
          " / ".join(f"{100 * pt[ph]:.0f}%" for ph in ("swing", "single", "double")) +
          " of the time (human " + " / ".join(f"{HUMAN_PHASES[ph]:.0f}%" for ph in ("swing", "single", "double")) +
          "); the leg muscles spend " + " / ".join(f"{100 * phase_energy[ph]:.0f}%" for ph in ("swing", "single", "double")) +
          " of all the energy in them (the rest goes to the arms).")


def _last_start(shipped: dict) -> str:
  """The newest command of the file's chain that started a search (not a --resume of one)."""
  starts = [c["command"] for c in shipped.get("commands", []) if "--resume" not in c["command"]]
  return starts[-1] if starts else "?"


def robot_section(name: str, pushes: int) -> str:
  """The '## name' section: the shipped natural gait's replay, analysis and robustness."""
  path = ROBOTS_DIR / name / "params" / "natural.json"
  robot = load_robot(name, torques=json.loads(path.read_text()).get("torques") if path.is_file() else None)
  lines = [f"## {name}", ""]
  # (the robot is built in the torque variant its natural.json records)
  if not path.is_file():
    notes = ROBOTS_DIR / name / "params" / "README.md"
    o = R.rollout(robot, robot.space.gh10, duration=10.0)
    lines += ["No gait shipped yet" + (f" (the search so far: `robots/{name}/params/README.md`)"
                                       if notes.is_file() else ": no search has been run on this model") + ".",
              (f"With Geyer & Herr's values (`--params gh10`, 10 s) it falls during the "
               f"{robot.cfg.init_duration:g} s initiation, at {o['time_walked']:.1f} s."
               if o["fell"] and o["time_walked"] < robot.cfg.init_duration else
               f"With Geyer & Herr's values (`--params gh10`, 10 s) it stands through the "
               f"{robot.cfg.init_duration:g} s initiation and falls at {o['time_walked']:.1f} s after "
               f"{o['distance']:.2f} m.") if o["fell"] else
              f"With Geyer & Herr's values (`--params gh10`) it walks 10 s ({o['distance']:.2f} m).", ""]
    return "\n".join(lines)
  shipped = json.loads(path.read_text())
  x = load_params_file(path, robot.space)
  with tempfile.TemporaryDirectory() as tmp:
    rep.write_report(robot, x, tmp, duration=60.0, title=name, video=False)
    data = json.loads((pathlib.Path(tmp) / "report.json").read_text())
  m, hs, t = data["metrics"], data["human_scale"], thesis_figures(name)
  lines += [f"`robots/{name}/params/natural.json` (torques `{robot.torques.name}`): {shipped.get('popsize')} particles, "
            f"{shipped.get('generations')} generations on {shipped.get('device')} "
            f"({shipped.get('date')}); the command that started its last search: `{_last_start(shipped)}`", "",
            "| | jaxwalk (robot) | jaxwalk (human scale) | thesis (robot) |", "|---|---:|---:|---:|",
            f"| speed [m/s] | {_f(m['average_speed'], 3)} | {_f(hs.get('average_speed'), 2)} | {t['speed']} |",
            f"| cost of transport [J/(m kg)] ({R.COT_COUNTS}) | {_f(m['cost_of_transport'])} | | {t['cost_of_transport']} |",
            f"| electrical cost of transport [J/(m kg)] ({R.ECOT_COUNTS}) | "
            f"{_f(m.get('electrical_cost_of_transport'))} | | |",
            f"| stride length [m] | {_f(data['stride_length']['mean'], 3)} | {_f(hs['stride_length'])} | {t['stride_length']} |",
            f"| stride period [s] | {_f(data['stride_period']['mean'], 3)} | {_f(hs['stride_period'])} | {t['stride_period']} |",
            f"| distance in 60 s [m] | {_f(m['distance'])} | | |", ""]
  stops = m.get("stops", {})
  on = {j: v for j, v in stops.items() if v["share"] > 0}
  lines.append("Time on a joint stop (share of walking time, peak limit torque): " +
               (", ".join(f"{j} {100 * v['share']:.1f}% ({v['peak_torque']:.0f} Nm)" for j, v in on.items())
                or "none") + ".")
  corr = data["match"]["angle"]
  lines.append("Correlation of the cycle-averaged angle curves with the human means: " +
               ", ".join(f"{j} r = {_f(corr[j]['correlation'])} (RMSE {_f(corr[j]['rmse'], 1)} deg)"
                         for j in corr) + ".")
  knee, effort = recorded_walk(robot, x)
  if knee is not None:
    lines.append(f"Knee in early stance (mean over {knee[0]} heel strikes after 4 s): "
                 f"{knee[1]:.2f} rad at heel strike, {knee[2]:+.3f} rad of further flexion in the "
                 f"next 0.2 s (a human's knee flexes by about 0.25 rad), lowest in the first 0.4 s "
                 f"{knee[3]:.2f} rad.")
  lines.append(effort_line(effort))
  table = ev.evaluate(robot, x, pushes=pushes)
  lines += ["", "Robustness (`jaxwalk evaluate`):", "", ev.table(table), "",
            f"Torques variant `{robot.torques.name}` (the params file's; docs/MODELLING.md "
            "\"Torques\").  " + ev.joint_table(table[0]), ""]
  cot = m["cost_of_transport"]
  verdict = [f"{r['condition']} not survived" for r in table
             if not r["survived"] and (r["condition"].startswith(("flat", "push", "slope"))
                                       or "0.02 L_R" in r["condition"])]
  # issue 21's targets: at least 0.1 rad of knee flexion in early stance
  if knee is None or knee[2] < 0.1:
    verdict.append("early-stance knee flexion " + ("none" if knee is None else f"{knee[2]:.3f} rad") +
                   " is below 0.1 rad")
  if cot is not None and t["cot_target"] is not None and cot > t["cot_target"]:
    verdict.append(f"CoT {cot:.1f} is above the thesis's {t['cot_target']:g}")
  for j in ("hip", "knee"):
    r = corr.get(j, {}).get("correlation")
    if r is None or r < 0.9:
      verdict.append(f"{j} correlation {_f(r)} is below 0.9")
  lines += ["Targets missed: " + ("; ".join(verdict) if verdict else "none") + ".", ""]
  lines += repeats_section(name)
  return "\n".join(lines)


def repeats_section(name: str) -> list[str]:
  """The thesis-scale experiment's instances (issue 21), from the `jaxwalk repeats --out` file
  kept in docs/provenance/<robot>/natural-repeats.json, when there is one."""
  path = DOCS_DIR / "provenance" / name / "natural-repeats.json"
  if not path.is_file():
    return []
  from jaxwalk.analysis import repeats as rp
  result = json.loads(path.read_text())
  return [f"The four repeats of the thesis-scale experiment (`jaxwalk repeats {result.get('run_dir')}`, "
          f"kept in `docs/provenance/{name}/natural-repeats.json`; thesis Fig. 5.1 reports its "
          "four the same way; a finished run's folder moves to docs/provenance/<robot>/):", "",
          rp.table(result), ""]


def existing_sections(path: pathlib.Path) -> dict:
  """{robot: its '## robot' section, up to the next '## ' heading} of an existing results.md,
  for the four robots of ALL_ROBOTS (a section of a robot given by path, or the sweeps', is
  not kept: it is written anew or dropped)."""
  if not path.is_file():
    return {}
  out, name, lines = {}, None, []
  for line in path.read_text().splitlines():
    if line.startswith("## "):      # another section (a robot's, or the sweeps') ends this one
      if name:
        out[name] = "\n".join(lines).rstrip("\n") + "\n"
      name = line[3:].strip() if line[3:].strip() in ALL_ROBOTS else None
      lines = [line]
    elif name:
      lines.append(line)
  if name:
    out[name] = "\n".join(lines).rstrip("\n") + "\n"
  return out


def _pm(stat: dict, digits: int = 2) -> str:
  """'mean +- SD (n)' of an analysis.stat dict; '-' where there is no value."""
  if stat.get("mean") is None:
    return "-"
  sd = "" if stat.get("sd") is None else f" +- {stat['sd']:.{digits}f}"
  return f"{stat['mean']:.{digits}f}{sd}"


def sweep_table(summary: dict) -> list[str]:
  """The markdown table of one finished sweep's summary.json (search/sweep.py summarize)."""
  lines = ["| target [m/s] (human scale) | reached | fell | speed [m/s] | speed, human scale [m/s] "
           "| stride length, human scale [m] | stride period, human scale [s] | CoT [J/(m kg)] |",
           "|---|:---:|:---:|---:|---:|---:|---:|---:|"]
  for row in summary["speeds"]:
    hs, target = row["human_scale"], row["target_speed"]
    label = "natural" if target is None else f"{target:g} ({hs['target_speed']:.2f})"
    reached = "-" if row["reached"] is None else f"{row['reached']} of {row['repeats']}"
    lines.append(f"| {label} | {reached} | {row['fell']} of {row['repeats']} | {_pm(row['speed'])} "
                 f"| {_pm(hs['speed'])} | {_pm(hs['stride_length'])} | {_pm(hs['stride_period'])} "
                 f"| {_pm(row['cost_of_transport'], 1)} |")
  return lines


def finished_sweeps(name: str, root: pathlib.Path = SWEEPS_DIR) -> list[pathlib.Path]:
  """The finished sweeps of robot `name`: sweeps/<name>/<sweep>/ with a summary.json."""
  folder = pathlib.Path(root) / name
  if not folder.is_dir():
    return []
  return sorted(d for d in folder.iterdir() if (d / "summary.json").is_file())


def sweeps_section(names=ALL_ROBOTS, root: pathlib.Path = SWEEPS_DIR,
                   links_from: pathlib.Path = DOCS_DIR) -> str:
  """'## Speed sweeps': every finished sweep of `names` (thesis section 5.4, Fig. 5.26), or
  the robots that have none yet; its plots linked relative to the folder `links_from` (the
  one the markdown file is in)."""
  root = pathlib.Path(root)
  parts = [f"## {SWEEPS_TITLE}", "",
           "Read from each finished sweep's summary.json (its instances re-evaluated at the sweep's "
           "end; an instance reached its target when its nominal walk did not fall and its speed is "
           "within the robot's v_margin of it).  The thesis's sweeps: CoMan 0.5-0.9 m/s, WALK-MAN and "
           "Atlas 0.6-1.1 m/s, four runs per speed; NAO followed no target speed (docs/model.md "
           f"section 12.5).  Target (issue 21): every speed reached in at least {MIN_REACHED} of 4 "
           "repeats.", ""]
  missing = []
  repo = DOCS_DIR.parent.absolute()
  for name in names:
    found = finished_sweeps(name, root)
    if not found:
      missing.append(name)
    for folder in found:
      summary = json.loads((folder / "summary.json").read_text())
      rows = [r for r in summary["speeds"] if r["target_speed"] is not None]
      folder = folder.absolute()
      shown = folder.relative_to(repo) if folder.is_relative_to(repo) else folder
      if rows:
        need = min(MIN_REACHED, min(r["repeats"] for r in rows))
        ok = sum(r["reached"] >= need for r in rows)
        verdict = f"{ok} of {len(rows)} target speeds reached in at least {need} of their repeats."
      else:
        verdict = "natural speed only, no target speed."
      parts += [f"### {name}: `{shown}`", "",
                f"{summary['popsize']} particles, {summary['generations']} generations, "
                f"{summary['duration']:g} s walks; {verdict}", ""]
      parts += sweep_table(summary) + [""]
      for plot in ("speed.png", "cot.png", "stride.png"):
        if (folder / plot).is_file():
          link = pathlib.Path(os.path.relpath(folder / plot, pathlib.Path(links_from).absolute()))
          parts.append(f"![{name} {plot[:-4]}]({link.as_posix()})")
      parts.append("")
  compare = root / COMPARE_DIR / COMPARE_PLOT
  if compare.is_file():
    link = pathlib.Path(os.path.relpath(compare.absolute(), pathlib.Path(links_from).absolute()))
    parts += ["### The finished sweeps on the human scale (thesis Fig. 5.26b/d/f)", "",
              f"`jaxwalk report ... --compare` of the finished sweeps: the page with each "
              f"target speed's joint curves is sweeps/{COMPARE_DIR}/index.html, its command in "
              "sweeps/README.md.", "",
              f"![sweeps on the human scale]({link.as_posix()})", ""]
  if missing:
    parts += [f"No finished sweep yet of: {', '.join(missing)} (the unfinished ones are runs in "
              "`pending/`, whose README.md says how far each has got).", ""]
  return "\n".join(parts).rstrip("\n") + "\n"


def write(names, *, device: str, pushes: int = 8, only: bool = False,
          out: pathlib.Path = DEFAULT_OUT, echo=print) -> pathlib.Path:
  """Replay `names` and write `out`; only=True keeps the other robots' sections of an
  existing file as they are (one robot's gait shipped, the others unchanged), and with no
  names the file's first lines too (which say where and when its replays ran): then only the
  sweeps' section is written anew."""
  out = pathlib.Path(out)
  parts = [TITLE, "",
           f"Written by `jaxwalk results` on {device}, {datetime.date.today().isoformat()}.  Every "
           "figure is a replay of the shipped parameter file on flat ground (60 s) or a condition "
           "of `jaxwalk evaluate`.", ""]
  kept = existing_sections(out) if only else {}
  if only and not names:
    text = out.read_text() if out.is_file() else ""
    parts = ([text[:text.find("\n## ")].rstrip("\n"), ""] if "\n## " in text else
             [TITLE, "",
              "No gait replayed yet (`jaxwalk results` replays them); the speed sweeps only.", ""])
  order = list(ALL_ROBOTS) + [n for n in names if n not in ALL_ROBOTS]
  for name in (order if only else names):
    if only and name not in names:
      if name in kept:
        parts.append(kept[name])
      continue
    parts.append(robot_section(name, pushes))
    echo(f"{name} done")
  parts.append(sweeps_section(links_from=out.parent))
  out.parent.mkdir(parents=True, exist_ok=True)
  out.write_text("\n".join(parts) + "\n")
  return out
