"""Muscle paths over the joints: MTU lengths, lever arms and joint torques (docs/model.md §4).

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

The tables hold one entry per (muscle, joint) pair that exists -- 30 pairs for 22 muscles
over 10 joints -- so every sine and cosine computed is one that is used.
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
  """Per (muscle, joint) pair k, and the static maps between pairs, muscles and joints."""
  muscle: np.ndarray       # (K,) muscle index of each pair
  joint: np.ndarray        # (K,) joint index of each pair
  sign: jax.Array          # (K,) s
  r0: jax.Array            # (K,) [m]
  phi_max: jax.Array       # (K,) [rad]; unused where cosine is False
  phi_ref: jax.Array       # (K,) [rad]
  rho: jax.Array           # (K,)
  cosine: np.ndarray       # (K,) bool: lever arm varies with the angle
  muscle_pairs: np.ndarray  # (M, 2) the pairs of each muscle, -1 padding (<= 2 joints each)
  joint_pairs: np.ndarray   # (J, W) the pairs acting on each joint, -1 padding
  angle_offset: jax.Array  # (J,) phi = angle_offset + angle_sign * q
  angle_sign: jax.Array    # (J,)

  def pair(self, muscle: int, joint: int) -> int:
    """Index of the pair (muscle, joint); KeyError if the muscle does not span the joint."""
    for k in range(len(self.muscle)):
      if self.muscle[k] == muscle and self.joint[k] == joint:
        return k
    raise KeyError((muscle, joint))


def _padded(groups, width=None):
  width = width or max(len(g) for g in groups)
  return np.array([list(g) + [-1] * (width - len(g)) for g in groups], np.int32)


def build(specs: dict, muscles=MUSCLES, joints=MUSCLE_JOINTS) -> Geometry:
  """Pair tables for `muscles` over `joints` from scaled MuscleSpecs keyed by kind ('SOL', ...)."""
  rows = []
  for i, name in enumerate(muscles):
    kind, side = name.rsplit("_", 1)
    for joint, s, r, pmax, pref, rh in specs[kind].joints:
      j = joints.index(f"{joint}_{side}")
      rows.append((i, j, s, r, 0.0 if pmax is None else pmax, pref, rh, pmax is not None))
  cols = list(zip(*rows))
  muscle, joint = np.array(cols[0], np.int32), np.array(cols[1], np.int32)
  f = lambda a: jnp.asarray(np.array(a, np.float64), jnp.float32)
  muscle_pairs = _padded([[k for k in range(len(rows)) if muscle[k] == i] for i in range(len(muscles))], 2)
  joint_pairs = _padded([[k for k in range(len(rows)) if joint[k] == j] for j in range(len(joints))])
  offset = np.array([_ANGLE_MAP[j.rsplit("_", 1)[0]][0] for j in joints])
  asign = np.array([_ANGLE_MAP[j.rsplit("_", 1)[0]][1] for j in joints])
  return Geometry(muscle=muscle, joint=joint, sign=f(cols[2]), r0=f(cols[3]), phi_max=f(cols[4]),
                  phi_ref=f(cols[5]), rho=f(cols[6]), cosine=np.array(cols[7], bool),
                  muscle_pairs=muscle_pairs, joint_pairs=joint_pairs,
                  angle_offset=f(offset), angle_sign=f(asign))


def muscle_angles(g: Geometry, q):
  """Muscle-convention angles phi (J,) from MuJoCo joint angles q (J,)."""
  return g.angle_offset + g.angle_sign * q


def _gather_sum(values, groups):
  """sum over each row of `groups` (static indices, -1 = none) of values[index]."""
  valid = groups >= 0
  picked = values[np.where(valid, groups, 0)]
  return jnp.sum(jnp.where(valid, picked, 0.0), axis=-1)


def pair_lever_arms(g: Geometry, phi):
  """(K,) lever arm r(phi) of every pair."""
  phi_k = phi[g.joint]
  return jnp.where(g.cosine, g.r0 * jnp.cos(phi_k - g.phi_max), g.r0)


def mtu_lengths(g: Geometry, phi, l_opt, l_slack):
  """(M,) MTU lengths l_opt + l_slack + sum_j dl_j."""
  phi_k = phi[g.joint]
  dl_cos = jnp.sin(phi_k - g.phi_max) - jnp.sin(g.phi_ref - g.phi_max)
  dl_lin = phi_k - g.phi_ref
  dl = -g.sign * g.rho * g.r0 * jnp.where(g.cosine, dl_cos, dl_lin)
  return l_opt + l_slack + _gather_sum(dl, g.muscle_pairs)


def joint_torques(g: Geometry, lever, force):
  """Torques on the MuJoCo joints (J,) from pair lever arms (K,) and muscle forces (M,).

  tau_phi = sum_i s r F_i is the torque in the muscle convention; the joint torque is
  tau_q = tau_phi * dphi/dq = angle_sign * tau_phi, by virtual work.
  """
  tau_phi = _gather_sum(g.sign * lever * force[g.muscle], g.joint_pairs)
  return g.angle_sign * tau_phi
