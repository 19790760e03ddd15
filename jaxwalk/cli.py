"""Command line: `jaxwalk rollout | optimize | sweep | evaluate | report | repeats | results | demo | best | ship | import-urdf`.

Bad input (an unknown robot, a broken robot.toml, parameters of the wrong length or outside
their bounds, a params file that is not JSON, a reversed speed range, a number out of its
range or not finite, an option value that does not parse) ends with one line `error: ...` on
stderr and exit code 2, never a traceback, and before anything is written.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import shlex
import sys
from typing import Optional

import typer
from typer.core import TyperGroup

from jaxwalk.assembly.config import DEFAULT_ROBOT, ConfigError
from jaxwalk.search.checks import (DEFAULTS, MAX_SPEED, check_duration, check_number,
                                   check_run_options, check_seed, check_speed)

SUMMARY_FROM = 5          # instances from which the progress prints one line per generation


class _OneLineErrors(TyperGroup):
  """Usage errors (an option value that does not parse, an unknown option) as one line
  `error: ...` with exit code 2, like every other bad input; help and exits as usual."""

  def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
    if not standalone_mode:
      return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
    from typer._click.exceptions import NoArgsIsHelpError, UsageError   # typer's own click
    try:
      code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
    except NoArgsIsHelpError as e:     # the help is already printed
      sys.exit(e.exit_code)
    except UsageError as e:
      where = f" (see '{e.ctx.command_path} --help')" if e.ctx is not None else ""
      typer.echo(f"error: {' '.join(e.format_message().split())}{where}", err=True)
      sys.exit(2)
    sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(cls=_OneLineErrors, add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  pretty_exceptions_enable=False,
                  help="Muscle-reflex walking controllers for humanoid robots: simulated on their MuJoCo models (the planar engine; MJX as the reference) and optimized by CMA-ES.")


def _fail(message: str):
  typer.echo(f"error: {message}", err=True)
  raise typer.Exit(code=2)


def _command() -> str:
  return "jaxwalk " + shlex.join(sys.argv[1:])


def parse_speeds(text: str) -> list[float]:
  """'0.5:0.9' (step 0.1), '0.5:0.9:0.05' or '0.5,0.7,0.9' -> speeds in m/s."""
  try:
    if ":" in text:
      parts = [float(p) for p in text.split(":")]
      if len(parts) not in (2, 3) or not all(math.isfinite(p) for p in parts):
        raise ValueError
      lo, hi = parts[0], parts[1]
      step = parts[2] if len(parts) == 3 else 0.1
      if step <= 0:
        raise ConfigError(f"speed range {text!r}: the step must be positive")
      if hi < lo:
        raise ConfigError(f"speed range {text!r} runs backwards; write it low:high, e.g. {hi:g}:{lo:g}")
      n = int(round((hi - lo) / step))
      if n > 1000:
        raise ConfigError(f"speed range {text!r} has {n + 1} speeds; at most 1001")
      if abs(lo + n * step - hi) > 1e-6:
        raise ConfigError(f"speed range {text!r}: {hi:g} is not reached in steps of {step:g} from {lo:g}")
      speeds = [round(lo + k * step, 6) for k in range(n + 1)]
    else:
      speeds = [float(p) for p in text.split(",") if p.strip()]
  except ConfigError:
    raise
  except ValueError:
    raise ConfigError(f"speed range {text!r}: expected LOW:HIGH[:STEP] or a comma list of m/s") from None
  if not speeds:
    raise ConfigError(f"speed range {text!r} is empty")
  bad = [v for v in speeds if not (math.isfinite(v) and 0.0 < v < MAX_SPEED)]
  if bad:
    raise ConfigError(f"speed range {text!r}: {bad[0]:g} m/s is not a walking speed "
                      f"(0 < v < {MAX_SPEED:g})")
  if len(set(speeds)) != len(speeds):
    raise ConfigError(f"speed range {text!r} names a speed twice")
  return speeds


@app.command()
def rollout(robot: str = typer.Option(DEFAULT_ROBOT, help="robot name under robots/ or a robot folder"),
            params: str = typer.Option("mid", help="params JSON file, 'mid' or 'gh10'"),
            duration: float = typer.Option(60.0, help="simulated seconds"),
            speed: Optional[float] = typer.Option(None, help="target speed for the fitness [m/s]"),
            seed: Optional[int] = typer.Option(None, help="random initial push (none: nominal start)"),
            json_out: bool = typer.Option(False, "--json", help="print the metrics as one JSON object"),
            torques: Optional[str] = typer.Option(None, help="torque variant (honest, legacy, "
                                                  "soft_on_joint; default: the params file's, else honest)")):
  """Simulate one walk and print its metrics."""
  try:
    check_speed("--speed", speed)
    check_seed("--seed", seed)
    from jaxwalk.assembly.params import file_torques, load_params_file
    from jaxwalk.sim.robot import load_robot
    r = load_robot(robot, torques=torques or file_torques(params))
    x = load_params_file(params, r.space)
    check_duration(duration, r)
  except ConfigError as e:
    _fail(str(e))
  import jax
  from jaxwalk.sim.rollout import rollout as run_rollout
  key = None if seed is None else jax.random.PRNGKey(seed)
  out = run_rollout(r, x, target_speed=speed, duration=duration, key=key)
  if json_out:
    typer.echo(json.dumps(out))
  else:
    for k, v in out.items():
      typer.echo(f"{k:>18}: {v}")


class _Progress:
  """Per generation, one line per instance (best, mean, stage, speed, CoT, wall time), or,
  from SUMMARY_FROM instances on, one line over all of them (best and median fitness, how
  many are at their target, fallen share); under a live bar when stderr is a terminal."""

  def __init__(self, cfg, total: int, start: int):
    import jax
    from rich.console import Console
    self.cfg, self.total, self.start = cfg, total, start
    # Of a multi-host run, process 0 speaks for all.
    self.console = Console(stderr=True, highlight=False, soft_wrap=True,
                           quiet=jax.process_index() != 0)
    self.bar = None

  def __enter__(self):
    if self.console.is_terminal and not self.console.quiet:
      from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
      self.bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                          TimeElapsedColumn(), console=self.console)
      self.bar.start()
      self.task = self.bar.add_task("generations", total=self.total, completed=self.start)
    return self

  def __exit__(self, *exc):
    if self.bar is not None:
      self.bar.stop()

  def print(self, text: str):
    self.console.print(text)

  def __call__(self, rows):
    from jaxwalk.search.run import walked
    from jaxwalk.search.sweep import generation_summary
    if not rows:
      return
    s = generation_summary(rows)
    target = f"at target {s['at_target']}/{s['with_target']}" if s["with_target"] else "no targets"
    if len(rows) >= SUMMARY_FROM:
      self.console.print(
          f"gen {s['generation']:>4}/{self.total} {s['instances']} instances  best {s['best']:7.2f} "
          f"median {s['median']:7.2f}  {target}  fell {100 * s['fallen']:3.0f}%  "
          f"so far {s['best_so_far']:7.2f}  {_wall(s)}{_stops(s)}")
    else:
      for row in rows:
        tag = "natural" if row["target_speed"] is None else f"v={row['target_speed']:g}"
        tag = f"{tag}/s{row['seed']}" if len(self.cfg.runs) > 1 else tag
        if not walked(row):                   # stopped before this generation
          self.console.print(f"gen {row['generation']:>4}/{self.total} {tag:>12}  stopped "
                             f"({row['stopped_by']})  so far {row['best_so_far']:7.2f}")
          continue
        self.console.print(
            f"gen {row['generation']:>4}/{self.total} {tag:>12}  best {row['best_fitness']:7.2f} "
            f"mean {row['mean_fitness']:7.2f}  stage {row['best_stage']}  "
            f"v {row['best_speed']:5.2f} m/s  CoT {row['best_cost_of_transport']:6.2f}  "
            f"fell {100 * row['fallen']:3.0f}%  so far {row['best_so_far']:7.2f}  "
            f"{_wall(row)}"
            + (f"  stopped ({row['stopped_by']})" if row.get("status") == "stopped" else ""))
    if self.bar is not None:
      self.bar.update(self.task, completed=s["generation"],
                      description=f"best so far {s['best_so_far']:7.2f}, {target}, "
                                  f"last generation {s['wall_time']:.1f} s")


def _wall(row: dict) -> str:
  """A generation's seconds, with the compile among them when it had one (logs before
  2026-12-24 have no compile_time)."""
  compile_time = row.get("compile_time") or 0.0
  return f"{row['wall_time']:6.1f} s" + (f" ({compile_time:.0f} s compile)" if compile_time >= 1.0 else "")


def _stops(s: dict) -> str:
  """'  stopped 3 (patience 2, generations 1)' of a generation summary; '' while all run."""
  if not s["stopped"]:
    return ""
  rules = ", ".join(f"{k} {v}" for k, v in s["stopped_by"].items())
  return f"  stopped {s['stopped']} ({rules})"


def _run_optimizer(run, stop_after, time_budget, header: str, *, sweep: bool, keep_checkpoint: bool):
  with _Progress(run.cfg, run.cfg.generations, run.generation) as progress:
    progress.print(header)
    finished = run.loop(on_generation=progress, stop_after=stop_after, time_budget=time_budget)
    if not finished:
      progress.print(f"stopped after generation {run.generation}; continue with --resume {run.dir}")
      return None
    if run.generation < run.cfg.generations:
      progress.print(f"every instance stopped by patience ({run.cfg.patience} generations without "
                     f"improvement at its final stage), at generation {run.generation} of "
                     f"{run.cfg.generations}")
    progress.print(f"re-evaluating the best of {'each instance' if len(run.cfg.runs) > 1 else 'the run'} ...")
    results = run.finish()
    if len(results) <= SUMMARY_FROM:
      for res in results:
        m = res["metrics"]
        progress.print(f"best ({'natural' if res['target_speed'] is None else res['target_speed']}"
                       f"{'' if len(results) == 1 else ', s' + str(res['seed'])}): "
                       f"fitness {m['fitness']:.2f}, stage {m['stage']}, distance {m['distance']:.2f} m, "
                       f"speed {m['average_speed']:.3f} m/s, CoT {m['cost_of_transport']}, fell {m['fell']}; "
                       f"stopped by {res['stopped_by']} after generation {res['stopped_at']}")
    progress.print(f"wrote {run.dir / 'best.json'}")
    if sweep:
      from jaxwalk.search.sweep import write_sweep
      progress.print("replaying every instance's best (one recorded batch) for its strides ...")
      path = write_sweep(run.dir, run.opt, results, write=run.writer)
      if run.writer:
        for line in _summary_lines(json.loads(path.read_text())):
          progress.print(line)
        from jaxwalk.search.sweep import missing_plots
        missing = missing_plots(run.dir)
        progress.print(f"wrote {path}, {path.with_suffix('.csv').name}, "
                       + ("" if missing else "speed.png, cot.png, stride.png ") + f"and best/ in {run.dir}")
        if missing:
          progress.print(f"drew no plots (no matplotlib here): `jaxwalk sweep --resume {run.dir}` "
                         "draws them from summary.json where it is installed")
      run.prune_checkpoints(keep_last=keep_checkpoint)
      progress.print("kept the final checkpoint (--keep-checkpoint)" if keep_checkpoint
                     else "removed the checkpoints (the sweep is finished)")
  return results


def _summary_lines(data: dict) -> list[str]:
  """The per-speed table of a sweep summary, for the terminal."""
  fmt = lambda s, d=3: "-" if s["mean"] is None else (
      f"{s['mean']:.{d}f}" + ("" if s["sd"] is None else f" +- {s['sd']:.{d}f}"))
  lines = [f"{'target':>8} {'reached':>8}  {'speed [m/s]':>16}  {'stride [m]':>16}  "
           f"{'period [s]':>16}  {'CoT [J/(m kg)]':>16}"]
  for row in data["speeds"]:
    t = "natural" if row["target_speed"] is None else f"{row['target_speed']:g}"
    reached = "-" if row["reached"] is None else f"{row['reached']}/{row['repeats']}"
    lines.append(f"{t:>8} {reached:>8}  {fmt(row['speed']):>16}  {fmt(row['stride_length']):>16}  "
                 f"{fmt(row['stride_period']):>16}  {fmt(row['cost_of_transport'], 2):>16}")
  return lines


_RUN_OPTIONS = dict(
    popsize=typer.Option(None, help=f"particles per run [{DEFAULTS['popsize']}]"),
    generations=typer.Option(None, help=f"generation budget [{DEFAULTS['generations']}]; on "
                                        "--resume, a new budget (a smaller one finishes the run now)"),
    duration=typer.Option(None, help=f"simulated seconds per rollout [{DEFAULTS['duration']:g}]"),
    seed=typer.Option(None, help=f"random seed [{DEFAULTS['seed']}]; instance k gets seed + k"),
    sigma=typer.Option(None, help=f"initial CMA-ES step in the unit box [{DEFAULTS['sigma']:g}]"),
    init=typer.Option(None, help=f"start of the search: gh10, mid or a params JSON [{DEFAULTS['init']}]"),
    trials=typer.Option(None, help=f"walks per particle, each with its own push; the particle's "
                                   f"fitness is their mean [{DEFAULTS['trials']}]"),
    flat=typer.Option(False, "--flat", help="search on flat ground (default: a row of small "
                                            "bumps, a new phase every generation)"),
    no_pushes=typer.Option(False, "--no-pushes", help="no random initial push in the search's walks"),
    checkpoint_every=typer.Option(1, help="generations between checkpoints"),
    reevaluations=typer.Option(None, help=f"noisy re-runs of each best at the end [{DEFAULTS['reevaluations']}]"),
    stop_after=typer.Option(None, help="stop (resumably) after this many generations"),
    time_budget=typer.Option(None, help="stop (resumably) before this many seconds pass"),
    devices=typer.Option(None, help="spread each generation's batch over this many of the "
                                    "visible devices [all, or $JAXWALK_DEVICES]"),
)


def _patience_option(default: int):
  return typer.Option(None, help="stop an instance once its best so far is at its final stage "
                                 "(its target speed; natural speed: the CoT stage) and has not "
                                 "improved for this many generations; the run ends when every "
                                 f"instance has stopped; 0: off [{default}]")


@app.command()
def optimize(robot: str = typer.Option(DEFAULT_ROBOT, help="robot name under robots/ or a robot folder"),
             speed: Optional[float] = typer.Option(None, help="target speed [m/s] (adds stages 3 and 4)"),
             instances: Optional[int] = typer.Option(
                 None, help=f"independent CMA-ES instances (seeds seed, seed+1, ...) in one batch, "
                            f"a restart strategy [{DEFAULTS['instances']}]"),
             popsize: Optional[int] = _RUN_OPTIONS["popsize"],
             generations: Optional[int] = _RUN_OPTIONS["generations"],
             duration: Optional[float] = _RUN_OPTIONS["duration"],
             seed: Optional[int] = _RUN_OPTIONS["seed"],
             sigma: Optional[float] = _RUN_OPTIONS["sigma"],
             init: Optional[str] = _RUN_OPTIONS["init"],
             trials: Optional[int] = _RUN_OPTIONS["trials"],
             flat: bool = _RUN_OPTIONS["flat"],
             no_pushes: bool = _RUN_OPTIONS["no_pushes"],
             out: Optional[pathlib.Path] = typer.Option(None, help="run folder (default runs/ROBOT-...)"),
             resume: Optional[pathlib.Path] = typer.Option(None, help="continue the run in this folder"),
             checkpoint_every: int = _RUN_OPTIONS["checkpoint_every"],
             reevaluations: Optional[int] = _RUN_OPTIONS["reevaluations"],
             stop_after: Optional[int] = _RUN_OPTIONS["stop_after"],
             time_budget: Optional[float] = _RUN_OPTIONS["time_budget"],
             devices: Optional[int] = _RUN_OPTIONS["devices"],
             patience: Optional[int] = _patience_option(DEFAULTS["patience"])):
  """CMA-ES over the 20 open parameters, checkpointed every generation."""
  def targets(name):
    from jaxwalk.search.launch import default_run_folder
    check_speed("--speed", speed)
    return [speed], out or default_run_folder(name, speed, seed, instances or 1)
  _optimizer_command(
      targets, robot=robot, repeats=instances, popsize=popsize, generations=generations,
      duration=duration, seed=seed, sigma=sigma, init=init, trials=trials, flat=flat,
      no_pushes=no_pushes, resume=resume, checkpoint_every=checkpoint_every,
      reevaluations=reevaluations, stop_after=stop_after, time_budget=time_budget,
      devices=devices, patience=patience, sweep=False, keep_checkpoint=True)


@app.command()
def sweep(robot: str = typer.Option(DEFAULT_ROBOT, help="robot name under robots/ or a robot folder"),
          speeds: str = typer.Option("0.5:0.9", help="LOW:HIGH[:STEP] (step 0.1) or a comma list [m/s]"),
          natural: bool = typer.Option(False, help="also optimize at natural speed (no target)"),
          repeats: Optional[int] = typer.Option(
              None, help=f"independent runs per speed (the thesis ran 4) [{DEFAULTS['repeats']}]"),
          popsize: Optional[int] = _RUN_OPTIONS["popsize"],
          generations: Optional[int] = _RUN_OPTIONS["generations"],
          duration: Optional[float] = _RUN_OPTIONS["duration"],
          seed: Optional[int] = _RUN_OPTIONS["seed"],
          sigma: Optional[float] = _RUN_OPTIONS["sigma"],
          init: Optional[str] = _RUN_OPTIONS["init"],
          trials: Optional[int] = _RUN_OPTIONS["trials"],
          flat: bool = _RUN_OPTIONS["flat"],
          no_pushes: bool = _RUN_OPTIONS["no_pushes"],
          out: Optional[pathlib.Path] = typer.Option(
              None, help="sweep folder (default sweeps/ROBOT/vLOW-HIGH-rREPEATS)"),
          resume: Optional[pathlib.Path] = typer.Option(None, help="continue the sweep in this folder"),
          checkpoint_every: int = _RUN_OPTIONS["checkpoint_every"],
          reevaluations: Optional[int] = _RUN_OPTIONS["reevaluations"],
          stop_after: Optional[int] = _RUN_OPTIONS["stop_after"],
          time_budget: Optional[float] = _RUN_OPTIONS["time_budget"],
          devices: Optional[int] = _RUN_OPTIONS["devices"],
          patience: Optional[int] = _patience_option(DEFAULTS["sweep_patience"]),
          keep_checkpoint: bool = typer.Option(
              False, help="keep the final checkpoint once finished (to extend the budget later)")):
  """Speed sweep (thesis 5.4): a CMA-ES per (speed, repeat), all in one batch per generation.

  Then the statistics over the repeats of each speed and the plots, in
  sweeps/ROBOT/NAME/ (summary.json, summary.csv, speed.png, cot.png, stride.png, best/).
  """
  reps = DEFAULTS["repeats"] if repeats is None else repeats

  def targets(name):
    from jaxwalk.search.sweep import default_name
    values = parse_speeds(speeds)
    folder = out or pathlib.Path("sweeps") / name / default_name(
        values, natural=natural, repeats=reps, seed=DEFAULTS["seed"] if seed is None else seed)
    return ([None] if natural else []) + values, folder
  _optimizer_command(targets, robot=robot, repeats=reps, popsize=popsize,
                     generations=generations, duration=duration, seed=seed, sigma=sigma, init=init,
                     trials=trials, flat=flat, no_pushes=no_pushes,
                     resume=resume, checkpoint_every=checkpoint_every, reevaluations=reevaluations,
                     stop_after=stop_after, time_budget=time_budget, devices=devices,
                     patience=patience, sweep=True, keep_checkpoint=keep_checkpoint)


def _optimizer_command(targets, *, robot, repeats, popsize, generations, duration, seed, sigma, init,
                       trials, flat, no_pushes, resume, checkpoint_every, reevaluations, stop_after,
                       time_budget, devices, patience, sweep, keep_checkpoint):
  """Create (or resume) a run folder (search.launch) and run it.  `targets(robot_name)`
  gives the target speeds (None for natural) and the default folder of a new run.  Every
  option is checked before anything is written."""
  from jaxwalk.search.sharding import init_distributed
  init_distributed()
  try:
    check_run_options(popsize=popsize, generations=generations, sigma=sigma, seed=seed,
                      instances=None if sweep else repeats, repeats=repeats if sweep else None,
                      trials=trials, reevaluations=reevaluations,
                      checkpoint_every=checkpoint_every, stop_after=stop_after,
                      time_budget=time_budget, devices=devices, patience=patience)
    if trials is not None and trials > 1 and flat and no_pushes:
      # Nothing tells a particle's walks apart: K trials would be one walk K times over.
      raise ConfigError(f"--trials {trials}: on --flat ground with --no-pushes every trial is the "
                        "same walk; drop one of them or use one trial")
    from jaxwalk.search import launch
    from jaxwalk.search.run import RunFinished
    if resume is not None:
      if duration is not None and not math.isfinite(duration):
        raise ConfigError(f"--duration {duration}: must be a finite number of seconds")
      if repeats is not None and not sweep:
        raise ConfigError("--instances cannot change on --resume (the run's instances are fixed)")
      given = dict(popsize=popsize, duration=duration, sigma=sigma, init=init, trials=trials,
                   obstacles=False if flat else None, perturb=False if no_pushes else None,
                   patience=patience)
      try:
        run = launch.resume_run(resume, given, generations, command=_command(),
                                checkpoint_every=checkpoint_every, devices=devices)
      except RunFinished as done:
        if generations is None or generations <= done.generation:
          what = "summary.json, best/" if (done.dir / "summary.json").is_file() else "best.json"
          from jaxwalk.search import sweep as sweep_mod
          if sweep and (done.dir / "summary.json").is_file():
            before = json.loads((done.dir / "summary.json").read_text())
            data = sweep_mod.resummarize(done.dir)
            if data is not None:
              count = lambda d: sum(bool(i["reached"]) for i in d["instances"])
              typer.echo(f"rewrote {done.dir}'s summary (no replay) under today's definition of a "
                         f"target reached ({data['reached_definition']}): {count(data)} of "
                         f"{len(data['instances'])} instances reached, {count(before)} before", err=True)
          if sweep and (done.dir / "summary.json").is_file() and sweep_mod.missing_plots(done.dir):
            # finished where matplotlib was not (the GPU machine): draw what it could not
            data = json.loads((done.dir / "summary.json").read_text())
            if sweep_mod.draw_plots(done.dir, data):
              typer.echo(f"drew {', '.join(sweep_mod.PLOTS)} in {done.dir} from its summary.json", err=True)
          typer.echo(f"{done.dir} is finished (generation {done.generation}); its results are in "
                     f"{what}. Nothing to resume.", err=True)
          return
        raise ConfigError(f"{done.dir} finished at generation {done.generation} and kept no "
                          f"checkpoint, so it cannot go on to {generations}; start a new sweep "
                          "from one of its best files with --init") from None
    else:
      from jaxwalk.sim.robot import load_robot
      r = load_robot(robot)
      speeds, folder = targets(r.name)
      cfg = launch.new_config(r, speeds, repeats=repeats or 1, seed=seed, popsize=popsize,
                              generations=generations, duration=duration, sigma=sigma, init=init,
                              reevaluations=reevaluations, trials=trials, flat=flat,
                              no_pushes=no_pushes,
                              patience=DEFAULTS["sweep_patience"] if sweep and patience is None
                              else patience)
      run = launch.open_run(folder, cfg, command=_command(), checkpoint_every=checkpoint_every,
                            devices=devices)
  except ConfigError as e:
    _fail(str(e))
  for w in run.warnings:
    typer.echo(f"warning: {w}", err=True)
  n_speeds = len(dict.fromkeys(spec.target_speed for spec in run.cfg.runs))
  shape = (f"{len(run.cfg.runs)} instances ({n_speeds} speeds x {len(run.cfg.runs) // n_speeds} repeats)"
           if sweep and len(run.cfg.runs) % n_speeds == 0 else f"{len(run.cfg.runs)} run(s)")
  ground = ("flat ground" if not run.cfg.obstacles else "bumps") + (
      "" if run.cfg.perturb else ", no pushes") + (f", {run.cfg.trials} walks per particle"
                                                   if run.cfg.trials > 1 else "") + (
      " (the first on flat ground)" if run.cfg.flat_trial else "") + (
      f", patience {run.cfg.patience}" if run.cfg.patience else "") + (
      "" if run.cfg.actuator_fitness or run.robot.torques.legacy_replay
      else ", fitness without the actuator factor (a run from before it)")
  header = (f"{run.dir}: {run.robot.name}, {shape} x {run.cfg.popsize} particles in one batch "
            f"over {run.opt.n_devices} device(s), {run.cfg.duration:g} s rollouts on {ground}, "
            f"generation {run.generation}/{run.cfg.generations}")
  try:
    _run_optimizer(run, stop_after, time_budget, header, sweep=sweep, keep_checkpoint=keep_checkpoint)
  finally:
    run.close()


def _params_source(source: str, robot_option: str | None, torques: str | None = None):
  """(robot, params) from a params JSON (its 'robot' key picks the robot, its 'torques' the
  torque variant unless `torques` names one), 'mid'/'gh10', or a run folder (its best.json)."""
  from jaxwalk.assembly.params import file_torques, load_params_file
  from jaxwalk.sim.robot import load_robot
  from jaxwalk.search.sweep import is_sweep
  path = pathlib.Path(source)
  if path.is_dir():
    if is_sweep(path):
      files = sorted((path / "best").glob("*.json"))
      example = f"e.g. {files[0]}" if files else "e.g. a best file written with 'jaxwalk best'"
      raise ConfigError(f"{path} is a sweep folder: pass one of its best files "
                        f"({example}), or the sweep to --compare")
    if not (path / "best.json").is_file():
      raise ConfigError(f"{path}: no best.json (an unfinished run? use 'jaxwalk best {path} --out FILE')")
    path = path / "best.json"
  name = robot_option
  if name is None and path.is_file():
    try:
      name = json.loads(path.read_text()).get("robot")
    except (json.JSONDecodeError, AttributeError):
      name = None
  r = load_robot(name or DEFAULT_ROBOT, torques=torques or file_torques(path))
  return r, load_params_file(path if path.is_file() else source, r.space)


def _compare_entries(source: str) -> list[tuple]:
  """(label, robot, params) rows of one --compare value: a params file or run folder, or a
  sweep folder (one row per target speed, see sweep.representatives)."""
  from jaxwalk.search.sweep import is_sweep, representatives
  path = pathlib.Path(source)
  if not (path.is_dir() and is_sweep(path)):
    return [(source, *_params_source(source, None))]
  from jaxwalk.assembly.params import NAMES
  from jaxwalk.sim.robot import load_robot
  rows = []
  for label, entry in representatives(path):
    r = load_robot(entry.get("robot") or DEFAULT_ROBOT)
    x = r.space.check([entry["params"][n] for n in NAMES], where=f"{path}: {label}")
    rows.append((f"{path.name}: {label}", r, x))
  return rows


@app.command()
def report(source: str = typer.Argument(..., help="params JSON, 'mid'/'gh10', or a run folder"),
           robot: Optional[str] = typer.Option(None, help=f"robot (default: the file's 'robot', else {DEFAULT_ROBOT})"),
           out: pathlib.Path = typer.Option(pathlib.Path("out/report"), help="output folder"),
           duration: float = typer.Option(60.0),
           compare: Optional[list[str]] = typer.Option(
               None, "--compare", help="more params files, run folders or sweep folders (one "
                                       "walk per target speed) to overlay"),
           video: bool = typer.Option(True, "--video/--no-video")):
  """Gait analysis report (thesis chapter 5): HTML, figures, video and JSON."""
  try:
    r, x = _params_source(source, robot)
    others = [row for c in compare or [] for row in _compare_entries(c)]
    check_duration(duration, r)
  except ConfigError as e:
    _fail(str(e))
  from jaxwalk.analysis import report as rep
  if others:
    summaries = [pathlib.Path(c) / "summary.json" for c in compare or []]
    sweeps = [(f"{p.parent.name} ({d['robot']})", d) for p in summaries if p.is_file()
              for d in [json.loads(p.read_text())]]
    page = rep.write_comparison([(source, r, x), *others], out, duration=duration, sweeps=sweeps)
  else:
    page = rep.write_report(r, x, out, duration=duration, title=f"{r.name}: {source}", video=video)
    for line in rep.summary_lines(json.loads((page.parent / "report.json").read_text())):
      typer.echo(line)
  typer.echo(f"wrote {page}")


@app.command()
def evaluate(source: str = typer.Argument(..., help="params JSON, 'mid'/'gh10', or a run folder"),
             robot: Optional[str] = typer.Option(None, help=f"robot (default: the file's 'robot', else {DEFAULT_ROBOT})"),
             pushes: int = typer.Option(8, help="walks with a random initial push"),
             seed: int = typer.Option(0, help="seed of the pushes"),
             bump_phases: int = typer.Option(0, help="walks on the lowest row of bumps moved on by "
                                             "(k + 1/2)/N of its period, k < N"),
             json_out: bool = typer.Option(False, "--json", help="print the rows as one JSON list"),
             torques: Optional[str] = typer.Option(None, help="torque variant (honest, legacy, "
                                                   "soft_on_joint; default: the params file's, else honest)")):
  """Robustness table: flat 60 and 90 s, random pushes, rows of bumps, small slopes; per
  joint of the flat walk what it went through (stops, soft limits, saturation, speed)."""
  try:
    r, x = _params_source(source, robot, torques)
    check_number("--pushes", pushes, 0, 1000, what="pushed walks")
    check_number("--bump-phases", bump_phases, 0, 1000, what="shifted rows of bumps")
    check_seed("--seed", seed)
  except ConfigError as e:
    _fail(str(e))
  from jaxwalk.analysis import evaluate as ev
  rows = ev.evaluate(r, x, pushes=pushes, seed=seed, bump_phases=bump_phases)
  if json_out:
    typer.echo(json.dumps(rows))
  else:
    typer.echo(f"{r.name}: {source} (torques: {r.torques.name})")
    typer.echo(ev.table(rows))
    typer.echo("")
    typer.echo(ev.joint_table(rows[0]))


@app.command()
def repeats(run_dir: pathlib.Path = typer.Argument(..., help="a run folder of several instances"),
            pushes: int = typer.Option(8, help="walks with a random initial push"),
            seed: int = typer.Option(0, help="seed of the pushes"),
            out: Optional[pathlib.Path] = typer.Option(None, help="write the whole result here (JSON)")):
  """The instances of one experiment side by side (thesis Fig. 5.1): each one's best over the
  evaluate set and its gait, the mean and SD over the instances, and which one to ship."""
  try:
    check_number("--pushes", pushes, 0, 1000, what="pushed walks")
    check_seed("--seed", seed)
    from jaxwalk.analysis import repeats as rp
    from jaxwalk.sim.robot import load_robot
    entries = rp.entries_of(run_dir)
    robot = load_robot(entries[0]["robot"], torques=entries[0].get("torques"))
  except ConfigError as e:
    _fail(str(e))
  result = rp.repeats(robot, entries, pushes=pushes, seed=seed, echo=typer.echo)
  result["run_dir"] = str(run_dir)
  typer.echo(f"{robot.name}: {run_dir}, {len(entries)} instances (torques: {robot.torques.name})")
  typer.echo(rp.table(result))
  k = result["chosen"]
  # choose ranks a gait on its actuators first, so a fallen choice may hide a leaning walker.
  walker = any(not r["fell"] for r in result["instances"])
  if result["instances"][k]["fell"]:
    typer.echo("\nno instance walks the flat 60 s" + (" without leaning on a hardware stop"
               if walker else "") + ": nothing to ship")
  elif not robot.torques.legacy_replay and rp.leans_on_stops(result["instances"][k]):
    typer.echo(f"\nevery instance that walks leans on a hardware stop (instance {k}: "
               f"{result['instances'][k]['off_actuator']:.1f}% of one joint's torque impulse off "
               "its actuator): jaxwalk ship would refuse it, nothing to ship")
  else:
    typer.echo(f"\nto ship: jaxwalk ship {run_dir} --run {k} --out robots/{robot.name}/params/natural.json")
  if out is not None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, default=float) + "\n")
    typer.echo(f"wrote {out}")


ROBOTS_DEFAULT = "coman,nao,walkman,atlas"


@app.command()
def results(robots: str = typer.Option(ROBOTS_DEFAULT, help="robots to replay, comma-separated"),
            only: bool = typer.Option(False, help="replay only --robots and keep the file's other "
                                                  "robots' sections as they are"),
            pushes: int = typer.Option(8, help="walks with a random initial push"),
            sweeps: bool = typer.Option(False, help="replay nothing: write the finished speed "
                                                    "sweeps' section anew and keep the rest"),
            out: Optional[pathlib.Path] = typer.Option(None, help="the file to write [docs/results.md]")):
  """Write docs/results.md: every robot's shipped natural gait replayed next to the thesis's
  numbers (speed, CoT, strides, human-curve correlations, the evaluate table, the repeats),
  then the finished speed sweeps of sweeps/<robot>/ (read from their summaries)."""
  try:
    check_number("--pushes", pushes, 0, 1000, what="pushed walks")
    names = [] if sweeps else [n.strip() for n in robots.split(",") if n.strip()]
    if not names and not sweeps:
      raise ConfigError("--robots: name at least one robot")
    if sweeps and robots != ROBOTS_DEFAULT:
      raise ConfigError("--sweeps replays no robot: leave out --robots (it lists every robot's "
                        "finished sweeps)")
    only = only or sweeps
    from jaxwalk.analysis import results as res
    for n in names:
      res.thesis_figures(n)          # an unknown robot or a bad [thesis] table fails here
  except ConfigError as e:
    _fail(str(e))
  from jaxwalk.search.run import device_description
  path = res.write(names, device=device_description(), pushes=pushes, only=only,
                   out=res.DEFAULT_OUT if out is None else out, echo=typer.echo)
  typer.echo(f"wrote {path}")


@app.command()
def demo(params: str = typer.Option(f"robots/{DEFAULT_ROBOT}/params/natural.json", help="params JSON or run folder"),
         robot: Optional[str] = typer.Option(None),
         out: pathlib.Path = typer.Option(pathlib.Path("out")),
         duration: float = typer.Option(60.0)):
  """Replay a gait for 60 s: metrics, strides, a joint-angle plot, an image strip and a video."""
  try:
    r, x = _params_source(params, robot)
    check_duration(duration, r)
  except ConfigError as e:
    _fail(str(e))
  from jaxwalk.analysis.demo import run_demo
  typer.echo(f"replaying {params} on {r.name} for {duration:g} s")
  run_demo(r, x, out, duration=duration, echo=typer.echo)


@app.command()
def best(run_dir: pathlib.Path = typer.Argument(..., help="a run or sweep folder"),
         run: int = typer.Option(0, help="which run (instance) of a sweep, in config order"),
         out: Optional[pathlib.Path] = typer.Option(None, help="write the parameters here (JSON)"),
         mean: bool = typer.Option(False, "--mean", help="take the CMA-ES mean, not the best sample")):
  """Best parameters so far of a (possibly unfinished) run or sweep.

  From the latest checkpoint; of a finished run or sweep, its re-evaluated result (best.json).
  """
  try:
    from jaxwalk.search.run import snapshot_best
    snaps = snapshot_best(run_dir)
    if not 0 <= run < len(snaps):
      raise ConfigError(f"--run {run}: {run_dir} holds runs 0..{len(snaps) - 1}")
    if mean and snaps[run].get("cma_mean") is None:
      raise ConfigError(f"{run_dir}: no CMA-ES mean recorded for run {run}")
  except ConfigError as e:
    _fail(str(e))
  snap = dict(snaps[run])
  if mean:
    snap["params"], snap["best_sample"] = snap.pop("cma_mean"), snap["params"]
    snap["note"] = ("'params' is the CMA-ES mean, 'best_sample' the best sample so far "
                    "(or, of a finished run, its re-evaluated choice)")
  text = json.dumps(snap, indent=1)
  if out is None:
    typer.echo(text)
  else:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")
    typer.echo(f"wrote {out} (generation {snap['generation']}, "
               f"best fitness {snaps[run]['best_fitness_during_search']:.2f})")


@app.command()
def progress(run_dirs: list[pathlib.Path] = typer.Argument(..., help="run or sweep folders"),
             markdown: bool = typer.Option(False, "--markdown", help="the instance tables in Markdown")):
  """Where runs stand: generation, newest checkpoint, pace and what is left; per instance its
  target, status, best so far and stage, and the share of particles whose first walk fell.

  Reads only the folders' config, log and checkpoint names (no replay, no compile), so it is
  cheap beside a running search.  A folder that is not a run is named and skipped (exit 2).
  """
  from jaxwalk.search import progress as P
  bad = 0
  for k, run_dir in enumerate(run_dirs):
    try:
      p = P.read_progress(run_dir)
    except ConfigError as e:
      typer.echo(f"error: {e}", err=True)
      bad += 1
      continue
    typer.echo(("\n" if k else "") + P.headline(p))
    typer.echo(P.format_table(P.instance_rows(p), markdown))
  if bad:
    raise typer.Exit(code=2)


@app.command()
def ship(run_dir: pathlib.Path = typer.Argument(..., help="a finished run folder (with best.json)"),
         out: pathlib.Path = typer.Option(..., help="the params file to write, e.g. robots/ROBOT/params/natural.json"),
         run: int = typer.Option(0, help="which run (instance) of the folder, in config order"),
         replay_metrics: bool = typer.Option(
             False, help="if both walks survive but differ by more than 1%, ship with the "
                         "replay's metrics (the run's kept as metrics_in_run)")):
  """Ship a gait: replay a finished run's result alone and write it as a params file.

  Refused (exit 1, nothing written) if the one-walk replay does not give the run's recorded
  walk within 1%, leans on a hardware stop, or survives without striding; the file keeps the parameters, metrics, seeds, commands, devices and
  versions that made it.
  """
  from jaxwalk.search.ship import ShipRefused, ship as do_ship
  try:
    entry = do_ship(run_dir, run, out, replay_metrics=replay_metrics)
  except ConfigError as e:
    _fail(str(e))
  except ShipRefused as e:
    typer.echo(f"not shipped: {e}", err=True)
    raise typer.Exit(code=1)
  m = entry["metrics"]
  typer.echo(f"wrote {out}: {m['distance']:.2f} m in {m['time_walked']:.1f} s, "
             f"{m['average_speed']:.3f} m/s, CoT {m['cost_of_transport']}, fitness {m['fitness']:.2f}")


@app.command("import-urdf")
def import_urdf(urdf: pathlib.Path = typer.Argument(..., help="the robot's URDF file"),
                name: str = typer.Option(..., help="robot name (letters, digits, '-' and '_')"),
                out: Optional[pathlib.Path] = typer.Option(None, help="robot folder to write [robots/NAME]")):
  """A robot folder (figures.json, robot.toml, MJCF, README.md) from a URDF (the thesis's
  Appendix A); prints what was imported and loads the written model before it reports."""
  from jaxwalk.assembly.import_urdf import import_urdf as run_import
  try:
    folder, warnings = run_import(urdf, name, out)
  except ConfigError as e:
    _fail(str(e))
  except Exception as e:   # a URDF this reader did not foresee: still one line, never a traceback
    _fail(f"{urdf}: cannot import ({type(e).__name__}: {' '.join(str(e).split())}); "
          "please report this file")
  typer.echo((folder / "README.md").read_text())
  for w in warnings:
    typer.echo(f"warning: {w}", err=True)
  figures = json.loads((folder / "figures.json").read_text())
  toml = (folder / "robot.toml").read_text()
  typer.echo(f"wrote {folder}: {figures['total_mass_kg']:.3f} kg, L_R {figures['leg_summary']['root_frame_height_above_sole_m']:.3f} m, "
             f"{'trunk joint' if 'trunk_joint = true' in toml else 'no trunk joint'}, "
             f"{'arms' if 'arms = true' in toml else 'arms lumped'}; MuJoCo loads it; check "
             f"README.md and robot.toml, then jaxwalk rollout --robot {folder} --params gh10 --duration 5")


def main():
  # Before any command touches jax: host devices ($JAXWALK_CPU_DEVICES, default 1: one
  # compacting device beats two on a 2-core search, sharding.use_cpu_cores).
  from jaxwalk.search import sharding
  try:
    sharding.use_cpu_cores()
  except ValueError as e:
    typer.echo(f"error: {e}", err=True)
    sys.exit(2)
  app()


if __name__ == "__main__":
  main()
