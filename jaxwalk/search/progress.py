"""Where an optimization or sweep run stands, from its folder alone (config.json, log.jsonl, the
checkpoint folders): no replay and no compile, so it is cheap beside a running search.

Per run: generations logged and the newest checkpoint (the point a resume starts from), the
loop's wall time so far, the recent pace and what the remaining generations cost at that pace;
per instance: its target, status, best so far and its stage, generations since it last
improved, the share of its particles whose first walk fell in the latest generation (the log's
`fallen`: with --trials 2 that is the flat-ground walk, optimizer.py), and that generation's
best particle's first walk: its average speed and how long it lasted.

A line cut short (a search killed while it wrote, or a copy taken mid-write) ends the log, as
it does for a resume (run.py).

The estimate is the median of the last RECENT generations' wall times times the generations
left: a search's generation costs its longest walks, so it rises as fewer walks fall (and a
generation after a resume carries the compile); it is a pace, not a promise.
"""

from __future__ import annotations

import json
import pathlib
import statistics

from jaxwalk.assembly.config import ConfigError
from jaxwalk.search.run import finished_generation, latest_checkpoint_number, read_log, walked as walked_row

RECENT = 10


def read_progress(run_dir: str | pathlib.Path) -> dict:
  """The state of one run folder as a plain dict (see the module docstring)."""
  folder = pathlib.Path(run_dir)
  try:
    cfg = json.loads((folder / "config.json").read_text())["config"]
  except (OSError, json.JSONDecodeError, KeyError) as e:
    raise ConfigError(f"{folder}: not a run folder (no readable config.json: {e})") from None
  lines, cut = read_log(folder / "log.jsonl")
  rows = {(int(row["generation"]), int(row["run"])): row for _, row in lines}
  n_runs = len(cfg.get("runs", [])) or 1
  gens = sorted({g for g, _ in rows})
  wall_of = {g: float(row.get("wall_time", 0.0)) for (g, _), row in rows.items()}  # one batch
  walls = [wall_of[g] for g in gens]
  done = gens[-1] if gens else 0
  total = int(cfg["generations"])
  recent = walls[-RECENT:]
  pace = statistics.median(recent) if recent else None
  checkpoint = latest_checkpoint_number(folder)
  finished = finished_generation(folder)
  if finished is not None and (checkpoint > finished or done > finished):
    finished = None        # resumed past its end with a larger --generations (run.snapshot_best)
  latest = {r: rows[(g, r)] for g in gens for r in range(n_runs) if (g, r) in rows}
  # A stopped instance walks no more generations (its rows' walk fields are None): its walks
  # are described by the last generation it walked.
  walked = {r: rows[(g, r)] for g in gens for r in range(n_runs)
            if (g, r) in rows and walked_row(rows[(g, r)])}
  running = [r for r, row in latest.items() if row.get("status", "running") == "running"]
  left = 0 if finished is not None or (gens and not running) else max(0, total - done)
  instances = []
  for r, spec in enumerate(cfg.get("runs", [{}]) or [{}]):
    row, walk = latest.get(r, {}), walked.get(r, {})
    instances.append({
        "run": r, "target_speed": spec.get("target_speed"), "seed": spec.get("seed"),
        "status": "finished" if finished is not None else row.get("status", "running"),
        "stopped_by": row.get("stopped_by"),
        "best_so_far": row.get("best_so_far"), "best_so_far_stage": row.get("best_so_far_stage"),
        "unimproved": row.get("unimproved"), "fallen": walk.get("fallen"),
        "best_speed": walk.get("best_speed"), "best_time": walk.get("best_time")})
  return {
      "run_dir": str(folder), "robot": cfg.get("robot"), "generations": total,
      "logged": done, "checkpoint": checkpoint, "finished": finished, "cut_at_line": cut,
      "wall_time": sum(walls), "pace": pace, "recent": len(recent),
      "left": left, "eta": None if pace is None else pace * left, "instances": instances}


def _num(x, fmt: str) -> str:
  return "-" if x is None else format(x, fmt)


def _hours(seconds) -> str:
  return "-" if seconds is None else f"{seconds / 3600:.1f} h"


def headline(p: dict) -> str:
  saved = f"checkpoint {p['checkpoint']}" if p["checkpoint"] >= 0 else "no checkpoint"
  state = (f"finished at generation {p['finished']}" if p["finished"] is not None
           else f"generation {p['logged']} of {p['generations']}, {saved}")
  if p["cut_at_line"] is not None:
    state += f" (log.jsonl cut short at line {p['cut_at_line']}: read up to there)"
  if p["pace"] is None:
    pace = "no generation logged yet"
  elif p["left"] == 0:
    pace = f"{_hours(p['wall_time'])} of loop, {p['pace']:.0f} s a generation (median of the last {p['recent']})"
  else:
    pace = (f"{_hours(p['wall_time'])} of loop so far, {p['pace']:.0f} s a generation (median of "
            f"the last {p['recent']}); {p['left']} left: ~{_hours(p['eta'])} at that pace")
  return f"{p['run_dir']} ({p['robot']}): {state}; {pace}"


# The last two read the latest generation: the share of first walks that fell, and the first
# walk of that generation's best particle.
COLUMNS = ("run", "target", "status", "best so far", "stage", "unimproved",
           "1st walks fell", "best's 1st walk [m/s, s]")


def instance_rows(p: dict) -> list[list[str]]:
  rows = []
  for i in p["instances"]:
    status = i["status"] if not i["stopped_by"] else f"{i['status']} ({i['stopped_by']})"
    rows.append([str(i["run"]), _num(i["target_speed"], ".2f"), status,
                 _num(i["best_so_far"], ".1f"), _num(i["best_so_far_stage"], "d"),
                 _num(i["unimproved"], "d"),
                 "-" if i["fallen"] is None else f"{100 * i['fallen']:.0f}%",
                 "-" if i["best_speed"] is None or i["best_time"] is None
                 else f"{i['best_speed']:.3f}, {i['best_time']:.1f}"])
  return rows


def format_table(rows: list[list[str]], markdown: bool) -> str:
  if markdown:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
  widths = [max(len(c), *(len(r[k]) for r in rows)) if rows else len(c)
            for k, c in enumerate(COLUMNS)]
  fmt = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))
  return "\n".join([fmt(COLUMNS)] + [fmt(r) for r in rows])
