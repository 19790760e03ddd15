"""Patience: an instance of a run stops before its generation budget once it is at its final
stage and its best so far has not improved for `patience` generations (issue 21 item 2).

"At its final stage" is fitness.at_final_stage of the instance's best so far: at its target
speed (fitness.TARGET_STAGE) for a run with a target, else the cost-of-transport stage a
natural-speed walk enters once it has survived the whole rollout (fitness.NATURAL_FINAL_STAGE;
its score from there on is only its CoT, as at-target is for a target run).  Until then a flat
best means the search is stuck short of what it is for, so it goes on.

A stopped instance's CMA-ES state, key and best no longer change (optimizer.py freezes them);
its particles no longer walk (the batch keeps its shape, so nothing recompiles; their walks
end before their first step, and the default layout's compaction drops them:
optimizer.generation), and the run ends when every instance
has stopped.  Each instance stops by one rule: "patience", or "generations" when the
budget ran out first.  The bookkeeping here is host-side, one Progress per instance, saved
with every checkpoint (run.py), so a resumed run stops where an uninterrupted one does.
"""

from __future__ import annotations

import dataclasses
import math

from jaxwalk.model import fitness

RUNNING, STOPPED = "running", "stopped"
PATIENCE, GENERATIONS = "patience", "generations"     # the rules an instance stops by


@dataclasses.dataclass(frozen=True)
class Progress:
  """One instance's state as patience sees it, after some generation."""
  stage: int = 0                 # stage of its best so far (run.py's best_so_far_stage)
  unimproved: int = 0            # consecutive generations its best so far has not improved
  stopped_at: int | None = None  # the generation after which patience stopped it


def should_stop(stage: int, unimproved: int, has_target: bool, patience: int) -> bool:
  """The rule: patience on (> 0), at the final stage, flat for `patience` generations."""
  return patience > 0 and unimproved >= patience and fitness.at_final_stage(stage, has_target)


def update(p: Progress, *, improved: bool, stage: int, generation: int, has_target: bool,
           patience: int) -> Progress:
  """p after `generation`, in which the instance's best so far improved or not and its stage
  became `stage`.  A stopped instance stays as it is."""
  if p.stopped_at is not None:
    return p
  unimproved = 0 if improved else p.unimproved + 1
  stop = should_stop(stage, unimproved, has_target, patience)
  return Progress(stage=stage, unimproved=unimproved, stopped_at=generation if stop else None)


def status(p: Progress, generation: int, budget: int) -> tuple[str, str | None]:
  """(running or stopped, the rule that stopped it or None) after `generation` of `budget`."""
  if p.stopped_at is not None:
    return STOPPED, PATIENCE
  if generation >= budget:
    return STOPPED, GENERATIONS
  return RUNNING, None


def from_log(rows: list[dict], has_target: bool, patience: int) -> Progress:
  """An instance's Progress replayed from its log rows (in generation order), for a checkpoint
  written before patience was saved with it: the best so far improved in a generation where
  its logged value rose (the log holds the float32 values exactly)."""
  p, before = Progress(), -math.inf
  for row in rows:
    p = update(p, improved=row["best_so_far"] > before, stage=row.get("best_so_far_stage", p.stage),
               generation=row["generation"], has_target=has_target, patience=patience)
    before = row["best_so_far"]
  return p


def to_json(progress: list[Progress]) -> list[dict]:
  return [dataclasses.asdict(p) for p in progress]


def from_json(items: list[dict]) -> list[Progress]:
  return [Progress(**d) for d in items]
