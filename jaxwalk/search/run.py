"""An optimization run folder and the generation loop that fills it.

    RUN_DIR/config.json     resolved configuration, command, package versions, device
    RUN_DIR/log.jsonl       one line per generation and run (best, mean, stage, speed, ...)
    RUN_DIR/checkpoints/N/  orbax checkpoint after generation N (the latest two are kept)
    RUN_DIR/best.json       for each run, once finished: parameters, metrics, provenance

The loop checkpoints every `checkpoint_every` generations and after the last.  Resuming
restores the latest checkpoint, drops log lines written after it, and continues with the
same RNG keys, so on the same device the result is bit-identical to an uninterrupted run.
A finished sweep may prune its checkpoints (prune_checkpoints); resuming it then raises
RunFinished instead of starting again.

Across several hosts (jax.distributed), every process runs the loop and takes part in the
checkpoints; only process 0 writes config.json, log.jsonl and best.json.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import functools
import gzip
import hashlib
import json
import os
import pathlib
import platform
import shlex
import shutil
import sys
import time
from importlib import metadata
from typing import Callable

import jax
import numpy as np

from jaxwalk.assembly import params as params_mod
from jaxwalk.search import patience as patience_mod
from jaxwalk.search.checkpoint import Checkpoints
from jaxwalk.assembly.config import ConfigError
from jaxwalk.search.optimizer import GenerationStats, OptimizerConfig, Optimizer, RunSpec
from jaxwalk.sim.robot import Robot, load_robot

PACKAGES = ("jaxwalk", "jax", "jaxlib", "mujoco", "mujoco-mjx", "evosax", "optax", "orbax-checkpoint",
            "numpy")


def versions() -> dict:
  out = {}
  for p in PACKAGES:
    try:
      out[p] = metadata.version(p)
    except metadata.PackageNotFoundError:
      out[p] = None
  out["python"] = platform.python_version()
  return out


def device_description(n_devices: int = 1) -> str:
  """'cpu (2 cores, x86_64)', 'gpu NVIDIA H100 80GB HBM3' or, with several, '4 x gpu ...'."""
  d = jax.devices()[0]
  kind = getattr(d, "device_kind", d.platform)
  if d.platform == "cpu":
    text = f"cpu ({os.cpu_count()} cores, {platform.processor() or platform.machine()})"
  else:
    text = f"{d.platform} {kind}"
  if n_devices > 1:
    text = f"{n_devices} x {text}"
  if jax.process_count() > 1:
    text += f" over {jax.process_count()} processes"
  return text


def is_writer() -> bool:
  """Whether this process writes a run's files (process 0 of a multi-host run)."""
  return jax.process_index() == 0


class RunFinished(Exception):
  """Resuming a run that finished and pruned its checkpoints: nothing left to continue."""

  def __init__(self, run_dir: pathlib.Path, generation: int):
    self.dir, self.generation = run_dir, generation
    super().__init__(f"{run_dir} finished at generation {generation}")


def latest_checkpoint_number(run_dir: str | pathlib.Path) -> int:
  """The newest checkpoint's generation (checkpoint folders are named by it), -1 if none."""
  folder = pathlib.Path(run_dir) / "checkpoints"
  if not folder.is_dir():
    return -1
  return max((int(p.name) for p in folder.iterdir() if p.name.isdigit()), default=-1)


def has_checkpoint(run_dir: str | pathlib.Path) -> bool:
  return latest_checkpoint_number(run_dir) >= 0


def finished_generation(run_dir: str | pathlib.Path) -> int | None:
  """The generation a finished run (one with best.json) stopped at, else None."""
  try:
    best = json.loads((pathlib.Path(run_dir) / "best.json").read_text())
  except (OSError, json.JSONDecodeError):
    return None
  runs = best.get("runs", [best]) if isinstance(best, dict) else []
  return int(runs[0]["generations"]) if runs and "generations" in runs[0] else None


def config_to_json(cfg: OptimizerConfig) -> dict:
  d = dataclasses.asdict(cfg)
  d["runs"] = [dataclasses.asdict(r) for r in cfg.runs]
  d["init_params"] = list(cfg.init_params)
  return d


