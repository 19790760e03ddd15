"""How robust a parameter set is: a table of walks under conditions a gait meets (issue 10).

    jaxwalk evaluate PARAMS --robot R [--pushes 8] [--json]

Conditions, each one walk (the pushes N walks):

  flat 60 s            the nominal walk the fitness is defined on (model.md §11)
  flat 90 s            half as long again
  push +-v             N walks with a random initial forward push of the pelvis, normal with
                       sd 2x the search's push (controller.toml search.perturbation_speed)
  bumps h              a row of raised-cosine bumps h high (0.02, 0.04, 0.06 L_R: 1, 2 and
                       3 cm on CoMan), 0.05 L_R half-width, one every 0.6 L_R from 0.3 L_R
                       ahead of the feet -- the search's bumps (optimizer.search_ground) are
                       the lowest of these
  slope +-2%           an incline of 2% up or down (the contact spring stays vertical, so
                       this is the small-slope approximation)
  bumps, shifted       (--bump-phases N, none by default) the lowest row again N times, moved
                       on by (k + 1/2)/N of its period: where the feet meet a row decides
                       a walk (CoMan's shipped gait walks 3-22 s on it, by phase), so one
                       row alone says little

All 60 s conditions run as one jitted batched call (one ground per walk); the 90 s walk is a
second call.  Per condition: survived or fell, distance, time walked, speed, CoT (the
muscles' metabolic energy), electrical CoT (every actuator's copper losses and mechanical
power), fitness, and per joint what it went through (rollout.joint_dict; joint_table
prints the nominal walk's).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk.sim import rollout
from jaxwalk.model.contact import Ground

BUMP_HEIGHTS = (0.02, 0.04, 0.06)   # fractions of L_R
SLOPES = (0.02, -0.02)


def conditions(robot, pushes: int, seed: int = 0, bump_phases: int = 0):
  """[(label, ground dict, push)] of the 60 s conditions."""
  L = robot.cfg.leg_length
  flat = dict(slope=0.0, height=0.0, half_width=0.05 * L, period=0.6 * L, phase=0.0)
  rows = [("flat 60 s", flat, 0.0)]
  sd = 2.0 * robot.perturbation_speed
  for v in np.asarray(rollout.push_speeds(jax.random.PRNGKey(seed), pushes, sd)):
    rows.append((f"push {v:+.3f} m/s", flat, float(v)))
  for h in BUMP_HEIGHTS:
    rows.append((f"bumps {100 * h * L:.1f} cm ({h:g} L_R)", dict(flat, height=h * L, phase=0.3 * L), 0.0))
  for sl in SLOPES:
    rows.append((f"slope {100 * sl:+.0f}%", dict(flat, slope=sl), 0.0))
  h = BUMP_HEIGHTS[0]
  for k in range(bump_phases):
    shift = (k + 0.5) / bump_phases
    rows.append((f"bumps {100 * h * L:.1f} cm ({h:g} L_R), shifted {shift:.3f} period",
                 dict(flat, height=h * L, phase=(0.3 + 0.6 * shift) * L), 0.0))
  return rows


def _batched_ground(rows) -> Ground:
  return Ground(**{f: jnp.asarray([g[f] for _, g, _ in rows], jnp.float32) for f in Ground._fields})


def evaluate(robot, params, *, pushes: int = 8, seed: int = 0, duration: float = 60.0,
             long_duration: float = 90.0, bump_phases: int = 0) -> list[dict]:
  """The robustness table of `params` (20,) as a list of rows (dicts)."""
  x = robot.space.check(np.asarray(params, np.float64))
  rows = conditions(robot, pushes, seed, bump_phases)
  rows[0] = (f"flat {duration:g} s",) + rows[0][1:]
  batch = jnp.asarray(np.tile(x[None], (len(rows), 1)), jnp.float32)
  push = jnp.asarray([p for *_, p in rows], jnp.float32)
  n = robot.steps(duration)
  states = rollout._simulate_fn(robot, n)(batch, _batched_ground(rows), push)
  m = rollout.metrics(robot, states, duration, jnp.float32(0.0), False)
  out = []
  for i, (label, _, p) in enumerate(rows):
    d = rollout.metrics_dict(m, i, robot)
    out.append({"condition": label, "duration": duration, "push": p, "survived": not d["fell"], **d})
  long = rollout.simulate(robot, batch[:1], duration=long_duration)
  d = rollout.metrics_dict(rollout.metrics(robot, long, long_duration, jnp.float32(0.0), False), 0,
                           robot)
  out.insert(1, {"condition": f"flat {long_duration:g} s", "duration": long_duration, "push": 0.0,
                 "survived": not d["fell"], **d})
  return out


def table(rows: list[dict]) -> str:
  """Markdown table of evaluate()'s rows."""
  lines = ["| condition | survived | distance [m] | walked [s] | speed [m/s] | CoT [J/(m kg)] "
           "| electrical CoT [J/(m kg)] |",
           "|---|:---:|---:|---:|---:|---:|---:|"]
  fmt = lambda v: "-" if v is None else f"{v:.2f}"
  for r in rows:
    lines.append(f"| {r['condition']} | {'yes' if r['survived'] else 'fell'} | {r['distance']:.2f} | "
                 f"{r['time_walked']:.1f} | {r['average_speed']:.3f} | {fmt(r['cost_of_transport'])} "
                 f"| {fmt(r.get('electrical_cost_of_transport'))} |")
  survived = sum(r["survived"] for r in rows)
  lines.append(f"\n{survived} of {len(rows)} walks survived.  CoT: {rollout.COT_COUNTS}; "
               f"electrical CoT: {rollout.ECOT_COUNTS}.")
  return "\n".join(lines)


JOINT_COLUMNS = (("soft_share", "on soft limit", "{:.1%}"), ("stop_share", "on stop", "{:.1%}"),
                 ("peak_stop_torque", "peak stop [Nm]", "{:.1f}"),
                 ("peak_soft_torque", "peak soft [Nm]", "{:.1f}"),
                 ("torque_limit", "rating [Nm]", "{:.1f}"),
                 ("saturation_share", "at voltage", "{:.1%}"),
                 ("torque_limit_share", "at torque limit", "{:.1%}"),
                 ("peak_speed", "peak speed [rad/s]", "{:.2f}"),
                 ("speed_limit", "speed limit [rad/s]", "{:.2f}"),
                 ("off_actuator_share", "off actuator", "{:.1%}"))


def joint_table(row: dict) -> str:
  """Markdown table of one walk's per-joint log (a row with 'joints', rollout.joint_dict):
  shares of the walking time after initiation; 'off actuator' is the share of the joint's
  torque impulse that did not come from its actuator (hardware stops, and soft limits where
  they act on the joint)."""
  joints = row.get("joints") or {}
  head = "| joint | " + " | ".join(c[1] for c in JOINT_COLUMNS) + " |"
  lines = [f"Per joint, {row['condition']}:", "", head, "|---|" + "---:|" * len(JOINT_COLUMNS)]
  for name, j in joints.items():
    cells = ["-" if j[k] is None else f.format(j[k]) for k, _, f in JOINT_COLUMNS]
    lines.append(f"| {name} | " + " | ".join(cells) + " |")
  return "\n".join(lines)
