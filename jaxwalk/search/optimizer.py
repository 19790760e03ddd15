"""CMA-ES over the 20 open parameters, one jitted call per generation (docs/model.md §6, §12).

The search runs in the unit box u in [0, 1]^20, mapped linearly to the bounds.  evosax has
no bounds handling, so each sample is clipped into the box for its rollout and CMA-ES is
told its fitness minus a quadratic penalty on the distance it was clipped
(bound_penalty * |u - clip(u)|^2), which pulls the distribution back inside without
changing the fitness of feasible samples.  evosax minimizes; jaxwalk's fitness is
maximized, so CMA-ES sees its negative.

Several independent runs can share one generation: `runs` lists (target speed, seed) pairs
and all of their particles go through one batched rollout.  On a GPU a step costs nearly
the same for 100 or 600 particles, so a whole speed sweep costs about what one run does.

One generation -- ask, batched rollout of every run's population, tell, best-so-far -- is
one jitted function of an explicit state pytree (OptState); the Python loop around it
only logs and checkpoints.  The batch of R * P walks is spread over every visible device
(sharding.py); the state stays replicated, so the result does not depend on the number of
devices beyond float32 rounding (XLA's code for a walk can differ in its last bits with the
batch size per device).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from evosax.algorithms import CMA_ES

from jaxwalk.sim import rollout as rollout_mod
from jaxwalk.search import sharding
from jaxwalk.search.checks import DEFAULTS
from jaxwalk.model.contact import Ground, bumps, flat_ground
from jaxwalk.sim.robot import Robot


def exact_default_params(es):
  """es.default_params (CMA-ES's recombination weights, learning rates, damping) computed in
  float64 on the host CPU and rounded once to the float32 they have by default.

  Evaluated eagerly in float32 on the card, the negative weights came out one or two ulps
  apart from one process to the next (and ~180 ulps from float64, the logs' cancellation),
  and as constants of the generation's program they are part of its compile-cache key: two of
  four sweeps of 2026-12-25's first call compiled 110-140 s again (tools/gpu_call.sh's IR
  dumps differ in that constant alone).  Rounded from float64 they are the same in every
  process on every machine."""
  template = es.default_params
  with jax.enable_x64(True), jax.default_device(jax.devices("cpu")[0]):
    precise = es.default_params
  return jax.tree.map(
      lambda t, p: jnp.asarray(np.asarray(p, np.float64).astype(t.dtype)) if hasattr(t, "dtype") else t,
      template, precise)


@dataclasses.dataclass(frozen=True)
class RunSpec:
  target_speed: float | None   # None: natural speed (three stages)
  seed: int


@dataclasses.dataclass(frozen=True)
class OptimizerConfig:
  """Everything that determines a run's result (saved with every checkpoint)."""
  robot: str
  runs: tuple[RunSpec, ...]
  popsize: int = DEFAULTS["popsize"]
  generations: int = DEFAULTS["generations"]
  duration: float = DEFAULTS["duration"]
  sigma: float = DEFAULTS["sigma"]     # initial step size in the unit box
  init: str = DEFAULTS["init"]         # start of the mean: 'gh10', 'mid' or a params file
  init_params: tuple = ()       # the resolved start (20 values), filled by search.launch
  bound_penalty: float = 100.0
  reevaluations: int = DEFAULTS["reevaluations"]
  perturb: bool = True          # each rollout starts with a random push (controller.toml's
                                # search.perturbation_speed), so fragile gaits do not survive
  obstacles: bool = True        # search over a row of small bumps (thesis 5.1: obstacles near
                                # the stance foot, for foot clearance), a new row each generation
  trials: int = DEFAULTS["trials"]  # walks per particle, each with its own push; the particle's
                                # fitness is their mean, so a gait that survives only a lucky
                                # push does not lead the search
  torques: str = "honest"       # the torque variant (config.TORQUES) the walks are simulated in
  patience: int = DEFAULTS["patience"]   # stop an instance at its final stage once its best has
                                # not improved for this many generations; 0: off (patience.py)
  actuator_fitness: bool = True  # the fitness's actuator factor (fitness.actuator_factor): a
                                # walk leaning on its hardware stops scores less; off for the
                                # legacy torques and the runs started before it (run.LEGACY_DEFAULTS)
  flat_trial: bool = False      # with obstacles and two or more trials, every particle's first
                                # walk is on flat ground and the others on the bumps: a gait the
                                # bumps happen to carry can still fall on flat ground (the
                                # WALK-MAN searches of 2026-12-17/18); launch.new_config turns it
                                # on wherever it applies

  def identity(self) -> dict:
    """The fields a resumed run must match (all but the generation budget)."""
    d = dataclasses.asdict(self)
    d.pop("generations")
    return json.loads(json.dumps(d))   # the form it takes in a checkpoint's JSON


class OptState(NamedTuple):
  """Per run (leading axis R): CMA-ES state, RNG key and best so far."""
  es: object                 # evosax CMA_ES State, batched over runs
  key: jax.Array             # (R, 2) uint32
  generation: jax.Array      # () int32, generations completed
  best_u: jax.Array          # (R, 20) best sample (clipped into the unit box)
  best_fitness: jax.Array    # (R,)


class GenerationStats(NamedTuple):
  """Per run (R,) summaries of one generation (best = this generation's best particle)."""
  best_fitness: jax.Array
  mean_fitness: jax.Array
  best_stage: jax.Array     # the lowest stage among the best particle's walks (trials)
  best_speed: jax.Array      # these and the rest: the best particle's first walk
  best_cot: jax.Array
  best_distance: jax.Array
  best_time: jax.Array
  fallen: jax.Array          # share of particles that fell
  best_so_far: jax.Array
  steps: jax.Array           # most steps any particle of the batch simulated
  fitness: jax.Array         # (R, P) every particle's fitness (before the bound penalty)


def flat_trial_applies(obstacles: bool, trials: int) -> bool:
  """Whether a run can walk a particle's first trial on flat ground: it has the bumps and a
  second trial to keep on them (OptimizerConfig.flat_trial)."""
  return obstacles and trials >= 2


def particle_stage(stage, trials: int):
  """(K N,) stages of the walks, trial-major as the optimizer lays them out -> (N,) each
  particle's lowest: a particle is only as far as its worst walk."""
  return jnp.min(stage.reshape(trials, -1), axis=0)


class Optimizer:
  """Static pieces: the robot, the strategy and the compiled generation."""

  def __init__(self, robot: Robot, cfg: OptimizerConfig, ground: Ground | None = None,
               devices: int | None = None):
    """devices: how many of the visible devices the batch is spread over (default all, or
    $JAXWALK_DEVICES); not part of the run's identity."""
    if cfg.popsize < 4:
      raise ValueError(f"popsize {cfg.popsize}: CMA-ES needs at least 4 particles")
    if cfg.trials < 1:
      raise ValueError(f"trials {cfg.trials}: at least one walk per particle")
    if not cfg.runs:
      raise ValueError("at least one run is needed")
    if robot.torques.name != cfg.torques:
      raise ValueError(f"the run walks in torques variant {cfg.torques!r}, the robot was loaded "
                       f"in {robot.torques.name!r}")
    if cfg.flat_trial and not flat_trial_applies(cfg.obstacles, cfg.trials):
      raise ValueError("flat_trial needs the bumps (obstacles) and at least two trials: with "
                       f"{'flat ground' if not cfg.obstacles else 'one trial'} it has no walk to move")
    if robot.actuator_fitness != cfg.actuator_fitness:
      raise ValueError(f"the run's fitness has the actuator factor {'on' if cfg.actuator_fitness else 'off'}, "
                       "the robot was loaded with it the other way (search.run.robot_for_run)")
    self.robot, self.cfg = robot, cfg
    self.ground = flat_ground() if ground is None else ground
    self.es = CMA_ES(population_size=cfg.popsize, solution=jnp.zeros(len(robot.space.names)))
    self.es_params = exact_default_params(self.es).replace(std_init=jnp.float32(cfg.sigma))
    self.n_runs = len(cfg.runs)
    self.lower = jnp.asarray(robot.space.lower, jnp.float32)
    self.span = jnp.asarray(robot.space.upper - robot.space.lower, jnp.float32)
    self.target = jnp.asarray([0.0 if r.target_speed is None else r.target_speed for r in cfg.runs],
                              jnp.float32)
    self.has_target = jnp.asarray([r.target_speed is not None for r in cfg.runs])
    self.n_steps = robot.steps(cfg.duration)
    self.mesh = sharding.make_mesh(devices)
    self.replicated = sharding.replicated(self.mesh)
    sync = sharding.AXIS if self.mesh.size > 1 else None   # see rollout._simulate_fn
    self._simulate = sharding.shard_batch(rollout_mod._simulate_fn(robot, self.n_steps, sync_axis=sync),
                                          self.mesh)
    self._init = jax.jit(self._init_fn, out_shardings=self.replicated)
    self._generation = jax.jit(self._generation_fn, out_shardings=self.replicated)
    self._evaluate = jax.jit(self._evaluate_fn, out_shardings=self.replicated)
    self._record = jax.jit(self._record_fn, out_shardings=self.replicated)

  @property
  def n_devices(self) -> int:
    return self.mesh.size

  @classmethod
  def shared(cls, robot: Robot, cfg: OptimizerConfig, devices: int | None = None) -> "Optimizer":
    """An Optimizer for (robot, cfg, device count) on flat ground, built once per process:
    a resumed or repeated run reuses its compiled functions.  cfg.generations and
    cfg.patience are not part of the key (nothing compiled depends on them: the run's
    loop applies them)."""
    return _shared(robot, dataclasses.replace(cfg, generations=0, patience=0),
                   sharding.device_count(devices))

  # -- state ------------------------------------------------------------------------------
  def init(self) -> OptState:
    """Generation 0 of every run, replicated over the mesh (computed there, by one jitted
    call without inputs, so that every host of a multi-host run holds the same)."""
    return self._init()

  def _init_fn(self) -> OptState:
    start = np.asarray(self.cfg.init_params if self.cfg.init_params else self.robot.space.gh10)
    mean = jnp.asarray(self.robot.space.to_unit(start), jnp.float32)
    keys = jnp.stack([jax.random.PRNGKey(r.seed) for r in self.cfg.runs])
    init_keys = jax.vmap(lambda k: jax.random.fold_in(k, 0))(keys)
    es_state = jax.vmap(lambda k: self.es.init(k, mean, self.es_params))(init_keys)
    state = OptState(es=es_state, key=keys, generation=jnp.int32(0),
                     best_u=jnp.tile(mean[None], (self.n_runs, 1)),
                     best_fitness=jnp.full((self.n_runs,), -jnp.inf, jnp.float32))
    # Strong dtypes from the start: evosax's init returns weakly typed leaves and tell()
    # strongly typed ones, which would compile generation 0 twice and could make a
    # resumed run differ from an uninterrupted one.
    return jax.tree_util.tree_map(lambda a: jnp.array(a, dtype=jnp.asarray(a).dtype), state)

  def place(self, state: OptState) -> OptState:
    """The state replicated over the mesh (a no-op for a state that already is)."""
    return jax.device_put(state, self.replicated)

  def to_params(self, u):
    return self.lower + self.span * jnp.clip(u, 0.0, 1.0)

  # -- one generation -----------------------------------------------------------------------
  def _ask(self, s: OptState):
    """Sample every run's population.  Returns (pop, u, x, push, es_state, key, k_tell)."""
    R, P = self.n_runs, self.cfg.popsize
    split = jax.vmap(lambda k: jax.random.split(k, 4))(s.key)       # (R, 4, 2)
    key, k_ask, k_tell, k_push = split[:, 0], split[:, 1], split[:, 2], split[:, 3]
    ask = lambda k, st: self.es.ask(k, st, self.es_params)
    if self.mesh.devices.flat[0].platform == "cpu":
      # One run at a time: CMA-ES's ask diagonalises C (eigh), which XLA:CPU hands to
      # LAPACK through jaxlib's ParallelBatchMap; a batch of runs is split into tasks on the
      # intra-op pool, and with two host devices both pool threads then wait inside it for
      # tasks no thread is left to run (the hang of BENCHMARKS.md "Every core a host
      # device").  Unbatched, the eigh runs inline.  Bit-identical to the vmap on CPU.
      pop, es_state = jax.lax.map(lambda a: ask(*a), (k_ask, s.es))
    else:
      pop, es_state = jax.vmap(ask)(k_ask, s.es)
    u = jnp.clip(pop, 0.0, 1.0)                                       # (R, P, 20)
    K = self.cfg.trials
    # Walk order trial-major: (K, R, P) flattened, so trial 0 is the one-walk layout.
    x = jnp.tile(self.to_params(u).reshape(R * P, -1), (K, 1))
    sigma = self.robot.perturbation_speed if self.cfg.perturb else 0.0
    push = jax.vmap(lambda k: rollout_mod.push_speeds(k, K * P, sigma))(k_push)   # (R, K P)
    push = push.reshape(R, K, P).transpose(1, 0, 2).reshape(K * R * P)
    return pop, u, x, push, es_state, key, k_tell

  def _tell(self, s: OptState, asked, states, active):
    """Score the finished walks, update every run's CMA-ES and best so far: those of the
    active runs (R,) bool; a stopped run's state, key and best stay as they were."""
    R, P = self.n_runs, self.cfg.popsize
    K = self.cfg.trials
    pop, u, _, _, es_state, key, k_tell = asked
    target = jnp.tile(jnp.repeat(self.target, P), K)
    has = jnp.tile(jnp.repeat(self.has_target, P), K)
    m = rollout_mod.metrics(self.robot, states, self.cfg.duration, target, has)
    fit = jnp.mean(jnp.where(jnp.isfinite(m.fitness), m.fitness, 0.0).reshape(K, R, P), axis=0)
    # A particle is as far as its worst walk: patience and a sweep's "target reached" read
    # this stage, and one trial's stage 3 beside a fall is not a walk that survives.
    stage = particle_stage(m.stage, K)
    # The other summaries below describe each particle's first walk.
    m = jax.tree_util.tree_map(lambda a: a.reshape((K, R * P) + a.shape[1:])[0], m)
    penalty = self.cfg.bound_penalty * jnp.sum((pop - u) ** 2, axis=-1)
    loss = -(fit - penalty)
    es_state, _ = jax.vmap(lambda k, p, f, st: self.es.tell(k, p, f, st, self.es_params))(
        k_tell, pop, loss, es_state)
    # Every state leaf has the run axis first (vmapped); where(True, new, old) is new
    # exactly, so a run without stopped instances is bit-identical to one without the mask.
    keep = lambda new, old: jnp.where(active.reshape(active.shape + (1,) * (new.ndim - 1)), new, old)
    es_state = jax.tree_util.tree_map(keep, es_state, s.es)
    key = keep(key, s.key)

    i = jnp.argmax(fit, axis=1)                                       # (R,)
    pick = lambda a: jnp.take_along_axis(a.reshape(R, P), i[:, None], axis=1)[:, 0]
    gen_best = jnp.max(fit, axis=1)
    better = (gen_best > s.best_fitness) & active
    best_u = jnp.where(better[:, None], jnp.take_along_axis(u, i[:, None, None], axis=1)[:, 0], s.best_u)
    best_fitness = jnp.where(better, gen_best, s.best_fitness)
    stats = GenerationStats(
        best_fitness=gen_best, mean_fitness=jnp.mean(fit, axis=1),
        best_stage=pick(stage), best_speed=pick(m.average_speed),
        best_cot=pick(m.cost_of_transport), best_distance=pick(m.distance),
        best_time=pick(m.time_walked), fallen=jnp.mean(m.fell.reshape(R, P), axis=1),
        best_so_far=best_fitness, steps=jnp.max(states.steps_alive), fitness=fit)
    new = OptState(es=es_state, key=key, generation=s.generation + 1, best_u=best_u,
                   best_fitness=best_fitness)
    return new, stats

  def search_ground(self, s: OptState) -> Ground:
    """The ground of this generation's search: flat, or (cfg.obstacles) controller.toml's
    row of small bumps at a phase drawn from the generation's key.  With several trials
    each trial meets the row at its own phase (one ground per walk, trial-major like the
    walks): where one generation's bumps fall decides a whole generation's fitness (a
    CoMan search from its shipped gait saw generations where every walk fell within 4 s
    next to ones where the best walked 60 s), so a particle's mean over phases is the
    fairer score.  With cfg.flat_trial the first trial walks flat ground instead."""
    if not self.cfg.obstacles:
      return self.ground
    g = self.robot.gains
    period = g["search.bump_period"]
    key = jax.random.fold_in(s.key[0], s.generation)
    K = self.cfg.trials
    if K == 1:   # (the draw of runs made before per-trial phases, so they resume alike)
      phase = period * jax.random.uniform(key, (), jnp.float32)
      return bumps(g["search.bump_height"], g["search.bump_half_width"], period, phase)
    walks = self.n_runs * self.cfg.popsize
    phase = jnp.repeat(period * jax.random.uniform(key, (K,), jnp.float32), walks)
    row = bumps(g["search.bump_height"], g["search.bump_half_width"], period)
    row = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, phase.shape), row)._replace(phase=phase)
    if self.cfg.flat_trial:
      # Trial 0 of every particle on flat ground (bumps of height 0): the ground the
      # re-evaluation and `jaxwalk evaluate` start from.
      first = jnp.arange(K * walks) < walks
      row = row._replace(height=jnp.where(first, 0.0, row.height))
    return row

  def _generation_fn(self, s: OptState, active):
    asked = self._ask(s)
    _, _, x, push, *_ = asked
    # The walks are trial-major, then run, then particle (as _tell reads them).
    walking = jnp.tile(jnp.repeat(active, self.cfg.popsize), self.cfg.trials)
    states = self._simulate(x, self.search_ground(s), push, walking)
    return self._tell(s, asked, states, active)

  def generation(self, s: OptState, active=None):
    """Run one generation -- ask, every rollout, tell -- as one jitted call.  active: (R,)
    bool, the runs whose state moves on (default all); a stopped run's particles are drawn
    but not walked: their walks end before their first step, so the batch keeps its shape
    (nothing recompiles) and, in the "lanes" layout (the XLA engine's default), compaction
    drops them at once, where walking them to the end had cost a sweep as much as a running
    instance's walks (the "reference" layout and the pallas kernel still step them, frozen,
    until the batch's early stop; on several devices compaction follows the device with the
    most walks); its CMA-ES state, key and best stay as they were, and its GenerationStats
    entries describe no walk.
    Returns (next OptState, GenerationStats)."""
    active = np.ones(self.n_runs, bool) if active is None else np.asarray(active, bool)
    if active.shape != (self.n_runs,):
      raise ValueError(f"active: {active.shape}, expected ({self.n_runs},)")
    return self._generation(self.place(s), *self._inputs(active))

  # -- batches of single walks (re-evaluation, recorded replays) --------------------------
  def _evaluate_fn(self, x, push, target, has):
    states = self._simulate(x, self.ground, push)
    return rollout_mod.metrics(self.robot, states, self.cfg.duration, target, has)

  def evaluate(self, params, push, target_speed) -> rollout_mod.Metrics:
    """Metrics of N walks of `cfg.duration` over the mesh, one jitted call.

    params (N, 20) in the bounds, push (N,) initial forward speeds [m/s], target_speed (N,)
    with None for natural speed.  Returns Metrics of (N,) numpy arrays.
    """
    has = np.asarray([v is not None for v in target_speed])
    target = np.asarray([0.0 if v is None else v for v in target_speed], np.float32)
    m = self._evaluate(*self._inputs(np.asarray(params, np.float32), np.asarray(push, np.float32),
                                     target, has))
    return jax.tree_util.tree_map(np.asarray, m)

  def _inputs(self, *arrays):
    """Host arrays replicated over the mesh (what a multi-host jit call needs)."""
    return jax.device_put(arrays, self.replicated)

  def _record_fn(self, x, push, target, has):
    fn = rollout_mod._record_fn(self.robot, self.n_steps, rollout_mod.RECORD_EVERY)
    states, infos = sharding.shard_batch(fn, self.mesh)(x, self.ground, push)
    return rollout_mod.metrics(self.robot, states, self.cfg.duration, target, has), infos

  def record(self, params, target_speed):
    """Nominal (unpushed) walks of N parameter sets, recorded, as one jitted call over the
    mesh.  Returns (Metrics of (N,) numpy arrays, StepInfo of (N, T, ...) numpy arrays); see
    rollout.trajectory_dict for one walk's trajectory."""
    n = len(target_speed)
    has = np.asarray([v is not None for v in target_speed])
    target = np.asarray([0.0 if v is None else v for v in target_speed], np.float32)
    m, infos = self._record(*self._inputs(np.asarray(params, np.float32),
                                          np.zeros((n,), np.float32), target, has))
    return jax.tree_util.tree_map(np.asarray, (m, infos))

  # -- results ------------------------------------------------------------------------------
  def best_params(self, s: OptState) -> np.ndarray:
    """(R, 20) best parameters so far, in the bounds."""
    return self._unit_to_params(s.best_u)

  def mean_params(self, s: OptState) -> np.ndarray:
    """(R, 20) the CMA-ES means, in the bounds."""
    return self._unit_to_params(s.es.mean)

  def _unit_to_params(self, u) -> np.ndarray:
    sp = self.robot.space
    u = np.clip(np.asarray(u, np.float64), 0.0, 1.0)
    return np.clip(sp.from_unit(u), sp.lower, sp.upper)   # exactly inside, in float64

  def reevaluation_pushes(self, seed: int) -> np.ndarray:
    """The initial pushes of the `reevaluations` noisy walks of a best solution: the ones
    rollout.rollout_batch draws from PRNGKey(seed)."""
    key = jax.random.PRNGKey(seed)
    return np.asarray(rollout_mod.push_speeds(key, self.cfg.reevaluations,
                                              self.robot.perturbation_speed))

  def select(self, s: OptState, seeds) -> list[dict]:
    """The result of every run: of its best-so-far sample and its CMA-ES mean, the one with
    the higher mean fitness over a nominal walk and `reevaluations` walks with random
    initial pushes (the thesis evaluates each best three times).

    With pushes in the search, the best-so-far sample can be one that got a lucky push; the
    mean is where the search converged.  All runs' walks go through one batched call.
    seeds: per run, the seed of its re-evaluation pushes.  Returns per run a dict: params
    (20,), nominal (metrics dict), reevaluations (list of metrics dicts), selection
    ({'chosen', 'scores'}) and candidates ({name: params}).
    """
    options = {"best_so_far": self.best_params(s), "cma_mean": self.mean_params(s)}
    n = self.cfg.reevaluations
    rows, push, target = [], [], []
    for r, spec in enumerate(self.cfg.runs):
      shakes = self.reevaluation_pushes(seeds[r])
      for name, x in options.items():
        for k in range(1 + n):
          rows.append(x[r])
          push.append(0.0 if k == 0 else shakes[k - 1])
          target.append(spec.target_speed)
    m = self.evaluate(np.stack(rows), np.asarray(push), target)
    out, i = [], 0
    for r in range(self.n_runs):
      scored = []
      for name, x in options.items():
        walks = [rollout_mod.metrics_dict(m, i + k) for k in range(1 + n)]
        i += 1 + n
        score = float(np.mean([w["fitness"] for w in walks]))
        scored.append((score, name, x[r], walks[0], walks[1:]))
      score, name, x, nominal, repeats = max(scored, key=lambda t: t[0])
      out.append({"params": x, "nominal": nominal, "reevaluations": repeats,
                  "selection": {"chosen": name, "scores": {t[1]: t[0] for t in scored}},
                  "candidates": {t[1]: t[2] for t in scored}})
    return out


@functools.lru_cache(maxsize=8)
def _shared(robot: Robot, cfg: OptimizerConfig, devices: int) -> Optimizer:
  return Optimizer(robot, cfg, devices=devices)
