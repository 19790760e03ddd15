"""Rollouts: the walker step scanned over time, batched over parameter vectors.

`rollout(robot, params)` runs one walk and returns its metrics (and, with record=True, a
decimated trajectory).  `rollout_batch(robot, params[B, 20])` runs B walks as one jitted
call; it is what the optimizer uses.  Both compile once per robot, duration and batch size
and stop early, chunk by chunk, once every walk in the batch has ended; a large batch goes
on in a smaller one once few of its walks are still walking (COMPACT_FACTOR, the same walks).

Metric names (also the JSON keys): distance [m], time_walked [s], average_speed [m/s],
cost_of_transport [J/(m kg)] (the muscles' metabolic energy after initiation, model.md §11:
no trunk actuator, no passive torque, no electrical energy), electrical_cost_of_transport
[J/(m kg)] (what every actuator, trunk included, drew from its supply after initiation:
copper losses plus mechanical power, joint_log.py), fitness, stage, steps, fell, and per
joint (`joints`) what it went through (joint_log.py).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk.model import fitness as fitness_mod
from jaxwalk.model import delay, joint_log
from jaxwalk.sim import walker
from jaxwalk.model.contact import Ground, flat_ground
from jaxwalk.assembly.params import as_reflex_params
from jaxwalk.assembly.config import check_duration
from jaxwalk.sim.robot import Robot, load_robot

CHUNK = 500          # steps per early-stop check
# Compaction (the "lanes" layout): once no more than 1/COMPACT_FACTOR of a batch's walks are
# still walking, they go on in a batch that much smaller, down to COMPACT_MIN walks (per
# device).  A search's walks end at very different times (a sweep generation's median walk
# falls in its first 15 s, its longest walks 60 s), and a vmapped step costs the whole
# batch whether its walks have ended or not.  Below ~100 walks a walk-step costs more
# (BENCHMARKS.md: 1.29 us at batch 1600, 1.73 at 100 on this CPU), so smaller batches
# save little; each size is one more compiled loop (~20 s to compile on 2 cores).  Halving
# rather than quartering ran a sweep-like batch of 2000 walks 1.21x faster (98.3 -> 81.2 s;
# down to 8 walks 75.5 s, not worth two more loops in every test's compile): BENCHMARKS.md,
# "Compaction".
COMPACT_FACTOR = 2
COMPACT_MIN = 32
RECORD_EVERY = 10    # steps between trajectory samples
METRICS = ("distance", "time_walked", "average_speed", "cost_of_transport",
           "electrical_cost_of_transport", "fitness", "stage", "steps", "fell", "time_on_stop",
           "peak_stop_torque", "swing_knee_flexion", "off_actuator_share")
COT_COUNTS, ECOT_COUNTS = joint_log.COT_COUNTS, joint_log.ECOT_COUNTS
_MIN_WALK = 0.1      # [m] walked after initiation below which no cost of transport exists


class Metrics(NamedTuple):
  distance: jax.Array
  time_walked: jax.Array
  average_speed: jax.Array
  cost_of_transport: jax.Array
  fitness: jax.Array
  stage: jax.Array
  steps: jax.Array
  fell: jax.Array
  walked_after_init: jax.Array
  diverged: jax.Array
  stop_share: jax.Array        # (..., A) share of the walking time each joint spent on a stop
  stop_peak: jax.Array         # (..., A) largest hardware-stop torque while walking [Nm]
  swing_knee_flexion: jax.Array  # mean over swings of the largest knee flexion [rad]
  electrical_cot: jax.Array    # [J/(m kg)]
  soft_share: jax.Array        # (..., A) on the soft limit
  saturation_share: jax.Array  # (..., A) at the supply voltage
  torque_limit_share: jax.Array  # (..., A) reference at the torque limit
  soft_peak: jax.Array         # (..., A) [Nm]
  speed_peak: jax.Array        # (..., A) [rad/s]
  off_actuator_share: jax.Array  # (..., A) share of the torque impulse not from the actuator


def metrics(robot: Robot, s: walker.WalkerState, duration: float, target_speed, has_target) -> Metrics:
  """Metrics of a finished walk (works batched)."""
  dt = robot.dt
  time_walked = s.steps_alive.astype(jnp.float32) * dt
  distance = s.x_last - s.x_start
  walk_time = time_walked - robot.init.duration
  walked = s.x_last - s.x_init_end
  speed = jnp.where(walk_time > 0.0, walked / jnp.maximum(walk_time, dt), 0.0)
  cot = s.energy / (robot.mass * jnp.maximum(walked, _MIN_WALK))
  fell = s.fell | s.diverged
  fp = fitness_mod.params_for(robot, duration)
  fit, stage = fitness_mod.staged_fitness(distance, time_walked, speed, cot, fell, fp,
                                          target_speed, has_target)
  flexion = s.swing_flex_sum / jnp.maximum(s.swing_count, 1).astype(jnp.float32)
  j = s.joints
  off_share = joint_log.off_actuator_share(j)
  factor = fitness_mod.knee_factor(flexion, fp) * fitness_mod.actuator_factor(
      jnp.max(off_share, axis=-1), fp)
  fit = jnp.where(stage >= 2, fit * factor, fit)
  walking_steps = jnp.maximum(s.steps_alive - robot.steps(robot.init.duration), 1)
  share = lambda n: n / walking_steps[..., None].astype(jnp.float32)
  return Metrics(distance=distance, time_walked=time_walked, average_speed=speed,
                 cost_of_transport=cot, fitness=fit, stage=stage, steps=s.steps_alive,
                 fell=fell, walked_after_init=walked, diverged=s.diverged,
                 stop_share=share(j.stop_steps), stop_peak=j.stop_peak, swing_knee_flexion=flexion,
                 electrical_cot=j.electrical_energy / (robot.mass * jnp.maximum(walked, _MIN_WALK)),
                 soft_share=share(j.soft_steps), saturation_share=share(j.sat_steps),
                 torque_limit_share=share(j.limit_steps), soft_peak=j.soft_peak,
                 speed_peak=j.speed_peak, off_actuator_share=off_share)


def _initial_states(robot: Robot, params, push, walking=None):
  return walker.initial_states(robot, params, push, walking)


def _chunk(robot: Robot, n_steps: int, state, p, ground: Ground, k0, unroll: int = 1):
  """CHUNK steps of one walk from step k0 (a walk that has ended stays frozen)."""
  body = lambda s, k: (walker.step(robot, p, s, ground, k, n_steps, shared_fences=False)[0], None)
  return jax.lax.scan(body, state, k0 + jnp.arange(CHUNK, dtype=jnp.int32), unroll=unroll)[0]


def _ground_axis(ground: Ground):
  """None for one ground shared by the batch, 0 for one ground per walk (fields (B,))."""
  return 0 if jnp.ndim(ground.height) == 1 else None


# How a batch is laid out in the compiled step (the physics is the same in all three):
#   "reference"  today's step before issue 18, kept for the tests: the batch vmapped around
#                the scan (walks on the first axis), fences offset per walk, robot constants
#                passed in as arrays;
#   "lanes"      the batch vmapped inside the scan with the walks on the LAST axis, so every
#                per-walk scalar of the step is one contiguous row of B values; fences
#                offset by the step counter (shared); robot constants folded at trace time;
#   "single"     B == 1: the step unbatched (no batch axis at all), otherwise as "lanes".
# "auto" (the default) takes "single" at B == 1 and "lanes" above (bench/bench_rollout.py).
LAYOUTS = ("auto", "lanes", "single", "reference")


def _layout(layout: str, batch: int) -> str:
  if layout not in LAYOUTS:
    raise ValueError(f"unknown layout {layout!r} (one of {', '.join(LAYOUTS)})")
  if layout == "auto":
    return "single" if batch == 1 else "lanes"
  return layout


def _as_constant(a):
  return np.asarray(a) if isinstance(a, jax.Array) else a


def folded(robot: Robot) -> Robot:
  """The robot with its model constants as numpy arrays, so XLA folds them into the step
  (closed-over jax arrays reach the compiled step as run-time operands)."""
  fields = ("muscles", "geometry", "sea", "dc", "init")
  return dataclasses.replace(robot, **{f: jax.tree_util.tree_map(_as_constant, getattr(robot, f))
                                       for f in fields})


# Batch axis of each WalkerState field in the "lanes" layout.  The joint state is read
# one dof at a time (q[k]), so its walks go last: each q[k] is one contiguous row.  The
# other vectors (muscles, SEAs, contact points, the delay line, counters) are built and
# read whole by elementwise code, which XLA emits walks-first, so they stay on the first
# axis: a carry on the last axis would cost a transpose of it every step (the delay line's
# alone was a quarter of the step).
_LANE_AXES = walker.WalkerState(*[(-1 if f in ("qpos", "qvel") else 0) for f in walker.WalkerState._fields])


def _to_lanes(states):
  return states._replace(qpos=states.qpos.T, qvel=states.qvel.T)


def compaction_sizes(batch: int, minimum: int = COMPACT_MIN, factor: int = COMPACT_FACTOR) -> list[int]:
  """The batch sizes a lanes batch walks in: batch, batch // factor, ... while >= minimum."""
  sizes = [batch]
  while sizes[-1] // factor >= max(minimum, 1):
    sizes.append(sizes[-1] // factor)
  return sizes


def _take_walks(walks, keep, g_axis):
  """(states in lanes, params, ground) of the walks `keep`."""
  states, p, g = walks
  states = walker.WalkerState(*[jax.tree_util.tree_map(lambda a: jnp.take(a, keep, axis=ax), f)
                                for f, ax in zip(states, _LANE_AXES)])
  g = g if g_axis is None else jax.tree_util.tree_map(lambda a: a[keep], g)
  return states, jax.tree_util.tree_map(lambda a: a[keep], p), g


def _scatter_lanes(full, part, index):
  """`full` (lanes) with walks `index` replaced by those of `part`."""
  def put(a, b, ax):
    return a.at[..., index].set(b) if ax == -1 else a.at[index].set(b)
  return walker.WalkerState(*[jax.tree_util.tree_map(lambda a, b: put(a, b, ax), f, g)
                              for f, g, ax in zip(full, part, _LANE_AXES)])


@functools.lru_cache(maxsize=None)
def _simulate_fn(robot: Robot, n_steps: int, layout: str = "auto", unroll: int | None = None,
                 sync_axis: str | None = None, compact_min: int = COMPACT_MIN,
                 compact_factor: int = COMPACT_FACTOR):
  """jit(params (B, 20), ground, push (B,)[, walking (B,)]) -> final states, stopping once all
  have ended (walking: the walks that walk at all, walker.initial_states).

  `ground` is one Ground for every walk, or a Ground of (B,) fields, one per walk.  The
  states come back with the walks on the first axis whatever the layout.  The robot's
  engine (robot.toml [sim] engine) picks how a chunk is stepped: "pallas" runs it as one
  GPU kernel (kernel.py), "unroll" unrolls the reference layout's scan kernel.UNROLL steps.
  A robot in the "legacy" torques walks in the "reference" layout under "auto": the step
  its shipped gaits were found with, so they replay bit for bit.

  sync_axis: under shard_map, the mesh axis whose devices go on a chunk at a time until
  every device's walks have ended (a device whose walks have all ended skips its chunks;
  the same walks, another compiled program, so float32 rounding may differ).  XLA:CPU's host devices meet in the collectives after the loop and abort a
  program whose devices arrive more than 40 s apart (rendezvous.cc, no flag), which a NAO
  generation's uneven falls reached on two host devices.

  compact_min: in the "lanes" layout, the smallest batch the walks still walking move to
  (compaction_sizes); a batch below compact_factor * compact_min is never compacted.  Under sync_axis the devices move together (on the largest device's count).
  compact_factor: how much smaller each next batch is (compaction_sizes).
  """
  if unroll is None and robot.cfg.engine == "pallas":
    from jaxwalk.sim import kernel
    return kernel.simulate_fn(robot, n_steps, kernel.kernel_config())
  if unroll is None:
    from jaxwalk.sim import kernel
    unroll = kernel.UNROLL if robot.cfg.engine == "unroll" else 1
  if layout == "auto" and (unroll > 1 or robot.torques.legacy_replay):
    layout = "reference"
  n_chunks = -(-n_steps // CHUNK)

  def cond(c):
    states, i = c
    alive = jnp.any(states.alive)
    if sync_axis is not None:
      alive = jax.lax.psum(alive.astype(jnp.int32), sync_axis) > 0
    return (i < n_chunks) & alive

  def unless_done(chunk_fn, states_of=lambda c: c):
    """Under sync_axis a device whose own walks have all ended skips its chunks (frozen
    walks stay as they are) while the others finish.  states_of: the WalkerState of the
    chunk's carry."""
    if sync_axis is None:
      return chunk_fn
    return lambda c, i: jax.lax.cond(jnp.any(states_of(c).alive), lambda c: chunk_fn(c, i),
                                     lambda c: c, c)

  def most_alive(states):
    """The number of walks still walking (under sync_axis: on the device with the most)."""
    n = jnp.sum(states.alive.astype(jnp.int32))
    return n if sync_axis is None else jax.lax.pmax(n, sync_axis)

  def run_reference(params, ground: Ground, push, walking=None):
    rp = as_reflex_params(params)
    states = _initial_states(robot, rp, push, walking)
    chunk = lambda state, p, g, k0: _chunk(robot, n_steps, state, p, g, k0, unroll)
    g_axis = _ground_axis(ground)

    # The step index is shared by the batch (in_axes None): see walker.step.
    batched = unless_done(lambda s, i: jax.vmap(chunk, in_axes=(0, 0, g_axis, None))(s, rp, ground, i * CHUNK))

    def loop(c):
      states, i = c
      return batched(states, i), i + 1

    states, _ = jax.lax.while_loop(cond, loop, (states, jnp.int32(0)))
    return states

  def run(params, ground: Ground, push, walking=None):
    kind = _layout(layout, params.shape[0])
    if kind == "reference":
      return run_reference(params, ground, push, walking)
    rp = as_reflex_params(params)
    states = _initial_states(robot, rp, push, walking)
    fr = folded(robot)
    g_axis = _ground_axis(ground)
    step = lambda s, p, g, k: walker.step(fr, p, s, g, k, n_steps)[0]
    if kind == "single":
      squeeze = lambda t: jax.tree_util.tree_map(lambda a: a[0], t)
      states, rp = squeeze((states, rp))
      ground = ground if g_axis is None else squeeze(ground)
      # Every buffer of one walk's step small, so that XLA:CPU runs it on one thread with
      # no hand-offs (delay.SMALL_BYTES): the delay line split, the step index carried.
      states = states._replace(delay=delay.split(states.delay, robot.delays, 0))

      def chunk(states, i):
        body = lambda c, _: ((step(c[0], rp, ground, c[1]), c[1] + 1), None)
        return jax.lax.scan(body, (states, i * CHUNK), None, length=CHUNK)[0][0]
      chunk = unless_done(chunk)

      def loop(c):
        states, i = c
        return chunk(states, i), i + 1

      states, i = jax.lax.while_loop(cond, loop, (states, jnp.int32(0)))
      states = states._replace(delay=delay.join(states.delay, robot.delays, robot.delay_length,
                                                i * CHUNK))
      return jax.tree_util.tree_map(lambda a: a[None], states)

    # The step index is shared by the batch (in_axes None): see walker.step.
    step = jax.vmap(step, in_axes=(_LANE_AXES, 0, g_axis, None), out_axes=_LANE_AXES)

    def lanes_chunk(c, i):
      states, p, g = c
      body = lambda s, k: (step(s, p, g, k), None)
      ks = i * CHUNK + jnp.arange(CHUNK, dtype=jnp.int32)
      return jax.lax.scan(body, states, ks)[0], p, g
    lanes_chunk = unless_done(lanes_chunk, lambda c: c[0])

    def loop(c):
      walks, i = c
      return lanes_chunk(walks, i), i + 1

    full = _to_lanes(states)
    walks, index, i = (full, rp, ground), jnp.arange(params.shape[0]), jnp.int32(0)
    sizes = compaction_sizes(params.shape[0], compact_min, compact_factor)
    for smaller in sizes[1:]:
      # Walk at this size while more than `smaller` walks (on any device) are walking...
      walks, i = jax.lax.while_loop(lambda c: cond((c[0][0], c[1])) & (most_alive(c[0][0]) > smaller),
                                    loop, (walks, i))
      # ...then on with the first `smaller` of them, the walking ones first (the rest ended,
      # frozen: their states are final).
      full = _scatter_lanes(full, walks[0], index)
      keep = jnp.argsort(jnp.logical_not(walks[0].alive), stable=True)[:smaller]
      walks, index = _take_walks(walks, keep, g_axis), index[keep]
    walks, i = jax.lax.while_loop(lambda c: cond((c[0][0], c[1])), loop, (walks, i))
    return _to_lanes(_scatter_lanes(full, walks[0], index))

  return jax.jit(run)


@functools.lru_cache(maxsize=None)
def _record_fn(robot: Robot, n_steps: int, every: int):
  """jit(params (B, 20), ground, push (B,)) -> (final states, StepInfo every `every` steps).

  The step as _simulate_fn's "single" layout has it (constants folded, fences offset by
  the step counter), walk by walk, so a recorded walk is the walk rollout() reports; in the
  "legacy" torques, the "reference" layout's step, for the same reason."""
  n_frames = -(-n_steps // every)
  legacy = robot.torques.legacy_replay
  fr = robot if legacy else folded(robot)

  def run(params, ground: Ground, push):
    rp = as_reflex_params(params)
    states = _initial_states(robot, rp, push)

    def one(state, p):
      def frame(s, k0):
        inner = lambda s2, k: walker.step(fr, p, s2, ground, k, n_steps, shared_fences=not legacy)
        s, infos = jax.lax.scan(inner, s, k0 + jnp.arange(every, dtype=jnp.int32))
        return s, jax.tree_util.tree_map(lambda a: a[0], infos)
      if legacy:
        return jax.lax.scan(frame, state, every * jnp.arange(n_frames, dtype=jnp.int32))
      # As _simulate_fn's "single" layout: small buffers in the step (delay.SMALL_BYTES).
      state = state._replace(delay=delay.split(state.delay, robot.delays, 0))
      last, infos = jax.lax.scan(frame, state, every * jnp.arange(n_frames, dtype=jnp.int32))
      return last._replace(delay=delay.join(last.delay, robot.delays, robot.delay_length,
                                            n_frames * every)), infos

    if params.shape[0] == 1:
      out = one(*jax.tree_util.tree_map(lambda a: a[0], (states, rp)))
      return jax.tree_util.tree_map(lambda a: a[None], out)
    return jax.vmap(one)(states, rp)

  return jax.jit(run)


def _as_robot(robot) -> Robot:
  return robot if isinstance(robot, Robot) else load_robot(robot)


def push_speeds(key, n: int, sd):
  """n random initial pushes [m/s]: forward speeds added to the standing start, normal with
  standard deviation sd.  The one draw of every push: a search's walks (sd the robot's
  perturbation_speed), a best's re-evaluations and the robustness table (twice that)."""
  return sd * jax.random.normal(key, (n,), jnp.float32)


def _pushes(robot: Robot, batch: int, key):
  if key is None:
    return jnp.zeros((batch,), jnp.float32)
  return push_speeds(key, batch, robot.perturbation_speed)


def _check_duration(robot: Robot, duration: float):
  check_duration(duration, robot.init.duration)


def simulate(robot, params, *, duration: float = 60.0, key=None,
             ground: Ground | None = None, layout: str = "auto") -> walker.WalkerState:
  """Final WalkerStates of B walks (params (B, 20)), for callers that need more than metrics.

  layout: how the batch is laid out in the compiled step (LAYOUTS; the same walks)."""
  robot = _as_robot(robot)
  _check_duration(robot, duration)
  params = jnp.asarray(params, jnp.float32)
  ground = flat_ground() if ground is None else ground
  return _simulate_fn(robot, robot.steps(duration), layout)(params, ground,
                                                            _pushes(robot, params.shape[0], key))


def rollout_batch(robot, params, *, target_speed=None, duration: float = 60.0,
                  key=None, ground: Ground | None = None) -> Metrics:
  """B walks as one jitted call; params (B, 20).  Returns Metrics of (B,) arrays.

  Parameters are not checked against their bounds here (the optimizer maps its search box
  into them); use rollout() or ParamSpace.check for user input.
  """
  robot = _as_robot(robot)
  states = simulate(robot, params, duration=duration, key=key, ground=ground)
  has = target_speed is not None
  return metrics(robot, states, duration, jnp.float32(target_speed if has else 0.0), has)


def rollout(robot, params, *, target_speed=None, duration: float = 60.0, record: bool = False,
            key=None, ground: Ground | None = None, layout: str = "auto"):
  """One walk.  Returns a dict of the metrics; with record=True also 'trajectory', a dict of
  numpy arrays sampled every RECORD_EVERY steps (see trajectory_dict).  layout (LAYOUTS,
  without record): "reference" replays a walk with the step before issue 18."""
  robot = _as_robot(robot)
  _check_duration(robot, duration)
  x = robot.space.check(np.asarray(params, np.float64))
  params = jnp.asarray(x[None, :], jnp.float32)
  n = robot.steps(duration)
  ground = flat_ground() if ground is None else ground
  push = _pushes(robot, 1, key)
  has = target_speed is not None
  target = jnp.float32(target_speed if has else 0.0)
  if record:
    states, infos = _record_fn(robot, n, RECORD_EVERY)(params, ground, push)
  else:
    states, infos = _simulate_fn(robot, n, layout)(params, ground, push), None
  m = metrics(robot, states, duration, target, has)
  out = metrics_dict(m, 0, robot)
  if record:
    out["trajectory"] = trajectory_dict(robot, infos, 0)
  return out


def metrics_dict(m: Metrics, index: int | None = None, robot: Robot | None = None) -> dict:
  """Plain Python metrics of walk `index` (None for unbatched arrays).

  time_on_stop is the largest share of the walking time (after initiation) any joint spent
  beyond its hardware range, peak_stop_torque the largest hardware-stop torque; with the
  robot given, `stops` names them per joint and `joints` holds every joint's log
  (joint_dict), `torques` names the variant and `actuator_factor` is the fitness's factor
  for off_actuator_share, the largest share of a joint's torque impulse not from its actuator.
  """
  pick = (lambda a: np.asarray(a)) if index is None else (lambda a: np.asarray(a)[index])
  walked = float(pick(m.walked_after_init))
  cot = float(pick(m.cost_of_transport))
  ecot = float(pick(m.electrical_cot))
  share, peak = pick(m.stop_share), pick(m.stop_peak)
  worst = float(np.max(pick(m.off_actuator_share)))
  extra = {"time_on_stop": float(np.max(share)), "peak_stop_torque": float(np.max(peak)),
           "swing_knee_flexion": float(pick(m.swing_knee_flexion)),
           "off_actuator_share": round(worst, 4)}
  if robot is not None:
    # What the fitness kept of itself for that share (from stage 2 on; model.md 11.6).
    extra["actuator_factor"] = round(float(fitness_mod.actuator_factor(
        worst, fitness_mod.params_for(robot, 60.0))), 4)
    extra["stops"] = {j: {"share": round(float(a), 4), "peak_torque": round(float(b), 3)}
                      for j, a, b in zip(robot.actuators, share, peak)}
    extra["joints"] = joint_dict(m, robot, pick)
    extra["torques"] = robot.torques.name
  return {
      "distance": float(pick(m.distance)),
      "time_walked": float(pick(m.time_walked)),
      "average_speed": float(pick(m.average_speed)),
      # Undefined when the robot hardly moved after initiation.
      "cost_of_transport": cot if walked >= _MIN_WALK else None,
      "electrical_cost_of_transport": ecot if walked >= _MIN_WALK else None,
      "fitness": float(pick(m.fitness)),
      "stage": int(pick(m.stage)),
      "steps": int(pick(m.steps)),
      "fell": bool(pick(m.fell)),
      **extra,
  }


def joint_dict(m: Metrics, robot: Robot, pick=np.asarray) -> dict:
  """Per actuated joint: shares of the walking time on its soft limit, on its hardware
  stop, at voltage saturation and at its torque limit; peak stop and soft-limit torques
  against its rating (torque_limit); peak speed against its speed limit (the motor's
  no-load speed at the supply voltage, None for an ideal source); the share of its torque
  impulse that did not come from its actuator."""
  fields = dict(soft_share=m.soft_share, stop_share=m.stop_share,
                saturation_share=m.saturation_share, torque_limit_share=m.torque_limit_share,
                peak_stop_torque=m.stop_peak, peak_soft_torque=m.soft_peak,
                peak_speed=m.speed_peak, off_actuator_share=m.off_actuator_share)
  vals = {k: pick(v) for k, v in fields.items()}
  out = {}
  for i, name in enumerate(robot.actuators):
    row = {k: round(float(v[i]), 4) for k, v in vals.items()}
    lim, vmax = float(robot.torque_limit[i]), float(robot.speed_limit[i])
    row["torque_limit"] = round(lim, 3)
    row["peak_stop_over_rating"] = round(row["peak_stop_torque"] / lim, 4)
    row["speed_limit"] = round(vmax, 3) if np.isfinite(vmax) else None
    row["peak_speed_over_limit"] = round(row["peak_speed"] / vmax, 4) if np.isfinite(vmax) else None
    out[name] = row
  return out


def trajectory_dict(robot: Robot, infos: walker.StepInfo, index: int = 0) -> dict:
  """Named numpy arrays of one recorded walk, cut at the last alive sample."""
  take = lambda a: np.asarray(a)[index]
  qpos, qvel = take(infos.qpos), take(infos.qvel)
  names = [robot.mj_model.joint(i).name for i in range(robot.mj_model.njnt)]
  traj = {
      "time": take(infos.time),
      "joint_names": names,
      "qpos": qpos, "qvel": qvel,
      "actuators": list(robot.actuators), "limit_torque": take(infos.limit_torque),
      "soft_torque": take(infos.soft_torque), "electrical_power": take(infos.electrical_power),
      "torque": take(infos.torque), "torque_ref": take(infos.torque_ref),
      "foot_force": take(infos.foot_force),     # (T, 2 feet, (Fx, Fz))
      "muscles": list(robot.muscle_names),
      "stim": take(infos.stim), "act": take(infos.act), "muscle_force": take(infos.muscle_force),
      "metabolic_power": take(infos.metabolic_power), "muscle_power": take(infos.muscle_power),
      "stance": take(infos.stance), "com": take(infos.com),
      "dt": robot.dt * RECORD_EVERY,
  }
  return traj
