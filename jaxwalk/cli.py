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
    if duration <= r.init.duration:
      raise ConfigError(f"--duration {duration:g} must be longer than the {r.init.duration:g} s initiation")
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


def _progress_printer(cfg, total: int, start: int):
  from rich.console import Console
  console = Console(stderr=True, highlight=False)

  def show(rows):
    for row in rows:
      tag = "natural" if row["target_speed"] is None else f"v={row['target_speed']:g}"
      tag = f"{tag}/s{row['seed']}" if len(cfg.runs) > 1 else tag
      console.print(
          f"gen {row['generation']:>4}/{total} {tag:>12}  best {row['best_fitness']:7.2f} "
          f"mean {row['mean_fitness']:7.2f}  stage {row['best_stage']}  "
          f"v {row['best_speed']:5.2f} m/s  CoT {row['best_cost_of_transport']:6.2f}  "
          f"fell {100 * row['fallen']:3.0f}%  so far {row['best_so_far']:7.2f}  "
          f"{row['wall_time']:6.1f} s")
  return console, show


def _run_optimizer(run, console, show, stop_after, time_budget):
  finished = run.loop(on_generation=show, stop_after=stop_after, time_budget=time_budget)
  if not finished:
    console.print(f"stopped after generation {run.generation}; continue with "
                  f"--resume {run.dir}")
    return None
  results = run.finish()
  for res in results:
    m = res["metrics"]
    console.print(f"best ({'natural' if res['target_speed'] is None else res['target_speed']}): "
                  f"fitness {m['fitness']:.2f}, stage {m['stage']}, distance {m['distance']:.2f} m, "
                  f"speed {m['average_speed']:.3f} m/s, CoT {m['cost_of_transport']}, fell {m['fell']}")
  console.print(f"wrote {run.dir / 'best.json'}")
  return results


def _init_vector(init: str, r) -> tuple:
  from jaxwalk.params import load_params_file
  return tuple(float(v) for v in load_params_file(init, r.space))


@app.command()
def optimize(robot: str = typer.Option("coman", help="robot name under robots/ or a robot folder"),
             speed: Optional[float] = typer.Option(None, help="target speed [m/s] (adds stage 3 and 4)"),
             popsize: int = typer.Option(100, min=4),
             generations: int = typer.Option(200, min=1),
             duration: float = typer.Option(60.0, help="simulated seconds per rollout"),
             seed: int = typer.Option(0),
             sigma: float = typer.Option(0.2, help="initial CMA-ES step in the unit box"),
             init: str = typer.Option("gh10", help="start of the search: gh10, mid or a params JSON"),
             out: Optional[pathlib.Path] = typer.Option(None, help="run folder (default runs/ROBOT-...)"),
             resume: Optional[pathlib.Path] = typer.Option(None, help="continue the run in this folder"),
             checkpoint_every: int = typer.Option(1, min=1, help="generations between checkpoints"),
             stop_after: Optional[int] = typer.Option(None, help="stop (resumably) after this many generations"),
             time_budget: Optional[float] = typer.Option(None, help="stop (resumably) before this many seconds pass")):
  """CMA-ES over the 20 open parameters, checkpointed every generation."""
  try:
    from jaxwalk.optimizer import OptimizerConfig, RunSpec
    from jaxwalk.robot import load_robot
    from jaxwalk.run import Run
    if resume is not None:
      run = Run(resume, None, resume=True, command=_command(), checkpoint_every=checkpoint_every)
      if generations != 200 and generations != run.cfg.generations:
        import dataclasses
        run.cfg = dataclasses.replace(run.cfg, generations=generations)
        run._write_config()
    else:
      r = load_robot(robot)
      if duration <= r.init.duration:
        raise ConfigError(f"--duration {duration:g} must be longer than the {r.init.duration:g} s initiation")
      if speed is not None and not 0.0 < speed < 5.0:
        raise ConfigError(f"--speed {speed:g} is not a walking speed (0 < v < 5 m/s)")
      if not 0.0 < sigma <= 1.0:
        raise ConfigError(f"--sigma {sigma:g} must be in (0, 1] (the search box is [0, 1])")
      cfg = OptimizerConfig(robot=str(r.cfg.folder), runs=(RunSpec(speed, seed),), popsize=popsize,
                            generations=generations, duration=duration, sigma=sigma, init=init,
                            init_params=_init_vector(init, r))
      name = out or pathlib.Path("runs") / f"{r.name}-{'natural' if speed is None else f'v{speed:g}'}-s{seed}"
      run = Run(name, cfg, command=_command(), checkpoint_every=checkpoint_every)
  except ConfigError as e:
    _fail(str(e))
  console, show = _progress_printer(run.cfg, run.cfg.generations, run.generation)
  console.print(f"run {run.dir}: {run.robot.name}, {len(run.cfg.runs)} run(s) x {run.cfg.popsize} particles, "
                f"{run.cfg.duration:g} s rollouts, generation {run.generation}/{run.cfg.generations}")
  try:
    _run_optimizer(run, console, show, stop_after, time_budget)
  finally:
    run.close()


