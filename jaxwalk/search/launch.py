"""Creating and resuming run folders: what `jaxwalk optimize` and `jaxwalk sweep` do, as
functions a script can call.

A new run's defaults are checks.DEFAULTS (the one place they are written, which
OptimizerConfig's fields take); `new_config` resolves the options a user gave into a checked configuration and
`open_run` / `resume_run` create or re-open the folder.  Bad values raise ConfigError with
the option's command-line name, before anything is written.
"""

from __future__ import annotations

import dataclasses
import pathlib

from jaxwalk.assembly.config import ROBOTS_DIR, ConfigError
from jaxwalk.search.optimizer import OptimizerConfig, RunSpec, flat_trial_applies
from jaxwalk.search.checks import (DEFAULTS, DEFAULT_SEED, MAX_SEED, check_duration, check_run_options,
                                   check_speed)
from jaxwalk.search.run import Run

# --- new runs -------------------------------------------------------------------------------

def robot_reference(robot) -> str:
  """How a run's config names its robot: the name of a robot under robots/ (so the run
  resumes from any clone), else the folder's absolute path."""
  folder = robot.cfg.folder
  return folder.name if (ROBOTS_DIR / folder.name).resolve() == folder.resolve() else str(folder)


def init_vector(init: str, robot) -> tuple:
  from jaxwalk.assembly.params import load_params_file
  return tuple(float(v) for v in load_params_file(init, robot.space))


def new_config(robot, targets, *, repeats: int = 1, seed: int | None = None,
               popsize: int | None = None, generations: int | None = None,
               duration: float | None = None, sigma: float | None = None,
               init: str | None = None, reevaluations: int | None = None,
               trials: int | None = None, flat: bool = False, no_pushes: bool = False,
               patience: int | None = None) -> OptimizerConfig:
  """The resolved configuration of a new run: instance k of the len(targets) x repeats
  (target-major) gets seed `seed + k`, so every instance has its own random stream.
  None takes OptimizerConfig's default (patience: off; `jaxwalk sweep` passes
  DEFAULTS["sweep_patience"])."""
  seed = DEFAULT_SEED if seed is None else seed
  pick = lambda v, f: DEFAULTS[f] if v is None else v
  duration = pick(duration, "duration")
  check_run_options(popsize=popsize, generations=generations, sigma=sigma, seed=seed,
                    repeats=repeats, trials=trials, reevaluations=reevaluations,
                    patience=patience)
  check_duration(duration, robot)
  for v in targets:
    check_speed("--speed", v)
  runs = tuple(RunSpec(v, seed + k) for k, v in enumerate(v for v in targets for _ in range(repeats)))
  if runs[-1].seed > MAX_SEED:
    raise ConfigError(f"--seed {seed}: the last instance's seed {runs[-1].seed} is over {MAX_SEED}")
  init = pick(init, "init")
  trials = pick(trials, "trials")
  return OptimizerConfig(robot=robot_reference(robot), runs=runs, popsize=pick(popsize, "popsize"),
                         generations=pick(generations, "generations"), duration=duration,
                         sigma=pick(sigma, "sigma"), init=init, init_params=init_vector(init, robot),
                         reevaluations=pick(reevaluations, "reevaluations"),
                         obstacles=not flat, perturb=not no_pushes, trials=trials,
                         torques=robot.torques.name, patience=pick(patience, "patience"),
                         actuator_fitness=robot.actuator_fitness,
                         flat_trial=flat_trial_applies(not flat, trials))


def open_run(folder, cfg: OptimizerConfig, *, command: str | None = None,
             checkpoint_every: int = 1, devices: int | None = None) -> Run:
  """A new run folder for `cfg` (ConfigError if the folder already holds a run)."""
  return Run(folder, cfg, command=command, checkpoint_every=checkpoint_every, devices=devices)


def resume_run(run_dir, given: dict | None = None, generations: int | None = None, *,
               command: str | None = None, checkpoint_every: int = 1,
               devices: int | None = None) -> Run:
  """Re-open a run folder.  `given`: identity options named again (None: not given), which
  must match the run's config; `generations`: a new budget.  Raises RunFinished for a
  finished run whose checkpoints were pruned."""
  run = Run(run_dir, None, resume=True, command=command, checkpoint_every=checkpoint_every,
            devices=devices)
  stored = dataclasses.asdict(run.cfg)
  clash = [k for k, v in (given or {}).items() if v is not None and stored.get(k) != v]
  if clash:
    run.close()
    raise ConfigError(f"{run_dir} was started with other settings "
                      f"({', '.join(_option_name(k) for k in clash)} differ); resume it without "
                      "them or start a new run")
  if generations is not None and generations != run.cfg.generations:
    run.cfg = dataclasses.replace(run.cfg, generations=generations)
    run._write_config()
  return run


def _option_name(field: str) -> str:
  return {"obstacles": "--flat", "perturb": "--no-pushes"}.get(field, f"--{field}")


def default_run_folder(robot_name: str, speed: float | None, seed: int | None,
                       instances: int = 1) -> pathlib.Path:
  """runs/ROBOT-natural-s0, runs/ROBOT-v0.8-s0; runs/ROBOT-natural-i4-s0 for 4 instances."""
  tag = "natural" if speed is None else f"v{speed:g}"
  if instances > 1:
    tag += f"-i{instances}"
  return pathlib.Path("runs") / f"{robot_name}-{tag}-s{DEFAULT_SEED if seed is None else seed}"