# Fields added to OptimizerConfig after runs were made, with the value those runs had.
LEGACY_DEFAULTS = {"perturb": False, "obstacles": False, "trials": 1,
                   # runs before the torque variants (2026-12-17) walked in today's "legacy"
                   "torques": "legacy",
                   # runs before patience ran every instance to its budget
                   "patience": 0,
                   # runs before the fitness's actuator factor (2026-12-18) scored a walk on
                   # its hardware stops like any other
                   "actuator_fitness": False,
                   # runs before the flat trial (2026-12-18) walked every trial on the bumps
                   "flat_trial": False}


def config_from_json(d: dict) -> OptimizerConfig:
  d = {**LEGACY_DEFAULTS, **d}
  d["runs"] = tuple(RunSpec(**r) for r in d["runs"])
  d["init_params"] = tuple(d.get("init_params", ()))
  return OptimizerConfig(**d)


def robot_for_run(cfg: OptimizerConfig) -> Robot:
  """The robot as the run walks it: its torque variant, and its fitness with or without the
  actuator factor as the run was started (a run keeps one fitness for all its generations)."""
  return _robot_for(cfg.robot, cfg.torques, cfg.actuator_fitness)


@functools.lru_cache(maxsize=None)
def _robot_for(name: str, torques: str, actuator_fitness: bool) -> Robot:
  # Cached, as load_robot is: one Robot object per setting, so compiled functions are shared.
  robot = load_robot(name, torques=torques)
  if robot.actuator_fitness != actuator_fitness:
    robot = dataclasses.replace(robot, actuator_fitness=actuator_fitness)
  return robot


# JAX's own timers of a jit's one-time work: tracing, lowering to MLIR, and the backend
# compile (which also wraps a persistent-cache lookup, so a cache hit counts its load).
_COMPILE_EVENTS = frozenset({"/jax/core/compile/jaxpr_trace_duration",
                             "/jax/core/compile/jaxpr_to_mlir_module_duration",
                             "/jax/core/compile/backend_compile_duration"})


@contextlib.contextmanager
def compile_seconds():
  """Seconds JAX spends tracing, lowering and compiling inside the block: yields a one-entry
  list that the block's compiles add to (JAX's event timers, so the wall of a generation
  can be split into its one-time compile and its walks)."""
  total = [0.0]

  def listener(event: str, duration: float, **_) -> None:
    if event in _COMPILE_EVENTS:
      total[0] += duration

  jax.monitoring.register_event_duration_secs_listener(listener)
  try:
    yield total
  finally:
    jax.monitoring.unregister_event_duration_listener(listener)


def next_generation_guess(walls: list[float], compiles: list[float] | None = None) -> float:
  """Seconds the next generation of a call will likely take, from the walls of the call's
  generations so far and the compile seconds inside each (what --time-budget stops on).

  The compile is paid once, so it is taken out of each wall (compile_seconds).  The call's
  first generation may still carry other one-time work, so it is dropped once a later one is
  known: on the GPU (2026-12-21, three sweeps side by side on one H100) a first generation
  took 200 s and the second 35 s, and 1.5x the first had stopped a 575 s call after 2 of its
  ~10 generations.  Each guess has 1.2x for a margin (1.5x left ~115 s of each 575 s call
  unused on 2026-12-21, four sweeps side by side at ~73 s a generation; a generation that
  overruns still has the call's timeout margin).  Without the compile split, a lone first
  generation is its own bound: on 2026-12-24 nao-sweep's first generation on an H200 took
  268 s with its compile, and that bound stopped it after one generation of a 532 s budget.
  """
  if not walls:
    return 0.0
  compiles = [0.0] * len(walls) if compiles is None else compiles
  uncompiled = [max(w - c, 0.0) for w, c in zip(walls, compiles)]
  if len(walls) == 1:
    return 1.2 * uncompiled[0] if compiles[0] > 0.0 else walls[0]
  return 1.2 * max(uncompiled[1:])


def walked(row: dict) -> bool:
  """Whether a log row's instance walked its generation: one stopped before it did not, and
  its row's walk fields are None (_stats_rows)."""
  return row.get("fallen") is not None


