"""Command line: `jaxwalk rollout | optimize | sweep | report | demo`.

Bad input (an unknown robot, a broken robot.toml, parameters of the wrong length or outside
their bounds, a params file that is not JSON, a reversed speed range) ends with one line on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import json
import pathlib
import shlex
import sys
from typing import Optional

import typer

from jaxwalk.config import ConfigError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Muscle-reflex walking controllers for humanoid robots, optimized in MJX.")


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
      if len(parts) not in (2, 3):
        raise ValueError
      lo, hi = parts[0], parts[1]
      step = parts[2] if len(parts) == 3 else 0.1
      if step <= 0:
        raise ConfigError(f"speed range {text!r}: the step must be positive")
      if hi < lo:
        raise ConfigError(f"speed range {text!r} runs backwards; write it low:high, e.g. {hi:g}:{lo:g}")
      n = int(round((hi - lo) / step))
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
  bad = [v for v in speeds if not 0.0 < v < 5.0]
  if bad:
    raise ConfigError(f"speed range {text!r}: {bad[0]:g} m/s is not a walking speed (0 < v < 5)")
  return speeds


@app.command()
def rollout(robot: str = typer.Option("coman", help="robot name under robots/ or a robot folder"),
            params: str = typer.Option("mid", help="params JSON file, 'mid' or 'gh10'"),
            duration: float = typer.Option(60.0, help="simulated seconds"),
            speed: Optional[float] = typer.Option(None, help="target speed for the fitness [m/s]"),
            seed: Optional[int] = typer.Option(None, help="random initial push (none: nominal start)"),
            json_out: bool = typer.Option(False, "--json", help="print the metrics as one JSON object")):
  """Simulate one walk and print its metrics."""
  try:
    from jaxwalk.params import load_params_file
    from jaxwalk.robot import load_robot
    r = load_robot(robot)
    x = load_params_file(params, r.space)
    _check_duration(duration, r)
  except ConfigError as e:
    _fail(str(e))
  import jax
  from jaxwalk.rollout import rollout as run_rollout
  key = None if seed is None else jax.random.PRNGKey(seed)
  out = run_rollout(r, x, target_speed=speed, duration=duration, key=key)
  if json_out:
    typer.echo(json.dumps(out))
  else:
    for k, v in out.items():
      typer.echo(f"{k:>18}: {v}")


class _Progress:
  """One line per generation and run (best, mean, stage, speed, CoT, wall time), under a live
  bar over the generations when stderr is a terminal."""

  def __init__(self, cfg, total: int, start: int):
    from rich.console import Console
    self.cfg, self.total, self.start = cfg, total, start
    self.console = Console(stderr=True, highlight=False, soft_wrap=True)
    self.bar = None

  def __enter__(self):
    if self.console.is_terminal:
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
    for row in rows:
      tag = "natural" if row["target_speed"] is None else f"v={row['target_speed']:g}"
      tag = f"{tag}/s{row['seed']}" if len(self.cfg.runs) > 1 else tag
      self.console.print(
          f"gen {row['generation']:>4}/{self.total} {tag:>12}  best {row['best_fitness']:7.2f} "
          f"mean {row['mean_fitness']:7.2f}  stage {row['best_stage']}  "
          f"v {row['best_speed']:5.2f} m/s  CoT {row['best_cost_of_transport']:6.2f}  "
          f"fell {100 * row['fallen']:3.0f}%  so far {row['best_so_far']:7.2f}  "
          f"{row['wall_time']:6.1f} s")
    if self.bar is not None and rows:
      best = max(r["best_so_far"] for r in rows)
      self.bar.update(self.task, completed=rows[0]["generation"],
                      description=f"best so far {best:7.2f}, last generation {rows[0]['wall_time']:.1f} s")


def _run_optimizer(run, stop_after, time_budget, header: str):
  with _Progress(run.cfg, run.cfg.generations, run.generation) as progress:
    progress.print(header)
    finished = run.loop(on_generation=progress, stop_after=stop_after, time_budget=time_budget)
    if not finished:
      progress.print(f"stopped after generation {run.generation}; continue with --resume {run.dir}")
      return None
    progress.print("re-evaluating the best of each run ...")
    results = run.finish()
    for res in results:
      m = res["metrics"]
      progress.print(f"best ({'natural' if res['target_speed'] is None else res['target_speed']}): "
                     f"fitness {m['fitness']:.2f}, stage {m['stage']}, distance {m['distance']:.2f} m, "
                     f"speed {m['average_speed']:.3f} m/s, CoT {m['cost_of_transport']}, fell {m['fell']}")
    progress.print(f"wrote {run.dir / 'best.json'}")
  return results


def _check_duration(duration: float, r) -> None:
  """A walk must outlast the initiation phase, or there is no walking to score."""
  if duration <= r.init.duration:
    raise ConfigError(f"--duration {duration:g} must be longer than the {r.init.duration:g} s initiation")


def _init_vector(init: str, r) -> tuple:
  from jaxwalk.params import load_params_file
  return tuple(float(v) for v in load_params_file(init, r.space))


def _resume(run_dir, given: dict, generations, checkpoint_every):
  """Re-open a run folder; options given on the command line must match its config."""
  import dataclasses
  from jaxwalk.run import Run
  run = Run(run_dir, None, resume=True, command=_command(), checkpoint_every=checkpoint_every)
  stored = dataclasses.asdict(run.cfg)
  clash = [k for k, v in given.items() if v is not None and stored.get(k) != v]
  if clash:
    run.close()
    raise ConfigError(f"{run_dir} was started with other settings ({', '.join(f'--{k}' for k in clash)} "
                      "differ); resume it without them or start a new run")
  if generations is not None and generations != run.cfg.generations:
    run.cfg = dataclasses.replace(run.cfg, generations=generations)
    run.opt.cfg = run.cfg
    run._write_config()
  return run


def _new_config(robot, targets, *, seed, repeats, popsize, generations, duration, sigma, init,
                reevaluations):
  from jaxwalk.optimizer import OptimizerConfig, RunSpec
  from jaxwalk.robot import load_robot
  r = load_robot(robot)
  _check_duration(duration, r)
  for v in targets:
    if v is not None and not 0.0 < v < 5.0:
      raise ConfigError(f"--speed {v:g} is not a walking speed (0 < v < 5 m/s)")
  if not 0.0 < sigma <= 1.0:
    raise ConfigError(f"--sigma {sigma:g} must be in (0, 1] (the search box is [0, 1])")
  runs = tuple(RunSpec(v, seed + k) for v in targets for k in range(repeats))
  return r, OptimizerConfig(robot=str(r.cfg.folder), runs=runs, popsize=popsize,
                            generations=generations, duration=duration, sigma=sigma, init=init,
                            init_params=_init_vector(init, r), reevaluations=reevaluations)


_RUN_OPTIONS = dict(
    popsize=typer.Option(None, min=4, help="particles per run [100]"),
    generations=typer.Option(None, min=1, help="generation budget [200]; on --resume, a new budget"),
    duration=typer.Option(None, help="simulated seconds per rollout [60]"),
    seed=typer.Option(None, help="random seed [0]"),
    sigma=typer.Option(None, help="initial CMA-ES step in the unit box [0.2]"),
    init=typer.Option(None, help="start of the search: gh10, mid or a params JSON [gh10]"),
    checkpoint_every=typer.Option(1, min=1, help="generations between checkpoints"),
    reevaluations=typer.Option(3, min=0, help="noisy re-runs of each best at the end"),
    stop_after=typer.Option(None, help="stop (resumably) after this many generations"),
    time_budget=typer.Option(None, help="stop (resumably) before this many seconds pass"),
)


@app.command()
def optimize(robot: str = typer.Option("coman", help="robot name under robots/ or a robot folder"),
             speed: Optional[float] = typer.Option(None, help="target speed [m/s] (adds stages 3 and 4)"),
             popsize: Optional[int] = _RUN_OPTIONS["popsize"],
             generations: Optional[int] = _RUN_OPTIONS["generations"],
             duration: Optional[float] = _RUN_OPTIONS["duration"],
             seed: Optional[int] = _RUN_OPTIONS["seed"],
             sigma: Optional[float] = _RUN_OPTIONS["sigma"],
             init: Optional[str] = _RUN_OPTIONS["init"],
             out: Optional[pathlib.Path] = typer.Option(None, help="run folder (default runs/ROBOT-...)"),
             resume: Optional[pathlib.Path] = typer.Option(None, help="continue the run in this folder"),
             checkpoint_every: int = _RUN_OPTIONS["checkpoint_every"],
             reevaluations: int = _RUN_OPTIONS["reevaluations"],
             stop_after: Optional[int] = _RUN_OPTIONS["stop_after"],
             time_budget: Optional[float] = _RUN_OPTIONS["time_budget"]):
  """CMA-ES over the 20 open parameters, checkpointed every generation."""
  tag = "natural" if speed is None else f"v{speed:g}"
  _optimizer_command(
      lambda name: ([speed], out or pathlib.Path("runs") / f"{name}-{tag}-s{0 if seed is None else seed}"),
      robot=robot, repeats=1, popsize=popsize, generations=generations, duration=duration,
      seed=seed, sigma=sigma, init=init, resume=resume, checkpoint_every=checkpoint_every,
      reevaluations=reevaluations, stop_after=stop_after, time_budget=time_budget)


@app.command()
def sweep(robot: str = typer.Option("coman", help="robot name under robots/ or a robot folder"),
          speeds: str = typer.Option("0.5:0.9", help="LOW:HIGH[:STEP] (step 0.1) or a comma list [m/s]"),
          natural: bool = typer.Option(False, help="also optimize at natural speed (no target)"),
          repeats: int = typer.Option(1, min=1, help="independent runs per speed (the thesis ran 4)"),
          popsize: Optional[int] = _RUN_OPTIONS["popsize"],
          generations: Optional[int] = _RUN_OPTIONS["generations"],
          duration: Optional[float] = _RUN_OPTIONS["duration"],
          seed: Optional[int] = _RUN_OPTIONS["seed"],
          sigma: Optional[float] = _RUN_OPTIONS["sigma"],
          init: Optional[str] = _RUN_OPTIONS["init"],
          out: Optional[pathlib.Path] = typer.Option(None, help="sweep folder (default sweeps/ROBOT-LOW-HIGH)"),
          resume: Optional[pathlib.Path] = typer.Option(None, help="continue the sweep in this folder"),
          checkpoint_every: int = _RUN_OPTIONS["checkpoint_every"],
          reevaluations: int = _RUN_OPTIONS["reevaluations"],
          stop_after: Optional[int] = _RUN_OPTIONS["stop_after"],
          time_budget: Optional[float] = _RUN_OPTIONS["time_budget"]):
  """Optimize at every target speed at once: all runs share one batched rollout per generation."""
  def targets(name):
    values = parse_speeds(speeds)
    return (([None] if natural else []) + values,
            out or pathlib.Path("sweeps") / f"{name}-{values[0]:g}-{values[-1]:g}")
  _optimizer_command(targets, robot=robot, repeats=repeats, popsize=popsize,
                     generations=generations, duration=duration, seed=seed, sigma=sigma, init=init,
                     resume=resume, checkpoint_every=checkpoint_every, reevaluations=reevaluations,
                     stop_after=stop_after, time_budget=time_budget)


def _optimizer_command(targets, *, robot, repeats, popsize, generations, duration, seed, sigma, init,
                       resume, checkpoint_every, reevaluations, stop_after, time_budget):
  """Create (or resume) a run folder and run it.  `targets(robot_name)` gives the target
  speeds (None for natural) and the default folder of a new run."""
  try:
    from jaxwalk.run import Run
    if resume is not None:
      run = _resume(resume, dict(popsize=popsize, duration=duration, sigma=sigma, init=init),
                    generations, checkpoint_every)
    else:
      from jaxwalk.robot import load_robot
      speeds, folder = targets(load_robot(robot).name)
      r, cfg = _new_config(robot, speeds, seed=0 if seed is None else seed, repeats=repeats,
                           popsize=popsize or 100, generations=generations or 200,
                           duration=60.0 if duration is None else duration,
                           sigma=0.2 if sigma is None else sigma, init=init or "gh10",
                           reevaluations=reevaluations)
      run = Run(folder, cfg, command=_command(), checkpoint_every=checkpoint_every)
  except ConfigError as e:
    _fail(str(e))
  header = (f"{run.dir}: {run.robot.name}, {len(run.cfg.runs)} run(s) x {run.cfg.popsize} particles "
            f"in one batch, {run.cfg.duration:g} s rollouts, generation {run.generation}/{run.cfg.generations}")
  try:
    results = _run_optimizer(run, stop_after, time_budget, header)
    if results is not None and len(results) > 1:
      from jaxwalk.sweep import write_summary
      typer.echo(f"wrote {write_summary(run.dir, results)}", err=True)
  finally:
    run.close()


def _params_source(source: str, robot_option: str | None):
  """(robot, params) from a params JSON (its 'robot' key picks the robot), 'mid'/'gh10', or a
  run folder (its best.json)."""
  from jaxwalk.params import load_params_file
  from jaxwalk.robot import load_robot
  path = pathlib.Path(source)
  if path.is_dir():
    if not (path / "best.json").is_file():
      raise ConfigError(f"{path}: no best.json (an unfinished run? use 'jaxwalk best {path} --out FILE')")
    path = path / "best.json"
  name = robot_option
  if name is None and path.is_file():
    try:
      name = json.loads(path.read_text()).get("robot")
    except (json.JSONDecodeError, AttributeError):
      name = None
  r = load_robot(name or "coman")
  return r, load_params_file(path if path.is_file() else source, r.space)


@app.command()
def report(source: str = typer.Argument(..., help="params JSON, 'mid'/'gh10', or a run folder"),
           robot: Optional[str] = typer.Option(None, help="robot (default: the file's 'robot', else coman)"),
           out: pathlib.Path = typer.Option(pathlib.Path("out/report"), help="output folder"),
           duration: float = typer.Option(60.0),
           compare: Optional[list[str]] = typer.Option(None, "--compare", help="more params files to overlay"),
           video: bool = typer.Option(True, "--video/--no-video")):
  """Gait analysis report (thesis chapter 5): HTML, figures, video and JSON."""
  try:
    r, x = _params_source(source, robot)
    others = [_params_source(c, None) for c in compare or []]
    _check_duration(duration, r)
  except ConfigError as e:
    _fail(str(e))
  from jaxwalk import report as rep
  if others:
    entries = [(src, rr, xx) for src, (rr, xx) in zip([source, *compare], [(r, x), *others])]
    page = rep.write_comparison(entries, out, duration=duration)
  else:
    page = rep.write_report(r, x, out, duration=duration, title=f"{r.name}: {source}", video=video)
    for line in rep.summary_lines(json.loads((page.parent / "report.json").read_text())):
      typer.echo(line)
  typer.echo(f"wrote {page}")


@app.command()
def demo(params: str = typer.Option("robots/coman/params/natural.json", help="params JSON or run folder"),
         robot: Optional[str] = typer.Option(None),
         out: pathlib.Path = typer.Option(pathlib.Path("out")),
         duration: float = typer.Option(60.0)):
  """Replay a gait for 60 s: metrics, strides, a joint-angle plot, an image strip and a video."""
  try:
    r, x = _params_source(params, robot)
    _check_duration(duration, r)
  except ConfigError as e:
    _fail(str(e))
  from jaxwalk.demo import run_demo
  typer.echo(f"replaying {params} on {r.name} for {duration:g} s")
  run_demo(r, x, out, duration=duration, echo=typer.echo)


@app.command()
def best(run_dir: pathlib.Path = typer.Argument(..., help="a run or sweep folder"),
         run: int = typer.Option(0, help="which run of a sweep"),
         out: Optional[pathlib.Path] = typer.Option(None, help="write the parameters here (JSON)"),
         mean: bool = typer.Option(False, "--mean", help="take the CMA-ES mean, not the best sample")):
  """Best parameters so far of a (possibly unfinished) run, from its latest checkpoint."""
  try:
    from jaxwalk.run import snapshot_best
    snaps = snapshot_best(run_dir)
    if not 0 <= run < len(snaps):
      raise ConfigError(f"--run {run}: {run_dir} holds runs 0..{len(snaps) - 1}")
  except ConfigError as e:
    _fail(str(e))
  snap = dict(snaps[run])
  if mean:
    snap["params"], snap["best_sample"] = snap.pop("cma_mean"), snap["params"]
    snap["note"] = ("snapshot of an unfinished run: 'params' is the CMA-ES mean, 'best_sample' "
                    "the best sample so far; neither re-evaluated")
  text = json.dumps(snap, indent=1)
  if out is None:
    typer.echo(text)
  else:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")
    typer.echo(f"wrote {out} (generation {snaps[run]['generation']}, "
               f"best fitness {snaps[run]['best_fitness_during_search']:.2f})")


def main():
  app()


if __name__ == "__main__":
  main()
