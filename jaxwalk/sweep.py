"""Speed sweeps (MODEL.md §12, thesis 5.4): one optimization per target speed, all in one
batch (see optimizer.py), summarized as a table and a plot of achieved against target speed.
"""

from __future__ import annotations

import csv
import pathlib

COLUMNS = ("target_speed", "seed", "fitness", "stage", "average_speed", "cost_of_transport",
           "distance", "fell")


def write_summary(folder: str | pathlib.Path, results: list[dict]) -> pathlib.Path:
  """sweep.csv with one row per run, and sweep.png (achieved speed and CoT per target)."""
  folder = pathlib.Path(folder)
  path = folder / "sweep.csv"
  with path.open("w", newline="") as f:
    w = csv.writer(f)
    w.writerow(COLUMNS)
    for res in results:
      m = res["metrics"]
      w.writerow(["natural" if res["target_speed"] is None else res["target_speed"], res["seed"], f"{m['fitness']:.3f}", m["stage"],
                  f"{m['average_speed']:.4f}",
                  "" if m["cost_of_transport"] is None else f"{m['cost_of_transport']:.3f}",
                  f"{m['distance']:.3f}", m["fell"]])
  _plot(folder / "sweep.png", results)
  return path


def _plot(path: pathlib.Path, results: list[dict]):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  rows = [r for r in results if r["target_speed"] is not None]
  if not rows:
    return
  fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
  t = [r["target_speed"] for r in rows]
  v = [r["metrics"]["average_speed"] for r in rows]
  c = [r["metrics"]["cost_of_transport"] or float("nan") for r in rows]
  a.plot(t, v, "o")
  lo, hi = min(t), max(t)
  a.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="target")
  a.set_xlabel("target speed [m/s]")
  a.set_ylabel("achieved speed [m/s]")
  a.legend()
  b.plot(t, c, "o")
  b.set_xlabel("target speed [m/s]")
  b.set_ylabel("cost of transport [J/(m kg)]")
  fig.tight_layout()
  fig.savefig(path, dpi=120)
  plt.close(fig)
