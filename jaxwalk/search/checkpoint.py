"""Checkpoints of an optimization run with orbax-checkpoint.

A checkpoint holds the whole OptState (CMA-ES state, RNG keys, best so far, generation
count) and, as JSON, the run's identity (robot, runs, popsize, duration, ...).  orbax
writes each checkpoint into a temporary folder and renames it when complete, so a run
killed mid-write leaves the previous checkpoint intact.  Restoring refuses, in one line,
a checkpoint that cannot be read or that belongs to another robot or configuration.

A checkpoint whose files were damaged after it was written (a disk fault, a copy cut
short) costs the generations since the previous one, not the run: `restore_newest` moves
an unreadable checkpoint aside into `checkpoints.damaged/` and falls back to the newest one
that reads, saying which it skipped.
"""

from __future__ import annotations

import os
import pathlib

import jax
import orbax.checkpoint as ocp

from jaxwalk.assembly.config import ConfigError


class CheckpointUnreadable(ConfigError):
  """A checkpoint's files cannot be read (as opposed to one of another configuration)."""


class Checkpoints:
  def __init__(self, folder: str | pathlib.Path, keep: int = 2):
    self.folder = pathlib.Path(folder).resolve()
    self.keep = keep
    self.manager = self._manager()

  def _manager(self):
    opts = ocp.CheckpointManagerOptions(max_to_keep=self.keep, enable_async_checkpointing=False,
                                        create=True)
    return ocp.CheckpointManager(self.folder, options=opts)

  def latest(self) -> int | None:
    return self.manager.latest_step()

  def save(self, generation: int, state, meta: dict):
    self.manager.save(generation, args=ocp.args.Composite(
        state=ocp.args.StandardSave(state), meta=ocp.args.JsonSave(meta)), force=True)
    self.manager.wait_until_finished()

  def restore(self, generation: int, like_state, identity: dict, defaults: dict | None = None):
    """(state, meta) of checkpoint `generation`, shaped like `like_state`.

    defaults: identity fields added after older checkpoints were written, with the value
    those checkpoints had.
    """
    where = self.folder / str(generation)
    try:
      meta = self.manager.restore(generation, args=ocp.args.Composite(
          meta=ocp.args.JsonRestore())).meta
    except Exception as e:  # noqa: BLE001 -- orbax raises many kinds; all mean unreadable
      raise CheckpointUnreadable(f"checkpoint {where} is unreadable ({_first_line(e)})") from None
    saved = (meta or {}).get("identity")
    if saved is not None:
      saved = {**(defaults or {}), **saved}
    if saved != identity:
      diff = sorted(k for k in set(saved or {}) | set(identity)
                    if (saved or {}).get(k) != identity.get(k))
      raise ConfigError(f"checkpoint {where} belongs to another run configuration "
                        f"(differs in: {', '.join(diff) or 'everything'})")
    abstract = jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, like_state)
    try:
      state = self.manager.restore(generation, args=ocp.args.Composite(
          state=ocp.args.StandardRestore(abstract))).state
    except Exception as e:  # noqa: BLE001
      raise CheckpointUnreadable(f"checkpoint {where} is unreadable ({_first_line(e)})") from None
    return state, meta

  def restore_newest(self, like_state, identity: dict, defaults: dict | None = None, *,
                     move_aside: bool = True):
    """(state, meta, skipped) from the newest checkpoint that reads.

    skipped: one line per newer checkpoint that did not read; with move_aside those are
    moved into checkpoints.damaged/ (so the next save of that generation does not meet
    them).  A checkpoint of another configuration is never skipped: that raises.  Raises
    CheckpointUnreadable if none reads.
    """
    skipped = []
    for step in sorted(self.manager.all_steps(), reverse=True):
      try:
        state, meta = self.restore(step, like_state, identity, defaults)
      except CheckpointUnreadable as e:
        skipped.append(f"{e}; skipped it")
        continue
      if skipped and move_aside:
        self._move_aside([s for s in self.manager.all_steps() if s > step])
      return state, meta, skipped
    raise CheckpointUnreadable(skipped[0].removesuffix("; skipped it") if len(skipped) == 1 else
                               f"no checkpoint in {self.folder} reads: " + "; ".join(skipped))

  def _move_aside(self, steps):
    damaged = self.folder.parent / f"{self.folder.name}.damaged"
    damaged.mkdir(exist_ok=True)
    self.manager.close()
    for s in steps:
      target = damaged / str(s)
      n = 1
      while target.exists():
        target, n = damaged / f"{s}.{n}", n + 1
      os.replace(self.folder / str(s), target)
    self.manager = self._manager()

  def close(self):
    self.manager.close()


def _first_line(e: Exception) -> str:
  text = str(e).strip().splitlines()
  return text[0][:200] if text else type(e).__name__
