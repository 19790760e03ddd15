"""Staged fitness of a walk (docs/model.md section 11, thesis 4.5.1).  Higher is better.

Stages are entered in order; each scores 0..100 and the total is 100 per completed stage
plus the current stage's score:
  1. distance: 100 d / d_min                                  (until d >= d_min)
  2. survival: 100 t / T                                      (entered at d >= d_min)
  3. target speed (optional): 100 exp(-(v - v_ref)^2 / (2 s_v^2))   (entered after T)
  4. cost of transport: 100 exp(-CoT^2 / (2 s_c^2))           (entered when |v - v_ref| <
     v_margin, or after T when stage 3 is off; it is then the third stage)
T is the rollout duration; d_min is given for the reference duration (60 s) and scales
with T, so short rollouts keep the same demand on speed.  A robot may add a swing-knee
flexion factor (robot.toml [fitness] swing_knee_flexion, knee_factor) from stage 2 on, and
every honest-torque walk has the actuator factor (actuator_factor, docs/model.md section
11.6): a walk that leans on its hardware stops scores less from stage 2 on.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from jaxwalk.model.joint_log import OFF_ACTUATOR_MAX


class FitnessParams(NamedTuple):
  d_min: float            # [m] over `duration`
  duration: float         # [s]
  speed_sigma: float      # [m/s]
  v_margin: float         # [m/s]
  cot_sigma: float        # [J/(m kg)]
  swing_knee_flexion: float = 0.0   # [rad] target mean peak swing-knee flexion, 0: off
  off_actuator_max: float = 0.0     # share of a joint's torque impulse from outside its
                                    # actuator that costs nothing (actuator_factor); 0: off


def params_for(robot, duration: float) -> FitnessParams:
  """The robot's fitness figures for a rollout of `duration` seconds."""
  cfg = robot.cfg
  return FitnessParams(d_min=cfg.d_min * duration / cfg.reference_duration, duration=duration,
                       speed_sigma=cfg.speed_sigma, v_margin=cfg.v_margin, cot_sigma=robot.cot_sigma,
                       swing_knee_flexion=cfg.swing_knee_flexion,
                       off_actuator_max=OFF_ACTUATOR_MAX if robot.actuator_fitness else 0.0)


def knee_factor(mean_flexion, p: FitnessParams):
  """For NAO's straight-kneed gaits (the thesis's 5.2.1 suggests rewarding knee flexion, as
  an extra stage; jaxwalk makes it a factor): a walk whose swinging knees flex less than
  the target on average keeps only part of its fitness,
  0.5 + 0.5 min(1, flexion / target); 1 when the term is off (target 0)."""
  if p.swing_knee_flexion <= 0.0:
    return 1.0
  return 0.5 + 0.5 * jnp.clip(mean_flexion / p.swing_knee_flexion, 0.0, 1.0)


# Past the allowance, the factor falls linearly to its floor over this many percentage points
# of off-actuator share, so a walk that takes 11% of some joint's torque from a stop keeps half
# its fitness: a gait `jaxwalk ship` would refuse cannot outscore an honest one a stage below.
ACTUATOR_FACTOR_SPAN = 0.10
ACTUATOR_FACTOR_FLOOR = 0.5


def actuator_factor(worst_share, p: FitnessParams):
  """The brief: every joint torque made by the robot's actuator.  worst_share: the largest
  share of any joint's torque impulse that came from outside its actuator (a hardware stop,
  or a soft limit acting on the joint; joint_log.off_actuator_share).  Up to the allowance
  p.off_actuator_max (the ship rule's, joint_log.OFF_ACTUATOR_MAX) the factor is 1, then
  1 - 0.5 clip((share - allowance) / 0.1, 0, 1); 1 when the term is off (allowance 0: the
  legacy torques, and runs started before the factor existed)."""
  if p.off_actuator_max <= 0.0:
    return 1.0
  over = jnp.clip((worst_share - p.off_actuator_max) / ACTUATOR_FACTOR_SPAN, 0.0, 1.0)
  return 1.0 - (1.0 - ACTUATOR_FACTOR_FLOOR) * over


TARGET_STAGE = 4     # the stage of a walk at its target speed


def on_target(speed, target_speed, fell, v_margin):
  """A walk is at its target speed when it did not fall and its average speed is within
  v_margin of the target (model.md §11): the entry into stage 4, and what a sweep counts as a
  target reached.  Works on Python numbers and on (traced) arrays alike."""
  return (abs(speed - target_speed) < v_margin) & ~fell if hasattr(fell, "dtype") else \
      bool(not fell and abs(speed - target_speed) < v_margin)


def at_target(stage) -> bool:
  """Whether a stage (of a walk, or of a run's best so far) is the at-target stage."""
  return int(stage) == TARGET_STAGE


NATURAL_FINAL_STAGE = 3   # the last stage of a natural-speed walk: it went d_min, survived T,
                          # and only its cost of transport is left to score


def at_final_stage(stage, has_target: bool) -> bool:
  """Whether a stage is the last one its run's fitness has: at_target for a run with a target
  speed, else the cost-of-transport stage (NATURAL_FINAL_STAGE) a natural-speed walk enters
  once it has survived the whole rollout.  What a search's patience waits for before it may
  stop an instance (search/patience.py)."""
  return at_target(stage) if has_target else int(stage) >= NATURAL_FINAL_STAGE


def gaussian_score(x, sigma):
  return 100.0 * jnp.exp(-0.5 * (x / sigma) ** 2)


def staged_fitness(distance, time_walked, speed, cot, fell, p: FitnessParams,
                   target_speed=0.0, has_target=False):
  """Returns (fitness, stage), stage in 1..4 (1..3 without a target speed).

  `has_target` and `target_speed` may be traced, so one compiled function serves every
  target speed.
  """
  s1 = 100.0 * jnp.clip(distance / p.d_min, 0.0, 1.0)
  s2 = 100.0 + 100.0 * jnp.clip(time_walked / p.duration, 0.0, 1.0)
  cot_score = gaussian_score(cot, p.cot_sigma)
  far = distance >= p.d_min
  survived = far & ~fell
  err = speed - target_speed
  on_speed = jnp.abs(err) < p.v_margin     # with survived: on_target(speed, target, fell)
  with_target = jnp.where(on_speed, 300.0 + cot_score, 200.0 + gaussian_score(err, p.speed_sigma))
  last = jnp.where(has_target, with_target, 200.0 + cot_score)
  last_stage = jnp.where(has_target, jnp.where(on_speed, TARGET_STAGE, 3), 3)
  fit = jnp.where(survived, last, jnp.where(far, s2, s1))
  stage = jnp.where(survived, last_stage, jnp.where(far, 2, 1))
  return fit, stage
