"""Muscle paths over the joints: MTU lengths, lever arms and joint torques (MODEL.md §4).

Leg muscles use Geyer & Herr's internal joint angles (radians):
ankle phi_a = pi/2 + dorsiflexion, knee phi_k = pi - flexion, hip phi_h = pi - flexion.
In MuJoCo's signs (rotation about +y, see robots/*/robot.toml) these are
phi_a = pi/2 - q_ankle, phi_k = pi - q_knee, phi_h = pi + q_hip.  Arm muscles (§7) use
the MuJoCo joint angle itself.

For muscle i over joint j with sign s (+1 if the muscle's force increases phi_j):
  lever arm   r = r0 cos(phi - phi_max)            (ankle, knee; r0 for the hip and arms)
  length      dl = -s rho r0 [sin(phi - phi_max) - sin(phi_ref - phi_max)]  (ankle, knee)
              dl = -s rho r0 (phi - phi_ref)                               (hip, arms)
  l_mtu = l_opt + l_slack + sum_j dl,   tau_j = sum_i s r F_i.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

LEG_MUSCLES = ("SOL", "TA", "GAS", "VAS", "HAM", "GLU", "HFL")
ARM_MUSCLES = ("SET", "SFL", "EFL", "EET")
SIDES = ("L", "R")
# Joint order of every geometry array: leg joints of both sides, then arm joints.
MUSCLE_JOINTS = ("hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R",
                 "shoulder_L", "elbow_L", "shoulder_R", "elbow_R")
# Muscle order: 7 leg muscles of L, 7 of R, 4 arm muscles of L, 4 of R.
MUSCLES = tuple(f"{m}_{s}" for s in SIDES for m in LEG_MUSCLES) + \
    tuple(f"{m}_{s}" for s in SIDES for m in ARM_MUSCLES)

# phi = offset + sign * q for each joint kind (see module docstring).
_ANGLE_MAP = {"hip": (math.pi, 1.0), "knee": (math.pi, -1.0), "ankle": (math.pi / 2, -1.0),
              "shoulder": (0.0, 1.0), "elbow": (0.0, 1.0)}


class Geometry(NamedTuple):
  """Dense (muscle, joint) tables; zero sign where a muscle does not span a joint."""
  sign: jax.Array       # (M, J) s
  r0: jax.Array         # (M, J) [m]
  phi_max: jax.Array    # (M, J) [rad]; unused where cosine is False
  phi_ref: jax.Array    # (M, J) [rad]
  rho: jax.Array        # (M, J)
  cosine: jax.Array     # (M, J) bool: lever arm varies with the angle
  angle_offset: jax.Array  # (J,) phi = angle_offset + angle_sign * q
  angle_sign: jax.Array    # (J,)


def build(specs: dict) -> Geometry:
  """Tables for MUSCLES from scaled MuscleSpecs keyed by muscle kind ('SOL', ...)."""
  M, J = len(MUSCLES), len(MUSCLE_JOINTS)
  sign, r0, phi_max, phi_ref, rho = (np.zeros((M, J)) for _ in range(5))
  cosine = np.zeros((M, J), bool)
  for i, name in enumerate(MUSCLES):
    kind, side = name.rsplit("_", 1)
    for joint, s, r, pmax, pref, rh in specs[kind].joints:
      j = MUSCLE_JOINTS.index(f"{joint}_{side}")
      sign[i, j], r0[i, j], phi_ref[i, j], rho[i, j] = s, r, pref, rh
      if pmax is not None:
        cosine[i, j], phi_max[i, j] = True, pmax
  offset = np.array([_ANGLE_MAP[j.rsplit("_", 1)[0]][0] for j in MUSCLE_JOINTS])
  asign = np.array([_ANGLE_MAP[j.rsplit("_", 1)[0]][1] for j in MUSCLE_JOINTS])
  f = lambda a: jnp.asarray(a, jnp.float32)
  return Geometry(f(sign), f(r0), f(phi_max), f(phi_ref), f(rho), jnp.asarray(cosine),
                  f(offset), f(asign))


def muscle_angles(g: Geometry, q):
  """Muscle-convention angles phi (J,) from MuJoCo joint angles q (J,)."""
  return g.angle_offset + g.angle_sign * q


def lever_arms(g: Geometry, phi):
  """(M, J) lever arms r(phi)."""
  return jnp.where(g.cosine, g.r0 * jnp.cos(phi[None, :] - g.phi_max), g.r0)


def mtu_lengths(g: Geometry, phi, l_opt, l_slack):
  """(M,) MTU lengths l_opt + l_slack + sum_j dl_j."""
  dl_cos = jnp.sin(phi[None, :] - g.phi_max) - jnp.sin(g.phi_ref - g.phi_max)
  dl_lin = phi[None, :] - g.phi_ref
  dl = -g.sign * g.rho * g.r0 * jnp.where(g.cosine, dl_cos, dl_lin)
  return l_opt + l_slack + jnp.sum(dl, axis=1)


def joint_torques(g: Geometry, phi, force):
  """Torques on the MuJoCo joints (J,) from muscle forces (M,).

  tau_phi = sum_i s r F_i is the torque in the muscle convention; the joint torque is
  tau_q = tau_phi * dphi/dq = angle_sign * tau_phi, by virtual work.
  """
  tau_phi = jnp.sum(g.sign * lever_arms(g, phi) * force[:, None], axis=0)
  return g.angle_sign * tau_phi