def _stats_rows(gen: int, stats: GenerationStats, wall: float, compile_time: float,
                cfg: OptimizerConfig, progress: list, before: np.ndarray) -> list[dict]:
  """The log rows of one generation.  progress (per run, a patience.Progress, replaced in
  place): among others the stage of the run's best so far, which OptState does not hold: it
  is this generation's best stage whenever this generation's best became the best so far.
  before: (R,) the best so far before this generation.  A run stopped before this generation
  walked none of it (optimizer.generation): its row's walk fields are None, its best so far
  and stage stay.  wall: the generation's seconds, compile_time the compile among them."""
  host = jax.tree_util.tree_map(np.asarray, stats)
  rows = []
  for r, spec in enumerate(cfg.runs):
    p = progress[r]
    walked = p.stopped_at is None
    if walked:
      stage = int(host.best_stage[r]) if host.best_fitness[r] >= host.best_so_far[r] else p.stage
      progress[r] = p = patience_mod.update(
          p, improved=bool(host.best_so_far[r] > before[r]), stage=stage, generation=gen,
          has_target=spec.target_speed is not None, patience=cfg.patience)
    status, rule = patience_mod.status(p, gen, cfg.generations)
    walks = {"best_fitness": float(host.best_fitness[r]), "mean_fitness": float(host.mean_fitness[r]),
             "best_stage": int(host.best_stage[r]), "best_speed": float(host.best_speed[r]),
             "best_cost_of_transport": float(host.best_cot[r]),
             "best_distance": float(host.best_distance[r]), "best_time": float(host.best_time[r]),
             "fallen": float(host.fallen[r])}
    rows.append({
        "generation": gen, "run": r, "target_speed": spec.target_speed, "seed": spec.seed,
        **(walks if walked else dict.fromkeys(walks)), "best_so_far": float(host.best_so_far[r]),
        "best_so_far_stage": p.stage, "unimproved": p.unimproved,
        "status": status, "stopped_by": rule,
        "steps": int(host.steps), "wall_time": wall, "compile_time": compile_time})
  return rows


def _packed(log: pathlib.Path) -> pathlib.Path:
  """Where a kept run's gzipped log lies (LOG.gz beside LOG)."""
  return log.with_name(log.name + ".gz")


