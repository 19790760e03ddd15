"""Checkpoints of an optimization run with orbax-checkpoint.

A checkpoint holds the whole OptState (CMA-ES state, RNG keys, best so far, generation
count) and, as JSON, the run's identity (robot, runs, popsize, duration, ...).  orbax
writes each checkpoint into a temporary folder and renames it when complete, so a run
killed mid-write leaves the previous checkpoint intact.  Restoring refuses, in one line,
a checkpoint that cannot be read or that belongs to another robot or configuration.
"""

from __future__ import annotations

import pathlib

import jax
import orbax.checkpoint as ocp

from jaxwalk.assembly.config import ConfigError


class Checkpoints:
  def __init__(self, folder: str | pathlib.Path, keep: int = 2):
    self.folder = pathlib.Path(folder).resolve()
    opts = ocp.CheckpointManagerOptions(max_to_keep=keep, enable_async_checkpointing=False,
                                        create=True)
    self.manager = ocp.CheckpointManager(self.folder, options=opts)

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
      raise ConfigError(f"checkpoint {where} is unreadable ({_first_line(e)})") from None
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
      raise ConfigError(f"checkpoint {where} is unreadable ({_first_line(e)})") from None
    return state, meta

  def close(self):
    self.manager.close()


def _first_line(e: Exception) -> str:
  text = str(e).strip().splitlines()
  return text[0][:200] if text else type(e).__name__
