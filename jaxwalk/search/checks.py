"""Checks of a run's numeric options, shared by the CLI and search.launch.

Light on purpose (no jax at import), so that a bad option is refused before anything heavy
loads.  Each raises ConfigError naming the option as it is written on the command line.
"""

from __future__ import annotations

import math
import numbers

from jaxwalk.assembly.config import MAX_DURATION, ConfigError
from jaxwalk.assembly.config import check_duration as _check_duration

MAX_SPEED = 5.0           # [m/s] target speeds are in (0, MAX_SPEED)
MAX_SEED = 2**31 - 1

# A new run's defaults: OptimizerConfig's fields take them, the CLI's help shows them.
DEFAULTS = {"popsize": 100, "generations": 200, "duration": 60.0, "sigma": 0.2, "init": "gh10",
            "seed": 0, "reevaluations": 3, "trials": 1, "instances": 1, "repeats": 4,
            # patience (search/patience.py), off for `optimize` and its resumes; a sweep's default
            # is issue 21's rule: an instance at its target, flat for 30 generations, stops
            "patience": 0, "sweep_patience": 30}
DEFAULT_SEED = DEFAULTS["seed"]


def _interval(lo, hi, lo_open, hi_open) -> str:
  return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def check_number(option: str, value, lo, hi, *, lo_open=False, hi_open=False, unit="",
                 what="") -> None:
  """ConfigError unless value is None or a finite number in the interval (lo, hi bounds,
  open or closed); `what` says what the option is, e.g. 'a walking speed'."""
  if value is None:
    return
  if isinstance(value, float) and not math.isfinite(value):
    raise ConfigError(f"{option} {value}: must be a finite number")
  below = value <= lo if lo_open else value < lo
  above = value >= hi if hi_open else value > hi
  if below or above:
    raise ConfigError(f"{option} {value:g} is outside {_interval(lo, hi, lo_open, hi_open)}"
                      + (f" {unit}" if unit else "") + (f": {what}" if what else ""))


def check_speed(option: str, value) -> None:
  check_number(option, value, 0.0, MAX_SPEED, lo_open=True, hi_open=True, unit="m/s",
               what="not a walking speed")


def check_seed(option: str, value) -> None:
  check_number(option, value, 0, MAX_SEED, what="a random seed")


def check_duration(duration: float, robot) -> None:
  """config.check_duration for the --duration option of a command on `robot`."""
  _check_duration(duration, robot.init.duration, "--duration")


def check_run_options(*, popsize=None, generations=None, sigma=None, seed=None, repeats=None,
                      instances=None, trials=None, reevaluations=None, checkpoint_every=None,
                      stop_after=None, time_budget=None, devices=None, patience=None) -> None:
  """The numeric options of optimize and sweep (None: not given)."""
  check_number("--popsize", popsize, 4, 100_000, what="particles per run; CMA-ES needs at least 4")
  check_number("--generations", generations, 1, 1_000_000)
  check_number("--sigma", sigma, 0.0, 1.0, lo_open=True, what="the search box is [0, 1]")
  check_seed("--seed", seed)
  check_number("--repeats", repeats, 1, 1000, what="independent runs per target speed")
  check_number("--instances", instances, 1, 1000, what="independent CMA-ES instances in one batch")
  check_number("--trials", trials, 1, 100, what="pushed walks per particle")
  check_number("--reevaluations", reevaluations, 0, 100, what="noisy re-runs of each best")
  if patience is not None and (isinstance(patience, bool)
                               or not isinstance(patience, numbers.Integral)):
    raise ConfigError(f"--patience {patience!r}: must be a whole number of generations")
  check_number("--patience", patience, 0, 1_000_000, unit="generations",
               what="generations without improvement at the final stage before an instance "
                    "stops; 0: off")
  check_number("--checkpoint-every", checkpoint_every, 1, 1_000_000, unit="generations")
  check_number("--stop-after", stop_after, 1, 1_000_000, unit="generations")
  check_number("--time-budget", time_budget, 0.0, 1e7, lo_open=True, unit="s")
  if devices is not None:
    import jax
    check_number("--devices", devices, 1, jax.device_count(),
                 what=f"{jax.device_count()} {jax.devices()[0].platform} device(s) visible")