def read_log(path: pathlib.Path) -> tuple[list[tuple[str, dict]], int | None]:
  """A log's lines (text, row) up to the first that is not a log row, and that line's number
  (None if none): a line cut by a kill ends the usable log.  A finished run kept in
  docs/provenance/ holds its log gzipped (LOG.gz beside where LOG would be): it is read the same
  way, so that the lent machine's 64 MiB carry is not spent on old records."""
  rows = []
  packed = _packed(path)
  if path.exists():
    text = path.read_text()
  elif packed.exists():
    text = gzip.decompress(packed.read_bytes()).decode()
  else:
    return rows, None
  for n, line in enumerate(text.splitlines(), 1):
    try:
      row = json.loads(line)
      int(row["generation"]), int(row["run"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError):
      return rows, n
    rows.append((line, row))
  return rows, None


def _truncate_log(path: pathlib.Path, generations_done: int, n_runs: int) -> list[list[dict]]:
  """Keep only log lines of generations a checkpoint covers (generation numbers start at 1).
  Returns each run's rows kept, in order."""
  rows = [[] for _ in range(n_runs)]
  packed = _packed(path)
  if not path.exists() and packed.exists():       # a kept run resumed: its log goes on unpacked
    path.write_bytes(gzip.decompress(packed.read_bytes()))
    packed.unlink()
  if not path.exists():
    return rows
  keep = []
  for line, row in read_log(path)[0]:
    if not 0 <= row["run"] < n_runs:
      break
    if row["generation"] <= generations_done:
      rows[row["run"]].append(row)
      keep.append(line)
  path.write_text("".join(l + "\n" for l in keep))
  return rows


def snapshot_best(run_dir: str | pathlib.Path) -> list[dict]:
  """Best parameters so far of each run in a folder, read-only from its latest checkpoint.

  For a run still in progress or stopped before its budget; the folder is not modified.  A
  finished run (best.json, and no checkpoint past the generation it finished at: optimize
  keeps its final checkpoint so the budget can be extended) gives its re-evaluated result.
  """
  run_dir = pathlib.Path(run_dir)
  try:
    saved = json.loads((run_dir / "config.json").read_text())
    cfg = config_from_json(saved["config"])
  except (OSError, json.JSONDecodeError, KeyError, TypeError) as e:
    raise ConfigError(f"{run_dir}: not a readable run folder ({e})") from None
  finished = finished_generation(run_dir)
  if finished is not None and latest_checkpoint_number(run_dir) <= finished:
    return finished_best(run_dir)
  robot = robot_for_run(cfg)
  opt = Optimizer.shared(robot, cfg)
  ckpt = Checkpoints(run_dir / "checkpoints")
  try:
    if ckpt.latest() is None:
      raise ConfigError(f"{run_dir}: no checkpoint yet")
    # Read-only: a damaged newest checkpoint is skipped, not moved.
    state, _, _ = ckpt.restore_newest(opt.init(), cfg.identity(), LEGACY_DEFAULTS, move_aside=False)
    latest = int(state.generation)
  finally:
    ckpt.close()
  best, mean = opt.best_params(state), opt.mean_params(state)
  return [{"robot": robot.name, "torques": robot.torques.name, "params": params_mod.to_named(best[r]),
           "cma_mean": params_mod.to_named(mean[r]),
           "target_speed": spec.target_speed, "seed": spec.seed, "generation": latest,
           "best_fitness_during_search": float(np.asarray(state.best_fitness)[r]),
           "run_dir": str(run_dir), "commands": saved.get("commands", []),
           "note": "snapshot of an unfinished run: 'params' is the best sample so far, "
                   "'cma_mean' the search distribution's mean; neither re-evaluated"}
          for r, spec in enumerate(cfg.runs)]


def finished_best(run_dir: str | pathlib.Path) -> list[dict]:
  """The re-evaluated result of each run of a finished folder (its best.json), in the form
  snapshot_best returns: 'params' the chosen parameters, 'cma_mean' the CMA-ES mean."""
  best = json.loads((pathlib.Path(run_dir) / "best.json").read_text())
  out = []
  for entry in best.get("runs", [best]):
    e = dict(entry)
    e["generation"] = e.get("generations")
    e["cma_mean"] = e.get("candidates", {}).get("cma_mean")
    e["note"] = ("result of a finished run: 'params' is the re-evaluated choice between the "
                 "best sample and the CMA-ES mean (see 'selection')")
    out.append(e)
  return out


def robot_digest(robot) -> str:
  """sha256 of the robot folder's files the model is built from (robot.toml, the MJCF, the
  figures): a resumed run whose robot changed walks another robot from then on."""
  h = hashlib.sha256()
  cfg = robot.cfg
  for path in (cfg.folder / "robot.toml", cfg.mjcf, cfg.figures):
    h.update(path.name.encode() + b"\0")
    h.update(path.read_bytes() if path.is_file() else b"")
  return h.hexdigest()


class Run:
  """A run folder: create or resume, then `loop()`."""

  def __init__(self, run_dir: str | pathlib.Path, cfg: OptimizerConfig | None = None, *,
               resume: bool = False, command: str | None = None, checkpoint_every: int = 1,
               devices: int | None = None):
    self.dir = pathlib.Path(run_dir)
    self.writer = is_writer()
    self.config_path = self.dir / "config.json"
    self.log_path = self.dir / "log.jsonl"
    if checkpoint_every < 1:
      raise ConfigError(f"checkpoint_every must be >= 1, got {checkpoint_every}")
    self.checkpoint_every = checkpoint_every
    if resume:
      if not self.config_path.is_file():
        raise ConfigError(f"{self.dir}: not a run folder (no config.json)")
      try:
        saved = json.loads(self.config_path.read_text())
        stored = config_from_json(saved["config"])
      except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise ConfigError(f"{self.config_path}: unreadable run config ({e})") from None
      if cfg is not None and cfg.identity() != stored.identity():
        diff = sorted(k for k in cfg.identity() if cfg.identity()[k] != stored.identity()[k])
        raise ConfigError(f"{self.dir} was started with other settings (differs in: {', '.join(diff)}); "
                          "resume it without them or start a new run")
      if cfg is not None:
        stored = dataclasses.replace(stored, generations=cfg.generations)
      done = finished_generation(self.dir)
      if done is not None and not has_checkpoint(self.dir):
        raise RunFinished(self.dir, done)
      self.cfg = stored
      self.commands = saved.get("commands", [])
    else:
      if cfg is None:
        raise ValueError("a new run needs a config")
      if self.config_path.exists():
        raise ConfigError(f"{self.dir} already holds a run; pass --resume {self.dir} to continue it "
                          "or choose another --out")
      self.cfg = cfg
      self.commands = []
    self.robot = robot_for_run(self.cfg)
    try:
      self.opt = Optimizer.shared(self.robot, self.cfg, devices=devices)
    except ValueError as e:
      raise ConfigError(str(e)) from None
    digest = robot_digest(self.robot)
    before = next((c["robot_digest"] for c in reversed(self.commands) if "robot_digest" in c), None)
    changed = before is not None and before != digest
    self.commands.append({"command": command or shlex.join(sys.argv),
                          "started": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
                          "device": device_description(self.opt.n_devices), "robot_digest": digest,
                          "versions": versions()})
    self.ckpt = Checkpoints(self.dir / "checkpoints")
    self._closed = False
    self.state = self.opt.init()
    self.warnings: list[str] = []    # what resuming had to skip, for the caller to show
    latest = self.ckpt.latest()
    meta = {}
    if resume and latest is not None:
      self.state, meta, self.warnings = self.ckpt.restore_newest(
          self.state, self.cfg.identity(), LEGACY_DEFAULTS, move_aside=self.writer)
    if changed:
      self.warnings.append(f"the files of robot {self.robot.name} ({self.robot.cfg.folder}) changed "
                           "since this run last started: its next generations walk the changed robot")
    elif not resume and latest is not None:
      raise ConfigError(f"{self.dir}/checkpoints already holds checkpoints")
    # The generations this command walks are the log's rows after this one: with its device,
    # what the wall time of each part of a run on several machines is read from.
    self.commands[-1]["from_generation"] = self.generation
    if self.writer:
      self.dir.mkdir(parents=True, exist_ok=True)
      self._write_config()
    n = len(self.cfg.runs)
    logged = _truncate_log(self.log_path, self.generation, n) if self.writer else [[]] * n
    # Each run's patience.Progress: saved with the checkpoint (so every process of a
    # multi-host run agrees on who is stopped), else -- a checkpoint from before -- replayed
    # from the log.
    if (meta or {}).get("instances") is not None:
      self.progress = patience_mod.from_json(meta["instances"])
    else:
      self.progress = [patience_mod.from_log(rows, spec.target_speed is not None, self.cfg.patience)
                       for rows, spec in zip(logged, self.cfg.runs)]

  def _write_config(self):
    if not self.writer:
      return
    body = {"config": config_to_json(self.cfg), "commands": self.commands, "versions": versions()}
    tmp = self.config_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(body, indent=1) + "\n")
    os.replace(tmp, self.config_path)

  @property
  def generation(self) -> int:
    return int(self.state.generation)

  @property
  def active(self) -> np.ndarray:
    """(R,) bool: the runs patience has not stopped."""
    return np.asarray([p.stopped_at is None for p in self.progress])

  @property
  def done(self) -> bool:
    """The budget is spent or every run has stopped."""
    return self.generation >= self.cfg.generations or not self.active.any()

  def _meta(self) -> dict:
    return {"identity": self.cfg.identity(), "generation": self.generation,
            "instances": patience_mod.to_json(self.progress)}

  def loop(self, on_generation: Callable[[list[dict]], None] | None = None,
           stop_after: int | None = None, time_budget: float | None = None) -> bool:
    """Run generations until the budget is done or patience has stopped every run.  True if
    finished.

    stop_after: at most this many generations in this call; time_budget: seconds of wall
    time, stopping before a generation that would likely overrun it (each generation is
    checkpointed, so a stop is always resumable).
    """
    done_here = 0
    started = time.perf_counter()
    walls: list[float] = []
    compiles: list[float] = []
    while not self.done:
      if stop_after is not None and done_here >= stop_after:
        return False
      if (time_budget is not None
          and time.perf_counter() - started + next_generation_guess(walls, compiles) > time_budget):
        return False
      t0 = time.perf_counter()
      before = np.asarray(self.state.best_fitness)
      with compile_seconds() as compiled:
        state, stats = self.opt.generation(self.state, self.active)
        jax.block_until_ready(state)
      wall = time.perf_counter() - t0
      walls.append(wall)
      compiles.append(compiled[0])
      self.state = state
      gen = self.generation
      rows = _stats_rows(gen, stats, wall, compiled[0], self.cfg, self.progress, before)
      # The log before the checkpoint: a kill between the two leaves rows past the newest
      # checkpoint, which a resume drops (_truncate_log) and writes again, where the other
      # order would leave that generation's rows missing for good.
      if self.writer:
        with self.log_path.open("a") as f:
          for row in rows:
            f.write(json.dumps(row) + "\n")
      if gen % self.checkpoint_every == 0 or self.done:
        self.ckpt.save(gen, self.state, self._meta())
      done_here += 1
      if on_generation is not None:
        on_generation(rows)
    return True

  def finish(self) -> list[dict]:
    """Re-evaluate each run's best (all runs in one batch, Optimizer.select) and write
    best.json.  Returns the per-run results."""
    picks = self.opt.select(self.state, [spec.seed + 1000 for spec in self.cfg.runs])
    results = []
    for r, (spec, pick) in enumerate(zip(self.cfg.runs, picks)):
      p = self.progress[r]
      results.append({
          "robot": self.robot.name,
          "torques": self.robot.torques.name,
          "params": params_mod.to_named(pick["params"]),
          "metrics": pick["nominal"],
          "reevaluations": pick["reevaluations"],
          "selection": pick["selection"],
          "candidates": {k: params_mod.to_named(v) for k, v in pick["candidates"].items()},
          "target_speed": spec.target_speed,
          "seed": spec.seed,
          "generations": self.generation,
          # which rule ended the instance's search (patience.py), after which generation
          "stopped_by": patience_mod.PATIENCE if p.stopped_at is not None else patience_mod.GENERATIONS,
          "stopped_at": self.generation if p.stopped_at is None else p.stopped_at,
          "patience": self.cfg.patience,
          "popsize": self.cfg.popsize,
          "duration": self.cfg.duration,
          "best_fitness_during_search": float(np.asarray(self.state.best_fitness)[r]),
          "run_dir": str(self.dir),
          "commands": self.commands,
          "versions": versions(),
          "device": device_description(self.opt.n_devices),
          "date": datetime.date.today().isoformat(),
      })
    if self.writer:
      out = results[0] if len(results) == 1 else {"runs": results}
      tmp = self.dir / "best.json.tmp"
      tmp.write_text(json.dumps(out, indent=1) + "\n")
      os.replace(tmp, self.dir / "best.json")
    return results

  def prune_checkpoints(self, keep_last: bool = False):
    """Delete the checkpoints of a finished run (or all but the latest, to keep it
    extendable with a larger budget).  Closes the checkpoint manager."""
    self.close()
    folder = self.dir / "checkpoints"
    if not self.writer or not folder.is_dir():
      return
    latest = self.generation if keep_last else None
    # Rename first: a kill mid-delete leaves no half-deleted checkpoint that looks whole.
    trash = self.dir / "checkpoints.pruning"
    if keep_last:
      trash.mkdir(exist_ok=True)
      for p in folder.iterdir():
        if p.name != str(latest):
          os.replace(p, trash / p.name)
    else:
      os.replace(folder, trash)
    shutil.rmtree(trash, ignore_errors=True)

  def close(self):
    if not self._closed:
      self._closed = True
      self.ckpt.close()
