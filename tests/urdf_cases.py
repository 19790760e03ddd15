"""Synthetic URDFs for tests/test_urdf.py: a stick biped whose figures are known by hand.

A robot is described once in plain terms, every frame parallel to the world at the zero
pose: bodies with world-axis mass properties and shapes, and joints with world positions
and axes.  `write_urdf` then writes it out, optionally re-expressing every joint frame in
an arbitrary rotation (the rpy of each <origin>), flipping joint axes (with the limits
negated so the physical range stays the same) or turning the root frame.  Whatever the
writing, the robot is the same, so its figures must be too.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Shape(NamedTuple):
  """A collision shape."""
  kind: str                         # box, sphere, cylinder or mesh
  size: tuple                       # box (x, y, z); sphere (r,); cylinder (r, length)
  centre: tuple                     # from the body's frame origin, world axes
  rpy: tuple = (0.0, 0.0, 0.0)      # world orientation of the shape (cylinder axis = its z)


class Body(NamedTuple):
  """A link, described in world axes."""
  name: str
  mass: float | None                # None: no <inertial> at all
  com: tuple = (0.0, 0.0, 0.0)      # from the body's frame origin, world axes
  inertia: tuple = (0.0, 0.0, 0.0)  # principal moments about the COM, world axes
  shapes: tuple = ()


class Hinge(NamedTuple):
  """A joint, described in world terms at the zero pose."""
  name: str
  kind: str                         # revolute, continuous, fixed, ...
  parent: str
  child: str
  position: tuple                   # world, zero pose
  axis: tuple = (0.0, 1.0, 0.0)     # world, zero pose
  lower: float = -1.0
  upper: float = 1.0
  mimic: tuple | None = None        # (leader, multiplier, offset)


def rpy_matrix(rpy):
  """URDF roll-pitch-yaw, written out independently of jaxwalk.assembly.urdf."""
  r, p, y = rpy
  rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
  ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
  rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
  return rz @ ry @ rx


def matrix_rpy(m):
  """The URDF rpy of a rotation matrix (at pitch +-pi/2, roll is taken as 0)."""
  pitch = math.asin(max(-1.0, min(1.0, -m[2, 0])))
  if math.hypot(m[0, 0], m[1, 0]) < 1e-9:
    return (0.0, pitch, math.atan2(-m[0, 1], m[1, 1]))
  return (math.atan2(m[2, 1], m[2, 2]), pitch, math.atan2(m[1, 0], m[0, 0]))


def _fmt(values, xacro=False):
  """Numbers for an XML attribute; +-pi/2 as ${pi/2} when `xacro`."""
  out = []
  for v in values:
    if xacro and abs(abs(v) - math.pi / 2) < 1e-12:
      out.append("${pi/2}" if v > 0 else "${-pi/2}")
    else:
      out.append(repr(float(v)))
  return " ".join(out)


def write_urdf(path, bodies, hinges, *, rotations=None, root_rotation=None, flips=(),
               inertial_rpy=(), extra="", xacro=False, name="synthetic"):
  """Writes the robot as a URDF file at `path` and returns the path.

  rotations: joint name -> 3x3 world orientation of that joint's frame (default identity).
  root_rotation: world orientation of the root link's frame.
  flips: joints whose axis is written negated (limits negated and swapped to match).
  inertial_rpy: bodies whose inertia is written as principal moments plus an inertial
    origin rpy rather than as a full tensor in the link frame.
  extra: raw XML appended inside <robot> (unknown elements, xacro leftovers, ...).
  xacro: write +-pi/2 angles as `${pi/2}`, the way a half-expanded xacro file would.
  """
  rotations = rotations or {}
  body = {b.name: b for b in bodies}
  parent_of = {h.child: h for h in hinges}
  frame_rot, frame_pos = {}, {}
  for b in bodies:
    h = parent_of.get(b.name)
    frame_rot[b.name] = (np.eye(3) if root_rotation is None else np.asarray(root_rotation)) \
        if h is None else np.asarray(rotations.get(h.name, np.eye(3)))
    frame_pos[b.name] = np.zeros(3) if h is None else np.asarray(h.position, dtype=float)

  lines = [f'<robot name="{name}" xmlns:xacro="http://www.ros.org/wiki/xacro">']
  for b in bodies:
    q = frame_rot[b.name]
    lines.append(f'  <link name="{b.name}">')
    if b.mass is not None:
      com = q.T @ np.asarray(b.com, dtype=float)
      if b.name in inertial_rpy:
        rpy = matrix_rpy(q.T)
        ixx, iyy, izz = (float(x) for x in b.inertia)
        ixy = ixz = iyz = 0.0
      else:
        rpy = (0.0, 0.0, 0.0)
        i = q.T @ np.diag(b.inertia) @ q
        ixx, iyy, izz, ixy, ixz, iyz = (float(i[a, b]) for a, b in
                                        ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
      lines += ["    <inertial>",
                f'      <origin xyz="{_fmt(com)}" rpy="{_fmt(rpy, xacro)}"/>',
                f'      <mass value="{b.mass!r}"/>',
                f'      <inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" '
                f'iyz="{iyz!r}" izz="{izz!r}"/>',
                "    </inertial>"]
    for s in b.shapes:
      centre = q.T @ np.asarray(s.centre, dtype=float)
      rpy = matrix_rpy(q.T @ rpy_matrix(s.rpy))
      if s.kind == "box":
        geom = f'<box size="{_fmt(s.size)}"/>'
      elif s.kind == "sphere":
        geom = f'<sphere radius="{s.size[0]!r}"/>'
      elif s.kind == "cylinder":
        geom = f'<cylinder radius="{s.size[0]!r}" length="{s.size[1]!r}"/>'
      else:
        geom = '<mesh filename="package://synthetic/meshes/part.stl"/>'
      lines += ["    <collision>", f'      <origin xyz="{_fmt(centre)}" rpy="{_fmt(rpy)}"/>',
                f"      <geometry>{geom}</geometry>", "    </collision>"]
    lines.append("  </link>")
  for h in hinges:
    qp = frame_rot[h.parent]
    qj = np.asarray(rotations.get(h.name, np.eye(3)))
    xyz = qp.T @ (np.asarray(h.position, dtype=float) - frame_pos[h.parent])
    rpy = matrix_rpy(qp.T @ qj)
    sign = -1.0 if h.name in flips else 1.0
    axis = sign * (qj.T @ np.asarray(h.axis, dtype=float))
    lower, upper = (h.lower, h.upper) if sign > 0 else (-h.upper, -h.lower)
    lines += [f'  <joint name="{h.name}" type="{h.kind}">',
              f'    <parent link="{h.parent}"/>', f'    <child link="{h.child}"/>',
              f'    <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy, xacro)}"/>']
    if h.kind != "fixed":
      lines.append(f'    <axis xyz="{_fmt(axis)}"/>')
    if h.kind == "revolute":
      lines.append(f'    <limit lower="{lower!r}" upper="{upper!r}" effort="10" velocity="5"/>')
    if h.mimic is not None:
      lines.append(f'    <mimic joint="{h.mimic[0]}" multiplier="{h.mimic[1]!r}" '
                   f'offset="{h.mimic[2]!r}"/>')
    lines.append("  </joint>")
  if extra:
    lines.append(extra)
  lines.append("</robot>")
  path.write_text("\n".join(lines) + "\n")
  return path


# ----------------------------------------------------------------------------------------
# The stick biped
# ----------------------------------------------------------------------------------------
#
# pelvis (root, 10 kg, COM 0.05 up) -- waist pitch at z=0.10 -- torso (20 kg, COM 0.2 up)
#   torso -- neck pitch at 0.5 above the waist -- head (2 kg)
#   torso -- shoulder pitch at (0, +-0.2, 0.4 above the waist) -- massless link -- shoulder
#            roll -- upper arm (2 kg) -- elbow 0.25 lower -- forearm (1.5 kg) -- wrist roll
#            0.22 lower -- hand (0.5 kg)
# pelvis -- hip yaw at (0, +-0.1, -0.05) -- link without <inertial> -- hip roll -- link of
#           zero mass -- hip pitch -- thigh (4 kg) -- knee 0.4 lower -- shank (3 kg) -- ankle
#           pitch 0.4 lower -- ankle body (0.5 kg) -- ankle roll -- foot (1 kg)
#
# The foot's sole is 0.08 below the ankle, its footprint from -0.07 to +0.17 (x from the
# ankle) and 0.1 wide, whatever primitives make it up.

SIDE_SIGN = {"L": 1.0, "R": -1.0}

FOOT_SHAPES = {
    # a sole box, and a wide ankle guard too high up to touch the ground
    "box": (Shape("box", (0.24, 0.1, 0.03), (0.05, 0.0, -0.065)),
            Shape("box", (0.3, 0.2, 0.02), (0.0, 0.0, -0.01))),
    # a heel ball and two toe balls: the footprint is 0.12 wide
    "spheres": (Shape("sphere", (0.02,), (-0.05, 0.0, -0.06)),
                Shape("sphere", (0.02,), (0.15, 0.04, -0.06)),
                Shape("sphere", (0.02,), (0.15, -0.04, -0.06))),
    # a heel roller across the foot and a keel along it
    "cylinders": (Shape("cylinder", (0.03, 0.1), (-0.04, 0.0, -0.05), (math.pi / 2, 0.0, 0.0)),
                  Shape("cylinder", (0.02, 0.2), (0.07, 0.0, -0.06), (0.0, math.pi / 2, 0.0))),
    "mesh": (Shape("mesh", (), (0.0, 0.0, -0.04)),),
}


def biped(foot="box", *, frames=(), waist="pitch", root="pelvis", legs=("L", "R"),
          mimic=False, foot_com_x=0.04):
  """The stick biped's bodies and joints.

  foot: a key of FOOT_SHAPES.
  frames: massless frame links fixed to each foot: 'sole' 0.08 below the ankle, 'bumper'
    0.05 below and 0.1 in front of it (not under the ankle), 'heel_toe' on the sole at -0.06
    and +0.16 from the ankle.
  waist: 'pitch' (a waist pitch joint) or 'yaw' (a waist yaw joint, so no torso pitch).
  root: 'pelvis' (the legs hang off the root) or 'torso' (the root is the torso and the
    pelvis hangs off it by the waist joint, with the legs below).
  legs: which legs to build.
  mimic: add a finger on each hand whose joint (about y) mimics the wrist with multiplier 2
    and offset 0.5, and a second knee joint (about y, massless link between) that mimics the
    knee, as in a parallel-linkage knee.
  foot_com_x: the foot body's COM ahead of the ankle.
  """
  bodies = [Body("pelvis", 10.0, (0.0, 0.0, 0.05), (0.1, 0.12, 0.08)),
            Body("torso", 20.0, (0.0, 0.0, 0.2), (0.5, 0.4, 0.3)),
            Body("head", 2.0, (0.0, 0.0, 0.08), (0.01, 0.012, 0.008))]
  waist_axis = (0.0, 1.0, 0.0) if waist == "pitch" else (0.0, 0.0, 1.0)
  if root == "pelvis":
    hinges = [Hinge("waist", "revolute", "pelvis", "torso", (0.0, 0.0, 0.1), waist_axis,
                    -0.3, 0.6)]
  else:
    # The same robot, but the torso is the root: the waist joint's child is the pelvis, and
    # its frame stays at the waist, so the pelvis body's origin is the waist point.
    bodies[0] = Body("pelvis", 10.0, (0.0, 0.0, -0.05), (0.1, 0.12, 0.08))
    hinges = [Hinge("waist", "revolute", "torso", "pelvis", (0.0, 0.0, 0.1), waist_axis,
                    -0.3, 0.6)]
    bodies = [bodies[1], bodies[0], bodies[2]]
  hinges.append(Hinge("neck", "revolute", "torso", "head", (0.0, 0.0, 0.6), (0.0, 1.0, 0.0),
                      -0.5, 0.5))
  for s in ("L", "R"):
    y = SIDE_SIGN[s]
    bodies += [Body(f"shoulder_link_{s}", None),
               Body(f"upper_arm_{s}", 2.0, (0.0, 0.0, -0.12), (0.02, 0.021, 0.002)),
               Body(f"forearm_{s}", 1.5, (0.0, 0.0, -0.1), (0.01, 0.011, 0.001)),
               Body(f"hand_{s}", 0.5, (0.0, 0.0, -0.05), (0.001, 0.0012, 0.0005))]
    hinges += [Hinge(f"shoulder_pitch_{s}", "revolute", "torso", f"shoulder_link_{s}",
                     (0.0, 0.2 * y, 0.5), (0.0, 1.0, 0.0), -3.0, 1.0),
               Hinge(f"shoulder_roll_{s}", "revolute", f"shoulder_link_{s}", f"upper_arm_{s}",
                     (0.0, 0.2 * y, 0.5), (1.0, 0.0, 0.0), -1.0, 1.0),
               Hinge(f"elbow_{s}", "revolute", f"upper_arm_{s}", f"forearm_{s}",
                     (0.0, 0.2 * y, 0.25), (0.0, 1.0, 0.0), -2.0, 0.0),
               Hinge(f"wrist_{s}", "revolute", f"forearm_{s}", f"hand_{s}",
                     (0.0, 0.2 * y, 0.03), (1.0, 0.0, 0.0), -1.0, 1.0)]
    if mimic:
      bodies.append(Body(f"finger_{s}", 0.2, (0.0, 0.0, -0.03), (1e-5, 1e-5, 1e-5)))
      hinges.append(Hinge(f"finger_{s}", "revolute", f"hand_{s}", f"finger_{s}",
                          (0.0, 0.2 * y, -0.04), (0.0, 1.0, 0.0), -2.0, 2.0,
                          mimic=(f"wrist_{s}", 2.0, 0.5)))
  for s in legs:
    y = SIDE_SIGN[s]
    hip = (0.0, 0.1 * y, -0.05)
    knee = (0.0, 0.1 * y, -0.45)
    ankle = (0.0, 0.1 * y, -0.85)
    bodies += [Body(f"hip_yaw_link_{s}", None),
               Body(f"hip_roll_link_{s}", 0.0),
               Body(f"thigh_{s}", 4.0, (0.0, 0.0, -0.2), (0.05, 0.06, 0.01)),
               Body(f"shank_{s}", 3.0, (0.01, 0.0, -0.18), (0.04, 0.045, 0.005)),
               Body(f"ankle_{s}", 0.5, (0.0, 0.0, 0.0), (1e-4, 1e-4, 1e-4)),
               Body(f"foot_{s}", 1.0, (foot_com_x, 0.0, -0.04), (0.002, 0.005, 0.006),
                    FOOT_SHAPES[foot])]
    hinges += [Hinge(f"hip_yaw_{s}", "revolute", "pelvis", f"hip_yaw_link_{s}", hip,
                     (0.0, 0.0, 1.0), -0.5, 0.5),
               Hinge(f"hip_roll_{s}", "revolute", f"hip_yaw_link_{s}", f"hip_roll_link_{s}",
                     hip, (1.0, 0.0, 0.0), -0.5, 0.5),
               Hinge(f"hip_pitch_{s}", "revolute", f"hip_roll_link_{s}", f"thigh_{s}", hip,
                     (0.0, 1.0, 0.0), -2.0, 0.5),
               Hinge(f"knee_{s}", "revolute", f"thigh_{s}",
                     f"knee_link_{s}" if mimic else f"shank_{s}", knee, (0.0, 1.0, 0.0), 0.0, 2.2),
               Hinge(f"ankle_pitch_{s}", "revolute", f"shank_{s}", f"ankle_{s}", ankle,
                     (0.0, 1.0, 0.0), -0.8, 0.6),
               Hinge(f"ankle_roll_{s}", "revolute", f"ankle_{s}", f"foot_{s}", ankle,
                     (1.0, 0.0, 0.0), -0.4, 0.4)]
    if mimic:
      bodies.append(Body(f"knee_link_{s}", None))
      hinges.append(Hinge(f"knee2_{s}", "revolute", f"knee_link_{s}", f"shank_{s}", knee,
                          (0.0, 1.0, 0.0), 0.0, 2.2, mimic=(f"knee_{s}", 1.0, 0.0)))
    places = {"sole": [("sole", (0.0, 0.1 * y, -0.93))],
              "bumper": [("bumper", (0.1, 0.1 * y, -0.9))],
              "heel_toe": [("heel", (-0.06, 0.1 * y, -0.93)), ("toe", (0.16, 0.1 * y, -0.93))]}
    for kind in frames:
      for name, where in places[kind]:
        bodies.append(Body(f"{name}_{s}", None))
        hinges.append(Hinge(f"{name}_{s}", "fixed", f"foot_{s}", f"{name}_{s}", where))
  if root == "torso":
    # Positions above are relative to the pelvis frame; the torso frame (the waist point)
    # is now the world origin.
    shift = np.array([0.0, 0.0, 0.1])
    hinges = [h._replace(position=tuple(np.asarray(h.position) - shift)) for h in hinges]
  return bodies, hinges


def renamed(bodies, hinges, names):
  """The same robot with links and joints renamed by the dict `names` (others kept)."""
  n = lambda x: names.get(x, x)  # noqa: E731
  bodies = [b._replace(name=n(b.name)) for b in bodies]
  hinges = [h._replace(name=n(h.name), parent=n(h.parent), child=n(h.child),
                       mimic=None if h.mimic is None else (n(h.mimic[0]),) + h.mimic[1:])
            for h in hinges]
  return bodies, hinges


def random_rotations(names, seed=0):
  """A random frame orientation per joint, away from rpy's gimbal lock."""
  rng = np.random.default_rng(seed)
  out = {}
  for name in names:
    r, y = rng.uniform(-math.pi, math.pi, 2)
    p = rng.uniform(-1.2, 1.2)
    out[name] = rpy_matrix((r, p, y))
  return out


def scaled(bodies, hinges, s):
  """The same robot with every length times s (masses kept, inertias times s^2)."""
  mul = lambda v: tuple(s * x for x in v)  # noqa: E731
  bodies = [b._replace(com=mul(b.com), inertia=mul(mul(b.inertia)),
                       shapes=tuple(sh._replace(size=mul(sh.size), centre=mul(sh.centre))
                                    for sh in b.shapes)) for b in bodies]
  return bodies, [h._replace(position=mul(h.position)) for h in hinges]
