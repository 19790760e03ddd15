"""Dynamic scaling of the human model to a robot (docs/model.md section 2, thesis 4.3.1).

With l = L_R/L_H and m = M_R/M_H, keeping gravity fixed gives time sqrt(l), force m,
torque l*m, speed sqrt(l) and normalized rate 1/sqrt(l) (thesis eqs. 4.1-4.5).
"""

from __future__ import annotations

import dataclasses
import math

from jaxwalk.assembly.config import HumanModel, MuscleSpec


@dataclasses.dataclass(frozen=True)
class Ratios:
  """Robot-over-human ratios of thesis Table 4.2."""
  length: float   # L_R/L_H
  mass: float     # M_R/M_H
  time: float     # T_R/T_H = sqrt(l)
  force: float    # F_R/F_H = m
  torque: float   # tau_R/tau_H = l m
  speed: float    # V_R/V_H = sqrt(l)
  rate: float     # v_R/v_H = 1/sqrt(l)


def ratios(leg_length: float, mass: float, human: HumanModel) -> Ratios:
  l = leg_length / human.leg_length
  m = mass / human.mass
  return Ratios(length=l, mass=m, time=math.sqrt(l), force=m, torque=l * m,
                speed=math.sqrt(l), rate=1.0 / math.sqrt(l))


def scale_muscle(spec: MuscleSpec, r: Ratios) -> MuscleSpec:
  """model.md §2: F_max *= m; l_opt, l_slack, r_0 *= l; v_max [l_opt/s] *= 1/sqrt(l); mass *= m.

  Angles, rho and lambda are unchanged.
  """
  joints = tuple((j, s, r0 * r.length, phi_max, phi_ref, rho)
                 for (j, s, r0, phi_max, phi_ref, rho) in spec.joints)
  return dataclasses.replace(
      spec, F_max=spec.F_max * r.force, v_max=spec.v_max * r.rate,
      l_opt=spec.l_opt * r.length, l_slack=spec.l_slack * r.length,
      mass=spec.mass * r.mass, joints=joints)


def factor(kind: str, r: Ratios) -> float:
  """The robot-over-human factor of a controller constant of this kind (controller.toml)."""
  sqrt_l = math.sqrt(r.length)
  return {
      "dimensionless": 1.0, "angle": 1.0, "time": r.time, "frequency": 1.0 / r.time,
      "speed": r.speed, "torque": r.torque, "rot_stiffness": r.torque,
      "rot_damping": r.torque * sqrt_l, "torque_per_length": r.mass,
      "torque_per_speed": r.mass * sqrt_l, "inertia": r.mass * r.length ** 2, "length": r.length,
  }[kind]


def controller_gains(table: dict, r: Ratios, overrides: dict | None = None) -> dict:
  """{"section.name": robot value}: each human-scale entry times its kind's factor, except
  where the robot's robot.toml overrides it (the override is already at robot scale)."""
  overrides = overrides or {}
  unknown = sorted(set(overrides) - set(table))
  if unknown:
    raise ValueError(f"unknown controller constants overridden: {', '.join(unknown)} "
                     f"(known: {', '.join(sorted(table))})")
  return {k: overrides.get(k, v * factor(kind, r)) for k, (v, kind) in table.items()}