@app.command()
def sweep(robot: str = typer.Option("coman", help="robot name under robots/ or a robot folder"),
          speeds: str = typer.Option("0.5:0.9", help="LOW:HIGH[:STEP] (step 0.1) or a comma list [m/s]"),
          natural: bool = typer.Option(False, help="also optimize at natural speed (no target)"),
          repeats: int = typer.Option(1, min=1, help="independent runs per speed (the thesis ran 4)"),
          popsize: int = typer.Option(100, min=4),
          generations: int = typer.Option(200, min=1),
          duration: float = typer.Option(60.0),
          seed: int = typer.Option(0),
          sigma: float = typer.Option(0.2),
          init: str = typer.Option("gh10", help="start of every run: gh10, mid or a params JSON"),
          out: Optional[pathlib.Path] = typer.Option(None, help="sweep folder (default sweeps/ROBOT-LOW-HIGH)"),
          resume: Optional[pathlib.Path] = typer.Option(None, help="continue the sweep in this folder"),
          checkpoint_every: int = typer.Option(1, min=1),
          stop_after: Optional[int] = typer.Option(None),
          time_budget: Optional[float] = typer.Option(None)):
  """Optimize at every target speed at once: all runs share one batched rollout per generation."""
  try:
    from jaxwalk.optimizer import OptimizerConfig, RunSpec
    from jaxwalk.robot import load_robot
    from jaxwalk.run import Run
    if resume is not None:
      run = Run(resume, None, resume=True, command=_command(), checkpoint_every=checkpoint_every)
    else:
      values = parse_speeds(speeds)
      r = load_robot(robot)
      if duration <= r.init.duration:
        raise ConfigError(f"--duration {duration:g} must be longer than the {r.init.duration:g} s initiation")
      targets = ([None] if natural else []) + values
      runs = tuple(RunSpec(v, seed + k) for v in targets for k in range(repeats))
      cfg = OptimizerConfig(robot=str(r.cfg.folder), runs=runs, popsize=popsize,
                            generations=generations, duration=duration, sigma=sigma, init=init,
                            init_params=_init_vector(init, r))
      name = out or pathlib.Path("sweeps") / f"{r.name}-{values[0]:g}-{values[-1]:g}"
      run = Run(name, cfg, command=_command(), checkpoint_every=checkpoint_every)
  except ConfigError as e:
    _fail(str(e))
  console, show = _progress_printer(run.cfg, run.cfg.generations, run.generation)
  console.print(f"sweep {run.dir}: {run.robot.name}, {len(run.cfg.runs)} runs x {run.cfg.popsize} particles "
                f"in one batch, generation {run.generation}/{run.cfg.generations}")
  try:
    results = _run_optimizer(run, console, show, stop_after, time_budget)
    if results is not None:
      from jaxwalk.sweep import write_summary
      path = write_summary(run.dir, results)
      console.print(f"wrote {path}")
  finally:
    run.close()


def main():
  app()


if __name__ == "__main__":
  main()
