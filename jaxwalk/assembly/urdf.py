"""Reading a URDF into the sagittal segment figures of a robot (the thesis's Appendix A).

The walking model (docs/model.md section 1) keeps hip, knee and ankle pitch per leg, a trunk pitch
and shoulder/elbow pitch per arm, and locks every other joint.  This module turns a robot's
URDF into the figures such a model needs, in exactly the schema of
`../shared/robot-data/<robot>.json` (its README section 2 defines every convention used here):

    parse -> tree -> nominal-pose forward kinematics -> legs, torso, arms -> lumped segments
    -> figures

The joints are found from the kinematic tree and the joint axes, never from names (some
robots number their joints):

- a leg is the chain from the trunk to a foot, a foot being one of the two lowest parts of the
  robot, one on each side of the root frame's x-z plane (of the links about as low, the one
  with the most pitch joints above it: the last body of the chain); of its revolute joints
  about y (at the nominal pose) that the other leg does not share, in whatever order with
  roll and yaw joints, the first is the hip, the last one still below the previous rather
  than ahead of it is the ankle (any after it are toes, locked in the foot), and the knee is
  the one between nearest the middle of the leg's height (others between are locked, with a
  warning: the URDF does not say they are passive or coupled);
- an arm is a subtree that hangs off the trunk on one side and holds at least two revolute
  joints; its elbow is the first joint about y some way down the arm, its shoulder the joint
  before the elbow best aligned with y that does not merely spin the upper arm about itself;
- the torso pitch is a joint about y on the path from the hips to the shoulders.

Where a URDF is silent, these choices are made (each comes with a warning):

- pose: the zero pose unless the caller gives joint values; `nominal_pose='arms_down'` turns
  each arm's first joints by 0 or +-pi/2 until it hangs (arms_down_pose); mimic joints follow
  their leader (multiplier x leader + offset) and are locked;
- world frame: the root link's frame, or the first link with mass below a massless dummy
  root (`world`, `base_link`); turned 180 degrees about z when the knees flex forward about
  its y (or, with symmetric knee ranges, when the feet point backward);
- sole: a massless, shapeless frame fixed in the foot about under the ankle (NAO's l_sole),
  else the lowest collision primitive of the foot, else the human ankle height (0.079 x the
  hip-to-ankle length);
- footprint: the collision primitives and fixed frames within a quarter ankle height of the
  sole, else human proportions (length 0.31 x hip-to-ankle, a quarter of it behind the
  ankle, width 0.36 x length); meshes are never read;
- a joint whose child link is missing is dropped; gazebo, transmission and unknown elements
  are ignored; leftover `${arithmetic}` with numbers and pi is evaluated, other xacro is an
  error where a number is needed;
- Atlas-like arms without a shoulder joint about y start the upper arm at the joint before
  the elbow best aligned with y that does not spin the upper arm about itself; its range is
  then null, as its sign.

Only the standard library and numpy are used, so the CLI can read a URDF without JAX.
"""

from __future__ import annotations

import ast
import hashlib
import itertools
import math
import operator
import pathlib
import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from jaxwalk.assembly.config import ConfigError

# A joint axis counts as "about y" when |axis . y| reaches this at the nominal pose.  Legs and
# torso are built with exact pitch axes on every robot we know; arms less so (WALK-MAN's
# elbow axis is 20 degrees off y), hence a lower bar for them.
PITCH_ALIGNMENT = 0.95
ARM_PITCH_ALIGNMENT = 0.9
# Below this alignment a joint range is not re-expressed about +y (robot-data writes null).
RANGE_ALIGNMENT = 0.5
# An axis this aligned with the upper arm only spins it about itself: not a shoulder.
ALONG_LIMB = 0.5
# The elbow lies at least this fraction of the arm's reach away from the arm's first joint,
# which keeps the 2-3 joints of a shoulder complex out of the elbow search.
ELBOW_MIN_REACH = 0.2
# A foot's lowest point must lie within this fraction of the robot's height above the lowest
# point of all: a hand hanging at mid-thigh is not a foot.
FOOT_LOW_FRACTION = 0.1
# Links of one side whose lowest points lie within this fraction of the robot's height of
# the side's lowest point are all candidates for the foot (a roll and a pitch link at the
# ankle share a height when neither has a collision primitive).
FOOT_TIE = 0.01
# Collision primitives and frames within this fraction of the ankle height above the sole
# make up the contact footprint (robot-data used 0.019 m for Atlas, 0.023 m for COMAN).
SOLE_BAND = 0.25
# Fallbacks for a foot without usable geometry, from human proportions (Winter, Biomechanics
# and Motor Control of Human Movement, Table 4.1: ankle height 0.039 H, foot length 0.152 H,
# foot breadth 0.055 H, hip height 0.530 H).
ANKLE_HEIGHT_PER_SHANK_THIGH = 0.039 / (0.530 - 0.039)
FOOT_LENGTH_PER_SHANK_THIGH = 0.152 / (0.530 - 0.039)
FOOT_WIDTH_PER_LENGTH = 0.055 / 0.152
HEEL_PER_FOOT_LENGTH = 0.25       # the ankle sits about a quarter of the foot from the heel
# An arm whose shoulder-to-hand line is further than this from vertical does not hang down.
ARM_HANG_TOLERANCE = math.radians(30.0)
# The arms-down search tries these angles on the first few joints of each arm.
ARMS_DOWN_ANGLES = (0.0, math.pi / 2, -math.pi / 2)
ARMS_DOWN_JOINTS = 4

SIDES = ("L", "R")
_SIDE_SIGN = {"L": 1.0, "R": -1.0}
_MOVABLE = ("revolute", "continuous", "prismatic")
_REVOLUTE = ("revolute", "continuous")
_JOINT_TYPES = _MOVABLE + ("fixed", "floating", "planar")
_IGNORED_ELEMENTS = ("gazebo", "transmission")   # simulator and actuator data

CONVENTIONS = {
    "units": "SI: m, kg, kg*m^2, rad",
    "world_frame": "the URDF root link frame at the configuration used: x forward, y left, z "
                   "up; all positions are in metres in axes parallel to this frame",
    "segment_frame": "origin at the segment's proximal joint (thigh: hip pitch joint; shank: "
                     "knee; foot: ankle pitch; trunk/pelvis: midpoint of the two hip pitch "
                     "joints; upper body: torso pitch joint; upper arm: shoulder joint; "
                     "forearm: elbow); axes parallel to the world frame",
    "com_m": "segment COM in the segment frame",
    "com_world_m": "segment COM in the world (root link) frame",
    "Iyy_com_kgm2": "moment of inertia about the axis through the segment COM parallel to "
                    "world y (the pitch axis)",
    "inertia_com_kgm2": "full 3x3 inertia tensor about the segment COM, world-parallel axes",
    "lumping": "every link is assigned to the segment of the nearest kept (cut) joint among "
               "its ancestors; all other joints are locked at the pose stated; masses summed, "
               "COM mass-weighted, inertias rotated to world axes and shifted with the "
               "parallel-axis theorem",
    "joint_angle_convention": "range_about_world_plus_y_rad is the source range re-expressed "
                              "as a right-handed rotation about world +y of the distal segment"
                              ": hip flexion < 0, knee flexion > 0, ankle dorsiflexion < 0, "
                              "torso forward lean > 0, shoulder flexion < 0, elbow flexion < 0"
                              "; null when the source axis is not close to y",
    "sides": "L = left (+y), R = right (-y)",
}


class UrdfError(ConfigError):
  """A URDF file that cannot be turned into walking-model figures (one line says why)."""


# ----------------------------------------------------------------------------------------
# Rigid-body helpers
# ----------------------------------------------------------------------------------------

def rpy_matrix(rpy) -> np.ndarray:
  """URDF's roll-pitch-yaw: fixed-axis rotations about x, then y, then z (R = Rz Ry Rx)."""
  r, p, y = rpy
  cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), \
      math.sin(y)
  return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                   [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                   [-sp, cp * sr, cp * cr]])


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
  """Rotation by `angle` about the unit vector `axis` (Rodrigues)."""
  x, y, z = axis
  c, s = math.cos(angle), math.sin(angle)
  k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
  return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def homogeneous(rotation, translation) -> np.ndarray:
  """The 4x4 transform of a rotation and a translation."""
  t = np.eye(4)
  t[:3, :3] = rotation
  t[:3, 3] = translation
  return t


def parallel_axis(mass: float, offset) -> np.ndarray:
  """What a point mass at `offset` from a reference point adds to the inertia about it."""
  d = np.asarray(offset, dtype=float)
  return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


# ----------------------------------------------------------------------------------------
# 1. Parse
# ----------------------------------------------------------------------------------------

class Inertial(NamedTuple):
  """A link's mass properties in its own frame."""
  mass: float            # kg
  com: np.ndarray        # (3,) m, link frame
  inertia: np.ndarray    # (3, 3) kg m^2 about the COM, link-frame axes


class Geometry(NamedTuple):
  """One <collision> or <visual> shape."""
  kind: str              # box, sphere, cylinder, capsule or mesh
  size: tuple            # box (x, y, z); sphere (r,); cylinder, capsule (r, length); mesh ()
  pose: np.ndarray       # (4, 4) in the link frame


class Link(NamedTuple):
  """A <link>: its mass properties and shapes."""
  name: str
  inertial: Inertial | None   # None: no <inertial>, a massless frame
  collisions: tuple           # of Geometry
  visuals: tuple              # of Geometry


class Mimic(NamedTuple):
  """A <mimic>: this joint = multiplier x leader + offset."""
  joint: str
  multiplier: float
  offset: float


class Joint(NamedTuple):
  """A <joint> between two links."""
  name: str
  kind: str                   # revolute, continuous, prismatic, fixed, floating, planar
  parent: str
  child: str
  origin: np.ndarray          # (4, 4) joint frame in the parent link frame
  axis: np.ndarray            # (3,) unit vector in the joint frame
  lower: float | None         # rad (m); None for continuous joints and where not given
  upper: float | None
  mimic: Mimic | None


class Urdf(NamedTuple):
  """A parsed, checked kinematic tree."""
  name: str
  path: pathlib.Path
  links: dict                 # name -> Link
  joints: dict                # name -> Joint, only those whose links both exist
  root: str                   # the link whose frame is the world frame
  children: dict              # link name -> tuple of child joint names, file order
  parent: dict                # link name -> parent joint name (absent for the root)


def _tag(element) -> str:
  """An element's tag without its XML namespace."""
  return element.tag.rsplit("}", 1)[-1] if isinstance(element.tag, str) else ""


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
        ast.UAdd: operator.pos}


def _eval_arithmetic(text: str) -> float:
  """Evaluates the arithmetic of a leftover `${...}` expression: numbers, + - * / ** and pi."""
  def ev(node):
    if isinstance(node, ast.Expression):
      return ev(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
      return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
      return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
      return _OPS[type(node.op)](ev(node.left), ev(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
      return _OPS[type(node.op)](ev(node.operand))
    raise ValueError(text)
  return ev(ast.parse(text.strip(), mode="eval"))


class _Parser:
  """Reads numbers out of the XML, naming the file and element in every error."""

  def __init__(self, path: pathlib.Path, warnings: list):
    self.path = path
    self.warnings = warnings

  def fail(self, where: str, what: str):
    """Raises the one-line UrdfError for element `where`."""
    raise UrdfError(f"{self.path}: {where}: {what}")

  def numbers(self, text: str | None, n: int, where: str, default=None) -> tuple:
    """`n` numbers from an attribute; leftover `${arithmetic}` is evaluated with a warning."""
    if text is None:
      if default is None:
        self.fail(where, "missing")
      return default
    words = text.split()
    if "${" in text or "$(" in text:
      words = self._expand(text, where).split()
    try:
      values = tuple(float(w) for w in words)
    except ValueError:
      self.fail(where, f"{text!r} is not {n} number{'s' if n > 1 else ''}")
    if len(values) != n or not all(math.isfinite(v) for v in values):
      self.fail(where, f"{text!r} is not {n} finite number{'s' if n > 1 else ''}")
    return values

  def number(self, text, where, default=None) -> float:
    """One number from an attribute (see numbers)."""
    return self.numbers(text, 1, where, None if default is None else (default,))[0]

  def _expand(self, text: str, where: str) -> str:
    """Replaces each `${...}` by its value; anything but plain arithmetic needs xacro."""
    out, rest = [], text
    while "${" in rest:
      head, _, tail = rest.partition("${")
      expr, closed, rest = tail.partition("}")
      try:
        if not closed:
          raise ValueError(expr)
        out.append(head + repr(_eval_arithmetic(expr)))
      except (ValueError, SyntaxError, ZeroDivisionError, OverflowError):
        self.fail(where, f"unexpanded xacro expression {text!r} (run xacro on the file first)")
    if "$(" in rest:
      self.fail(where, f"unexpanded xacro substitution {text!r} (run xacro on the file first)")
    self.warnings.append(f"{where}: evaluated leftover xacro expression {text!r}")
    return "".join(out) + rest

  def pose(self, element, where: str) -> np.ndarray:
    """The transform of an <origin> child (identity when absent)."""
    origin = element.find("origin") if element is not None else None
    if origin is None:
      return np.eye(4)
    xyz = self.numbers(origin.get("xyz"), 3, f"{where} origin xyz", (0.0, 0.0, 0.0))
    rpy = self.numbers(origin.get("rpy"), 3, f"{where} origin rpy", (0.0, 0.0, 0.0))
    return homogeneous(rpy_matrix(rpy), xyz)

  def inertial(self, element, where: str) -> Inertial | None:
    """An <inertial>, its tensor turned into link axes; refuses negative mass or inertia."""
    if element is None:
      return None
    mass_el = element.find("mass")
    mass = self.number(None if mass_el is None else mass_el.get("value"), f"{where} mass", 0.0)
    if mass < 0.0:
      self.fail(where, f"negative mass {mass:g} kg")
    pose = self.pose(element, f"{where} inertial")
    i = element.find("inertia")
    get = (lambda k: None) if i is None else i.get
    ixx, ixy, ixz, iyy, iyz, izz = (self.number(get(k), f"{where} inertia {k}", 0.0)
                                    for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    principal = np.linalg.eigvalsh(local)
    scale = max(1e-12, float(np.abs(principal).max()))
    if principal[0] < -1e-9 * scale:
      self.fail(where, f"inertia is not positive semi-definite (principal moments "
                f"{', '.join(f'{p:.3g}' for p in principal)} kg m^2)")
    if principal[0] + principal[1] < principal[2] - 1e-6 * scale:
      self.warnings.append(f"{where}: inertia breaks the triangle inequality (principal "
                           f"moments {', '.join(f'{p:.3g}' for p in principal)} kg m^2)")
    rot = pose[:3, :3]
    return Inertial(mass, pose[:3, 3].copy(), rot @ local @ rot.T)

  def geometries(self, link_el, tag: str, where: str) -> tuple:
    """The shapes of a link's <collision> (or <visual>) elements; meshes keep no size."""
    out = []
    for g in link_el.findall(tag):
      shape = g.find("geometry")
      kids = [] if shape is None else [k for k in shape if _tag(k)]
      if not kids:
        continue
      kind, el = _tag(kids[0]), kids[0]
      here = f"{where} {tag} {kind}"
      if kind == "box":
        size = self.numbers(el.get("size"), 3, f"{here} size")
      elif kind == "sphere":
        size = (self.number(el.get("radius"), f"{here} radius"),)
      elif kind in ("cylinder", "capsule"):
        size = (self.number(el.get("radius"), f"{here} radius"),
                self.number(el.get("length"), f"{here} length"))
      else:
        kind, size = "mesh", ()
      out.append(Geometry(kind, tuple(abs(s) for s in size), self.pose(g, here)))
    return tuple(out)

  def link(self, el) -> Link:
    """A <link> element."""
    name = el.get("name")
    where = f"link {name!r}"
    return Link(name, self.inertial(el.find("inertial"), where),
                self.geometries(el, "collision", where), self.geometries(el, "visual", where))

  def joint(self, el) -> Joint:
    """A <joint> element; the axis defaults to x and is normalized, as URDF says."""
    name = el.get("name")
    where = f"joint {name!r}"
    kind = el.get("type")
    if kind not in _JOINT_TYPES:
      self.fail(where, f"unknown type {kind!r} (URDF has {', '.join(_JOINT_TYPES)})")
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
      self.fail(where, "needs <parent link=...> and <child link=...>")
    axis_el = el.find("axis")
    axis = np.array(self.numbers(None if axis_el is None else axis_el.get("xyz"), 3,
                                 f"{where} axis", (1.0, 0.0, 0.0)))
    norm = float(np.linalg.norm(axis))
    if kind in _MOVABLE:
      if norm < 1e-9:
        self.fail(where, "axis is the zero vector")
      axis = axis / norm
    lower = upper = None
    limit = el.find("limit")
    if kind in ("revolute", "prismatic"):
      get = (lambda k: None) if limit is None else limit.get
      lower = self.number(get("lower"), f"{where} limit lower", 0.0)
      upper = self.number(get("upper"), f"{where} limit upper", 0.0)
    mimic = None
    m = el.find("mimic")
    if m is not None and kind in _MOVABLE:
      mimic = Mimic(m.get("joint", ""), self.number(m.get("multiplier"), f"{where} mimic", 1.0),
                    self.number(m.get("offset"), f"{where} mimic offset", 0.0))
    return Joint(name, kind, parent.get("link"), child.get("link"), self.pose(el, where),
                 axis, lower, upper, mimic)


def _leftover_warnings(root) -> list:
  """One warning for top-level elements that are not needed and one for xacro leftovers."""
  warnings = []
  counts = {}
  for el in root:
    tag = _tag(el)
    if tag in ("link", "joint", "material") and "}" not in el.tag:
      continue
    if "xacro" in el.tag:
      continue                       # counted below
    counts[tag] = counts.get(tag, 0) + 1
  ignored = [f"{n} <{t}>" for t, n in counts.items() if t in _IGNORED_ELEMENTS]
  unknown = [f"{n} <{t}>" for t, n in counts.items() if t not in _IGNORED_ELEMENTS]
  if ignored:
    warnings.append(f"ignored {', '.join(ignored)} element(s) (simulator/actuator data)")
  if unknown:
    warnings.append(f"ignored unknown element(s) {', '.join(unknown)}")
  xacro_tags, expressions = set(), set()
  for el in root.iter():
    if isinstance(el.tag, str) and "xacro" in el.tag:
      xacro_tags.add("xacro:" + _tag(el))
    for value in list(el.attrib.values()) + [el.text or ""]:
      if "${" in value or "$(" in value:
        expressions.add(value.strip())
  if xacro_tags or expressions:
    shown = sorted(f"<{t}>" for t in xacro_tags) + sorted(repr(e) for e in expressions)[:3]
    warnings.append(f"leftover xacro: {len(xacro_tags)} tag kind(s) and {len(expressions)} "
                    f"expression(s), e.g. {', '.join(shown[:4])}; is the file fully expanded?")
  return warnings


def parse_urdf(path) -> tuple[Urdf, list]:
  """Reads and checks a URDF file: one tree of links joined by joints.

  Returns the tree and the warnings.  Raises UrdfError for a missing file, a file that is not
  XML or not a URDF, and a graph that is not a tree (a cycle, several roots, a link with two
  parents).  A joint whose child link is missing is dropped with a warning (some description
  files are split in two and attach a sensor head elsewhere).
  """
  path = pathlib.Path(path)
  if not path.is_file():
    raise UrdfError(f"{path}: no such file")
  try:
    root = ET.parse(path).getroot()
  except ET.ParseError as e:
    hint = " (an unexpanded xacro file? run xacro first)" if "unbound prefix" in str(e) else ""
    raise UrdfError(f"{path}: not XML ({e}){hint}") from None
  except OSError as e:
    raise UrdfError(f"{path}: cannot read ({e.strerror})") from None
  if _tag(root) != "robot":
    raise UrdfError(f"{path}: not a URDF: the root element is <{_tag(root)}>, not <robot>")
  warnings = _leftover_warnings(root)
  parser = _Parser(path, warnings)

  links = {}
  for el in root.findall("link"):
    link = parser.link(el)
    if not link.name:
      parser.fail("a <link>", "has no name")
    if link.name in links:
      parser.fail(f"link {link.name!r}", "defined twice")
    links[link.name] = link
  if not links:
    raise UrdfError(f"{path}: not a URDF: it defines no <link>")

  joints, parent = {}, {}
  for el in root.findall("joint"):
    joint = parser.joint(el)
    if not joint.name or joint.name in joints:
      parser.fail(f"joint {joint.name!r}", "has no name" if not joint.name else "defined twice")
    if joint.parent not in links:
      parser.fail(f"joint {joint.name!r}", f"names parent link {joint.parent!r}, which is "
                  "not defined")
    if joint.child not in links:
      warnings.append(f"joint {joint.name!r} skipped: its child link {joint.child!r} is not "
                      "defined in this file")
      continue
    if joint.child in parent:
      raise UrdfError(f"{path}: not a tree: link {joint.child!r} has two parents (joints "
                      f"{parent[joint.child]!r} and {joint.name!r})")
    joints[joint.name] = joint
    parent[joint.child] = joint.name

  for j in joints.values():
    if j.mimic is not None and j.mimic.joint not in joints:
      warnings.append(f"joint {j.name!r} mimics joint {j.mimic.joint!r}, which is not in the "
                      f"tree: locked at its offset {j.mimic.offset:g}")
  roots = [name for name in links if name not in parent]
  if not roots:
    raise UrdfError(f"{path}: not a tree: every link has a parent joint (a cycle)")
  if len(roots) > 1:
    shown = ", ".join(repr(r) for r in roots[:4]) + (", ..." if len(roots) > 4 else "")
    raise UrdfError(f"{path}: not a tree: {len(roots)} root links ({shown}); a URDF has one")
  children = {name: [] for name in links}
  for j in joints.values():
    children[j.parent].append(j.name)
  reached, stack = set(), [roots[0]]
  while stack:
    name = stack.pop()
    reached.add(name)
    stack.extend(joints[j].child for j in children[name])
  if len(reached) != len(links):
    cut = sorted(set(links) - reached)
    raise UrdfError(f"{path}: not a tree: links {', '.join(repr(c) for c in cut[:4])} form a "
                    "cycle apart from the root")
  tree_root = _frame_root(roots[0], links, joints, children)
  name = root.get("name") or path.stem
  return Urdf(name, path, links, joints, tree_root,
              {k: tuple(v) for k, v in children.items()}, parent), warnings


def _frame_root(root: str, links: dict, joints: dict, children: dict) -> str:
  """The link whose frame is the world frame.

  A massless `world` or `base_link` dummy joined to a single child by a fixed or floating
  joint says nothing about the robot, so the world frame is the first link down such a chain
  (for NAO, `base_link` and `torso` coincide anyway).
  """
  while True:
    link = links[root]
    massless = link.inertial is None or link.inertial.mass == 0.0
    kids = children[root]
    if not (massless and len(kids) == 1 and joints[kids[0]].kind in ("fixed", "floating")):
      return root
    root = joints[kids[0]].child


# ----------------------------------------------------------------------------------------
# 2. Tree queries
# ----------------------------------------------------------------------------------------

def path_from_root(urdf: Urdf, link: str) -> list:
  """Joint names from the world-frame link down to `link` (empty for links above it)."""
  out = []
  while link != urdf.root and link in urdf.parent:
    j = urdf.parent[link]
    out.append(j)
    link = urdf.joints[j].parent
  return out[::-1] if link == urdf.root else []


def subtree_links(urdf: Urdf, link: str) -> list:
  """`link` and every link below it, depth first in file order."""
  out, stack = [], [link]
  while stack:
    name = stack.pop()
    out.append(name)
    stack.extend(urdf.joints[j].child for j in reversed(urdf.children[name]))
  return out


def subtree_joints(urdf: Urdf, link: str) -> list:
  """Every joint below `link`."""
  return [urdf.parent[n] for n in subtree_links(urdf, link)[1:]]


def tree_path(urdf: Urdf, a: str, b: str) -> list:
  """The joints between links `a` and `b`, each with True where walked child to parent."""
  up_a, up_b = _ancestors(urdf, a), _ancestors(urdf, b)
  common = next(n for n in up_a if n in set(up_b))
  climb = [(urdf.parent[n], True) for n in up_a[:up_a.index(common)]]
  descend = [(urdf.parent[n], False) for n in up_b[:up_b.index(common)]][::-1]
  return climb + descend


def _ancestors(urdf: Urdf, link: str) -> list:
  """`link`, its parent link, ..., up to the top of the file's tree."""
  out = [link]
  while out[-1] in urdf.parent:
    out.append(urdf.joints[urdf.parent[out[-1]]].parent)
  return out


def _mass(link: Link) -> float:
  """A link's mass, 0 for a frame without <inertial>."""
  return 0.0 if link.inertial is None else link.inertial.mass


# ----------------------------------------------------------------------------------------
# 3. Forward kinematics
# ----------------------------------------------------------------------------------------

class Pose(NamedTuple):
  """Every link frame and joint axis in the world frame at one configuration."""
  q: dict                # joint name -> angle (rad) or travel (m) used
  link: dict             # link name -> (4, 4) world transform
  joint_pos: dict        # joint name -> (3,) world position of the joint origin
  joint_axis: dict       # joint name -> (3,) world axis (zero for fixed joints)


def joint_angles(urdf: Urdf, values: dict) -> dict:
  """Every movable joint's value: given ones, mimic joints follow their leader, others 0."""
  q = {}

  def value(name, seen=()):
    if name in q:
      return q[name]
    j = urdf.joints[name]
    if name in values:
      v = float(values[name])
    elif j.mimic is not None and name not in seen:
      lead = value(j.mimic.joint, seen + (name,)) if j.mimic.joint in urdf.joints else 0.0
      v = j.mimic.multiplier * lead + j.mimic.offset
    else:
      v = 0.0
    q[name] = v
    return v

  for name, j in urdf.joints.items():
    if j.kind in _MOVABLE:
      value(name)
  return q


def forward_kinematics(urdf: Urdf, q: dict, base=None) -> Pose:
  """Link frames and joint axes at joint values `q`; `base` turns the whole robot (4x4).

  The world frame is the root link's frame, turned by `base` when the root faces backward.
  Links above the root link (a dummy `world` link) are left out.
  """
  base = np.eye(4) if base is None else base
  link_t, pos, axis = {urdf.root: base}, {}, {}
  stack = [urdf.root]
  while stack:
    name = stack.pop()
    parent_t = link_t[name]
    for jn in urdf.children[name]:
      j = urdf.joints[jn]
      frame = parent_t @ j.origin
      motion = np.eye(4)
      if j.kind in _REVOLUTE:
        motion[:3, :3] = axis_angle_matrix(j.axis, q.get(jn, 0.0))
      elif j.kind == "prismatic":
        motion[:3, 3] = j.axis * q.get(jn, 0.0)
      link_t[j.child] = frame @ motion
      pos[jn] = frame[:3, 3].copy()
      axis[jn] = frame[:3, :3] @ j.axis if j.kind in _MOVABLE else np.zeros(3)
      stack.append(j.child)
  return Pose(dict(q), link_t, pos, axis)


def _geometry_bounds(geom: Geometry, link_t: np.ndarray):
  """World-axis bounding box (lo, hi) of a primitive; None for a mesh (not read)."""
  t = link_t @ geom.pose
  rot, centre = t[:3, :3], t[:3, 3]
  if geom.kind == "box":
    half = np.abs(rot) @ (0.5 * np.asarray(geom.size))
  elif geom.kind == "sphere":
    half = np.full(3, geom.size[0])
  elif geom.kind in ("cylinder", "capsule"):
    r, length = geom.size
    a = rot[:, 2]                    # the shape's own axis is its z
    half = np.abs(a) * 0.5 * length + r * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0))
    if geom.kind == "capsule":
      half = np.abs(a) * 0.5 * length + r
  else:
    return None
  return centre - half, centre + half


def _primitives(urdf: Urdf, pose: Pose, names) -> list:
  """(link, lo, hi) of each collision primitive of the links `names`."""
  out = []
  for n in names:
    for g in urdf.links[n].collisions:
      b = _geometry_bounds(g, pose.link[n])
      if b is not None:
        out.append((n, *b))
  return out


def _lowest_point(urdf: Urdf, pose: Pose, link: str) -> float:
  """The lowest z of a link: its frame origin or any of its collision primitives."""
  z = pose.link[link][2, 3]
  for _, lo, _ in _primitives(urdf, pose, [link]):
    z = min(z, lo[2])
  return z


def _y_alignment(pose: Pose, joint: str) -> float:
  """|cos| of the angle between a joint's world axis and y (1: a pitch joint)."""
  return abs(float(pose.joint_axis[joint][1]))


# ----------------------------------------------------------------------------------------
# 4. Legs, torso and arms
# ----------------------------------------------------------------------------------------

class Leg(NamedTuple):
  """One leg's three sagittal joints and its foot."""
  side: str                  # L (+y) or R (-y)
  hip: str                   # joint names
  knee: str
  ankle: str
  foot_links: tuple          # the ankle pitch joint's child and everything below it
  locked_pitch: tuple        # further joints about y in the foot (toes), locked
  locked_leg: tuple = ()     # further joints about y between hip and ankle, locked


class Arm(NamedTuple):
  """One arm's chain and the joints that cut it into upper arm and forearm."""
  side: str
  root: str                  # the arm's first joint off the trunk
  chain: tuple               # movable, non-mimic revolute joints from root to the hand
  shoulder: str
  elbow: str | None
  wrist: str | None          # the first movable joint after the elbow


class Skeleton(NamedTuple):
  """The joints the walking model keeps."""
  legs: dict                 # side -> Leg
  arms: dict                 # side -> Arm (empty unless both arms were found)
  torso: str | None          # torso pitch joint
  torso_reversed: bool       # True when the torso joint's child is the pelvis side
  hips_parent: str           # the link the two legs branch from


def _is_free_revolute(urdf: Urdf, name: str) -> bool:
  """A revolute joint that may take a role: mimic joints follow another and are locked."""
  j = urdf.joints[name]
  return j.kind in _REVOLUTE and j.mimic is None


def _pitch_joints(urdf: Urdf, pose: Pose, joints, alignment=PITCH_ALIGNMENT) -> list:
  """The joints of `joints` that may take a role and turn about y at this pose."""
  return [j for j in joints if _is_free_revolute(urdf, j) and _y_alignment(pose, j) >= alignment]


def _axis_text(pose: Pose, joint: str) -> str:
  """A joint and its world axis, for messages: 'name (0, 1, 0)'."""
  return f"{joint} ({', '.join(f'{a:.2f}' for a in pose.joint_axis[joint])})"


def _foot_link(urdf: Urdf, pose: Pose, side: str, low: dict, z_min: float, span: float):
  """The foot of one side: among the side's links within reach of the lowest point, the one
  with the most pitch joints above it, then the deepest: the last body of the leg's chain
  (an ankle pitch below an ankle roll at the same height, as on Fourier N1)."""
  lateral = [n for n in low if _SIDE_SIGN[side] * pose.link[n][1, 3] > 1e-6]
  if not lateral:
    return None
  lowest = min(low[n] for n in lateral)
  if lowest > z_min + FOOT_LOW_FRACTION * max(span, 1e-9):
    return None
  tol = max(FOOT_TIE * max(span, 1e-9), 1e-6)
  near = [n for n in lateral if low[n] <= lowest + tol]
  def key(n):
    path = path_from_root(urdf, n)
    return (-len(_pitch_joints(urdf, pose, path)), round(low[n], 9), -len(path), n)
  return min(near, key=key)


def _leg_roles(urdf: Urdf, pose: Pose, pitch: list) -> tuple:
  """(hip, knee, ankle, others in the leg, joints in the foot) of a leg's pitch joints.

  Going down the chain, a pitch joint further forward or back of the previous one than below
  it lies in the foot (a toe); of the rest the first is the hip, the last the ankle, and the
  knee is the one between them nearest the middle of the leg's height (a two-joint knee, as on
  Draco 3, keeps one and locks the other).
  """
  leg = pitch[:1]
  for j in pitch[1:]:
    d = pose.joint_pos[j] - pose.joint_pos[leg[-1]]
    if len(leg) >= 3 and abs(d[0]) > abs(d[2]) + 1e-9:
      break
    leg.append(j)
  foot = pitch[len(leg):]
  if len(leg) < 3:
    return None
  hip, ankle = leg[0], leg[-1]
  mid = 0.5 * (pose.joint_pos[hip][2] + pose.joint_pos[ankle][2])
  knee = min(leg[1:-1], key=lambda j: (abs(pose.joint_pos[j][2] - mid), leg.index(j)))
  others = [j for j in leg if j not in (hip, knee, ankle)]
  return hip, knee, ankle, tuple(others), tuple(foot)


def find_legs(urdf: Urdf, pose: Pose) -> dict:
  """The two legs: side -> Leg.  Raises UrdfError when there are not two complete legs.

  A leg is found by structure and world axes at the pose given, never by joint order or
  name: roll and yaw joints may lie anywhere between the pitch joints.
  """
  reachable = subtree_links(urdf, urdf.root)
  low = {n: _lowest_point(urdf, pose, n) for n in reachable}
  z_min = min(low.values())
  span = max(pose.link[n][2, 3] for n in reachable) - z_min
  feet = {}
  for side in SIDES:
    foot = _foot_link(urdf, pose, side, low, z_min, span)
    if foot is not None:
      feet[side] = foot
  if len(feet) < 2:
    where = " and ".join(f"{'left' if s == 'L' else 'right'} ({feet[s]!r})" for s in feet)
    raise UrdfError(f"{urdf.path}: found {len(feet)} leg{'s' if len(feet) != 1 else ''}"
                    f"{' on the ' + where if feet else ''}, need two: a leg ends in one of "
                    "the lowest links, one each side of the root frame's x-z plane")
  paths = {s: path_from_root(urdf, feet[s]) for s in SIDES}
  shared = set(paths["L"]) & set(paths["R"])
  legs = {}
  for side in SIDES:
    own = [j for j in paths[side] if j not in shared]
    pitch = _pitch_joints(urdf, pose, own)
    roles = _leg_roles(urdf, pose, pitch)
    if roles is None:
      names = ("hip", "knee", "ankle")
      movable = [j for j in own if urdf.joints[j].kind in _MOVABLE]
      found = ", ".join(_axis_text(pose, j) for j in movable) or "none"
      raise UrdfError(
          f"{urdf.path}: the {'left' if side == 'L' else 'right'} leg (to link "
          f"{feet[side]!r}) has {len(pitch)} revolute joint(s) about world y where hip, knee "
          f"and ankle pitch need three (no {' and '.join(names[len(pitch):]) or 'ankle'} "
          f"pitch); its movable joints and world axes at the nominal pose: {found}")
    hip, knee, ankle, others, toes = roles
    foot_root = urdf.joints[ankle].child
    legs[side] = Leg(side, hip, knee, ankle, tuple(subtree_links(urdf, foot_root)),
                     toes, others)
  return legs


def _range_about_y(urdf: Urdf, pose: Pose, joint: str, reverse=False):
  """(sign, range about +y) of a joint; the range is None when not aligned or unlimited."""
  j = urdf.joints[joint]
  ay = float(pose.joint_axis[joint][1])
  if abs(ay) < RANGE_ALIGNMENT:
    return None, None
  sign = (1 if ay > 0 else -1) * (-1 if reverse else 1)
  # A <limit> without lower and upper (SigmaBan) reads as [0, 0]: no range given, not a joint
  # that cannot move.
  if j.lower is None or j.upper is None or j.lower == j.upper:
    return sign, None
  a, b = sign * j.lower, sign * j.upper
  return sign, [min(a, b), max(a, b)]


def faces_backward(urdf: Urdf, pose: Pose, legs: dict, warnings: list) -> bool:
  """Whether the root frame's x points backward, from how the knees flex and the feet point.

  A humanoid knee flexes by turning the shank backward: its range about the forward frame's
  +y lies mostly above zero.  Where the knee range is symmetric, the feet decide: they reach
  further forward of the ankle than behind it (their COM too).
  """
  votes = []
  for leg in legs.values():
    _, rng = _range_about_y(urdf, pose, leg.knee)
    if rng is not None and abs(rng[0] + rng[1]) > 1e-6:
      votes.append(rng[0] + rng[1] < 0.0)
  knee = None if not votes else (sum(votes) * 2 > len(votes))
  foot_votes = []
  for leg in legs.values():
    ankle_x = pose.joint_pos[leg.ankle][0]
    prims = _primitives(urdf, pose, leg.foot_links)
    if prims:
      toe = max(hi[0] for _, _, hi in prims) - ankle_x
      heel = min(lo[0] for _, lo, _ in prims) - ankle_x
      if abs(toe + heel) > 1e-6:
        foot_votes.append(toe + heel < 0.0)
        continue
    lump = _lump(urdf, pose, leg.foot_links)
    if lump.mass > 0 and abs(lump.com[0] - ankle_x) > 1e-6:
      foot_votes.append(lump.com[0] < ankle_x)
  foot = None if not foot_votes else (sum(foot_votes) * 2 > len(foot_votes))
  if knee is not None and foot is not None and knee != foot:
    warnings.append("the knees flex one way and the feet point the other; trusting the knees")
  return bool(knee if knee is not None else foot)


def _lateral_side(urdf: Urdf, pose: Pose, links) -> str | None:
  """The side whose half-space holds every one of these links' origins, if any."""
  ys = [pose.link[n][1, 3] for n in links]
  if all(y > 1e-6 for y in ys):
    return "L"
  if all(y < -1e-6 for y in ys):
    return "R"
  return None


def _arm_roots(urdf: Urdf, pose: Pose, legs: dict) -> dict:
  """side -> the first joint of the heaviest lateral subtree off the trunk with >= 2 joints."""
  leg_branch = {urdf.joints[_first_own(urdf, legs, s)].child for s in SIDES}
  found = {s: [] for s in SIDES}
  stack = [urdf.root]
  while stack:
    link = stack.pop()
    for jn in urdf.children[link]:
      child = urdf.joints[jn].child
      if child in leg_branch:
        continue
      below = subtree_links(urdf, child)
      side = _lateral_side(urdf, pose, below)
      n_rev = sum(_is_free_revolute(urdf, j) for j in [jn] + subtree_joints(urdf, child))
      if side is not None and n_rev >= 2 and urdf.joints[jn].kind in _MOVABLE:
        found[side].append((sum(_mass(urdf.links[n]) for n in below), jn))
      else:
        stack.append(child)
  return {s: max(found[s])[1] for s in SIDES if found[s]}


def _first_own(urdf: Urdf, legs: dict, side: str) -> str:
  """The first joint on the path to this leg's foot that the other leg does not share."""
  other = "R" if side == "L" else "L"
  mine = path_from_root(urdf, legs[side].foot_links[0])
  theirs = set(path_from_root(urdf, legs[other].foot_links[0]))
  return next(j for j in mine if j not in theirs)


def _arm_chain(urdf: Urdf, pose: Pose, root_joint: str) -> tuple:
  """The arm's revolute joints from its root to the link farthest from the root joint."""
  start = pose.joint_pos[root_joint]
  links = subtree_links(urdf, urdf.joints[root_joint].child)
  hand = max(links, key=lambda n: float(np.linalg.norm(pose.link[n][:3, 3] - start)))
  path = path_from_root(urdf, hand)
  path = path[path.index(root_joint):]
  return tuple(j for j in path if _is_free_revolute(urdf, j)), hand


def _arm_parts(urdf: Urdf, pose: Pose, side: str, root_joint: str, warnings: list) -> Arm:
  """Shoulder, elbow and wrist of one arm at the pose given."""
  chain, hand = _arm_chain(urdf, pose, root_joint)
  start = pose.joint_pos[root_joint]
  reach = float(np.linalg.norm(pose.link[hand][:3, 3] - start))
  far = [j for j in chain
         if np.linalg.norm(pose.joint_pos[j] - start) >= ELBOW_MIN_REACH * max(reach, 1e-9)]
  aligned = [j for j in far if _y_alignment(pose, j) >= ARM_PITCH_ALIGNMENT]
  elbow = aligned[0] if aligned else None
  if elbow is None:
    best = max(far, key=lambda j: _y_alignment(pose, j), default=None)
    if best is not None and _y_alignment(pose, best) >= RANGE_ALIGNMENT:
      elbow = best
      warnings.append(f"arm {side}: no elbow joint about y at the nominal pose; using "
                      f"{best!r} (axis {_y_alignment(pose, best):.2f} aligned with y)")
    else:
      warnings.append(f"arm {side}: no elbow joint about y at the nominal pose; the whole arm "
                      "is one segment")
  before = chain[:chain.index(elbow)] if elbow else chain
  target = pose.joint_pos[elbow] if elbow else pose.link[hand][:3, 3]
  candidates = []
  for j in before:
    limb = target - pose.joint_pos[j]
    length = float(np.linalg.norm(limb))
    spins = length > 1e-9 and abs(float(pose.joint_axis[j] @ limb)) / length >= ALONG_LIMB
    if not spins:
      candidates.append(j)
  if not candidates:
    candidates = list(before) or [chain[0]]
  best = max(_y_alignment(pose, j) for j in candidates)
  shoulder = next(j for j in candidates if _y_alignment(pose, j) >= best - 1e-6)
  if _y_alignment(pose, shoulder) < RANGE_ALIGNMENT:
    warnings.append(f"arm {side}: no shoulder joint about y at the nominal pose; the upper arm "
                    f"starts at {shoulder!r} (axis {_y_alignment(pose, shoulder):.2f} aligned "
                    "with y) and has no sagittal range")
  wrist = None
  if elbow is not None:
    after = path_from_root(urdf, hand)
    after = after[after.index(elbow) + 1:]
    wrist = next((j for j in after if urdf.joints[j].kind in _MOVABLE
                  and urdf.joints[j].mimic is None), None)
  return Arm(side, root_joint, chain, shoulder, elbow, wrist)


def _hang_angle(pose: Pose, root_joint: str, hand: str) -> float:
  """Angle between the arm's root-to-hand line and straight down."""
  v = pose.link[hand][:3, 3] - pose.joint_pos[root_joint]
  n = float(np.linalg.norm(v))
  return math.pi if n < 1e-12 else math.acos(max(-1.0, min(1.0, -float(v[2]) / n)))


def find_skeleton(urdf: Urdf, pose: Pose, warnings: list, legs: dict | None = None) -> Skeleton:
  """Legs, arms and torso pitch at the given (nominal) pose."""
  legs = legs or find_legs(urdf, pose)
  hips_parent = _lowest_common_link(urdf, [urdf.joints[legs[s].hip].parent for s in SIDES])
  roots = _arm_roots(urdf, pose, legs)
  arms = {}
  if len(roots) == 2:
    arms = {s: _arm_parts(urdf, pose, s, roots[s], warnings) for s in SIDES}
    for s, arm in arms.items():
      _, hand = _arm_chain(urdf, pose, arm.root)
      if _hang_angle(pose, arm.root, hand) > ARM_HANG_TOLERANCE:
        warnings.append(f"arm {s} does not hang down at the nominal pose ("
                        f"{math.degrees(_hang_angle(pose, arm.root, hand)):.0f} deg from "
                        "vertical); pass nominal_pose='arms_down' or the joint values")
  elif roots:
    warnings.append(f"found only one arm ({next(iter(roots.values()))!r}); arms are lumped "
                    "into the trunk")
  else:
    warnings.append("no arms found (no subtree of two or more revolute joints on each side "
                    "of the trunk): whatever hangs from the trunk is lumped into it")
  # The torso pitch sits between the legs' branch point and the shoulders' (or, without
  # arms, the heaviest link outside the legs).
  if arms:
    top = _lowest_common_link(urdf, [urdf.joints[arms[s].root].parent for s in SIDES])
  else:
    in_legs = {n for leg in legs.values() for n in subtree_links(
        urdf, urdf.joints[_first_own(urdf, legs, leg.side)].child)}
    top = max((n for n in subtree_links(urdf, urdf.root) if n not in in_legs),
              key=lambda n: _mass(urdf.links[n]))
  steps = tree_path(urdf, hips_parent, top)
  pitch = [(j, up) for j, up in steps if j in _pitch_joints(urdf, pose, [j])]
  torso, reversed_ = (pitch[0] if pitch else (None, False))
  if len(pitch) > 1:
    warnings.append(f"several torso joints about y ({', '.join(j for j, _ in pitch)}); "
                    f"{torso!r} is the torso pitch, the others are locked")
  return Skeleton(legs, arms, torso, reversed_, hips_parent)


def _lowest_common_link(urdf: Urdf, links) -> str:
  """The deepest link that is an ancestor of (or equal to) every link given."""
  chains = [_ancestors(urdf, n) for n in links]
  common = set(chains[0]).intersection(*map(set, chains[1:]))
  return next(n for n in chains[0] if n in common)


def arms_down_pose(urdf: Urdf, q: dict, base=None) -> dict:
  """A heuristic nominal pose: each arm's first joints set so the arm hangs straight down.

  The first few revolute joints of each arm try 0 and +-pi/2 (where the limits allow).  The
  best setting, in this order: the shoulder-to-hand line is within a few degrees of the
  steepest reachable; some joint down the arm (the elbow) is best aligned with y; the elbow
  flexes the forearm forward; fewest joints moved.  Reproduces robot-data's nominal pose for
  NAO (ShoulderPitch pi/2, ElbowYaw -+pi/2) and Atlas (arm_shx -+pi/2, arm_ely pi/2).
  Returns the joint values that differ from `q`.
  """
  pose = forward_kinematics(urdf, q, base)
  legs = find_legs(urdf, pose)
  roots = _arm_roots(urdf, pose, legs)
  changes = {}
  for side, root in sorted(roots.items()):
    chain, hand = _arm_chain(urdf, pose, root)
    free = chain[:ARMS_DOWN_JOINTS]
    options = [[a for a in ARMS_DOWN_ANGLES if a == 0.0 or _within_limits(urdf, j, q[j] + a)]
               for j in free]
    trials = []
    for deltas in itertools.product(*options):
      trial = dict(q, **{j: q[j] + d for j, d in zip(free, deltas)})
      p = forward_kinematics(urdf, joint_angles(urdf, trial), base)
      start = p.joint_pos[root]
      reach = float(np.linalg.norm(p.link[hand][:3, 3] - start))
      far = [j for j in chain if np.linalg.norm(p.joint_pos[j] - start) >= ELBOW_MIN_REACH * reach]
      elbow = max(far, key=lambda j: _y_alignment(p, j), default=None)
      align = 0.0 if elbow is None else _y_alignment(p, elbow)
      _, rng = (None, None) if elbow is None else _range_about_y(urdf, p, elbow)
      flexes_forward = rng is not None and rng[0] + rng[1] < 0.0
      moved = sum(d != 0.0 for d in deltas)
      trials.append((_hang_angle(p, root, hand), -round(align, 2), not flexes_forward, moved,
                     deltas))
    steepest = min(t[0] for t in trials)
    near = [t for t in trials if t[0] <= steepest + math.radians(5.0)]
    best = min(near, key=lambda t: t[1:4])
    changes.update({j: q[j] + d for j, d in zip(free, best[4]) if d != 0.0})
  return changes


def _within_limits(urdf: Urdf, joint: str, value: float) -> bool:
  """Whether a value lies in the joint's limits (always, for unlimited joints)."""
  j = urdf.joints[joint]
  if j.lower is None or j.upper is None:
    return True
  return j.lower - 1e-9 <= value <= j.upper + 1e-9


# ----------------------------------------------------------------------------------------
# 5. Lumping
# ----------------------------------------------------------------------------------------

class Lump(NamedTuple):
  """Mass properties of a set of links, world axes."""
  mass: float
  com: np.ndarray        # (3,) world
  inertia: np.ndarray    # (3, 3) about the COM, world axes


def _lump(urdf: Urdf, pose: Pose, names) -> Lump:
  """Sum of link masses, mass-weighted COM, inertias rotated and moved to the COM."""
  parts = []
  for n in names:
    inertial = urdf.links[n].inertial
    if inertial is None or inertial.mass == 0.0:
      continue
    t = pose.link[n]
    rot = t[:3, :3]
    parts.append((inertial.mass, t[:3, :3] @ inertial.com + t[:3, 3],
                  rot @ inertial.inertia @ rot.T))
  mass = sum(m for m, _, _ in parts)
  if mass == 0.0:
    return Lump(0.0, np.full(3, np.nan), np.zeros((3, 3)))
  com = sum(m * c for m, c, _ in parts) / mass
  inertia = sum(i + parallel_axis(m, c - com) for m, c, i in parts)
  return Lump(mass, com, inertia)


def assign_segments(urdf: Urdf, kept: dict, root_segment: str) -> dict:
  """link -> segment: the segment of the nearest kept joint among the link's ancestors."""
  out, stack = {urdf.root: root_segment}, [urdf.root]
  while stack:
    link = stack.pop()
    for jn in urdf.children[link]:
      child = urdf.joints[jn].child
      out[child] = kept.get(jn, out[link])
      stack.append(child)
  return out


# ----------------------------------------------------------------------------------------
# 6. Feet
# ----------------------------------------------------------------------------------------

class Foot(NamedTuple):
  """Sole and footprint of one foot, world frame at the nominal pose."""
  sole_z: float
  sole_z_frame: float | None       # from a sole frame below the ankle
  sole_z_geometry: float | None    # lowest collision primitive
  heel_x: float                    # from the ankle, m
  toe_x: float
  width: float
  source: str


def _sole_frame(urdf: Urdf, pose: Pose, leg: Leg):
  """A massless, shapeless frame fixed in the foot, below the ankle and about under it.

  Such frames (NAO's l_sole) mark the sole for controllers; sensor frames off to the side or
  in front (bumpers) are not directly under the ankle and are skipped.
  """
  ankle = pose.joint_pos[leg.ankle]
  best = None
  for n in leg.foot_links[1:]:
    link = urdf.links[n]
    if _mass(link) > 0.0 or link.collisions or link.visuals or urdf.children[n]:
      continue
    if urdf.joints[urdf.parent[n]].kind != "fixed":
      continue
    d = pose.link[n][:3, 3] - ankle
    depth, off = -float(d[2]), float(np.hypot(d[0], d[1]))
    if depth > 1e-6 and off < depth:
      key = (round(-depth, 9), round(off, 9), "sole" not in n.lower(), n)
      best = min(best, (key, n)) if best else (key, n)
  return None if best is None else best[1]


def foot_figures(urdf: Urdf, pose: Pose, leg: Leg, warnings: list) -> Foot:
  """Sole height and footprint of one foot, with the fallbacks of the module docstring.

  Sole: a sole frame if the foot has one, else the lowest collision primitive, else the
  human ankle height relative to the leg.  Footprint: the collision primitives (and fixed
  frames) within SOLE_BAND ankle heights of the sole; where there are none, human foot
  proportions.  Meshes are not read.
  """
  side = leg.side
  ankle = pose.joint_pos[leg.ankle]
  leg_length = float(np.linalg.norm(pose.joint_pos[leg.hip] - pose.joint_pos[leg.knee]) +
                     np.linalg.norm(pose.joint_pos[leg.knee] - ankle))
  prims = _primitives(urdf, pose, leg.foot_links)
  meshes = sum(g.kind == "mesh" for n in leg.foot_links for g in urdf.links[n].collisions)
  frame = _sole_frame(urdf, pose, leg)
  z_frame = None if frame is None else float(pose.link[frame][2, 3])
  z_geom = min((float(lo[2]) for _, lo, _ in prims), default=None)
  notes = []
  if z_frame is not None:
    sole, how = z_frame, f"sole from frame {frame!r}"
  elif z_geom is not None:
    sole, how = z_geom, "sole from the lowest collision primitive"
  else:
    sole = float(ankle[2]) - ANKLE_HEIGHT_PER_SHANK_THIGH * leg_length
    how = "sole from the human ankle height (0.079 x hip-to-ankle length)"
    notes.append("no sole frame and no collision primitive")
  depth = float(ankle[2]) - sole
  band = SOLE_BAND * depth
  near = [(lo, hi) for _, lo, hi in prims if lo[2] <= sole + band + 1e-9]
  points = [pose.link[n][:3, 3] for n in leg.foot_links[1:]
            if _mass(urdf.links[n]) == 0.0 and urdf.joints[urdf.parent[n]].kind == "fixed"
            and abs(pose.link[n][2, 3] - sole) <= band + 1e-9]
  xs = [lo[0] for lo, _ in near] + [hi[0] for _, hi in near] + [p[0] for p in points]
  ys = [lo[1] for lo, _ in near] + [hi[1] for _, hi in near] + [p[1] for p in points]
  length = (max(xs) - min(xs)) if xs else 0.0
  if length > 1e-6:
    heel, toe = min(xs) - float(ankle[0]), max(xs) - float(ankle[0])
    width = max(ys) - min(ys)
    extent = (f"extent of {len(near)} collision primitive(s) and {len(points)} frame(s) "
              f"within {band:.3g} m of the sole, nominal pose")
    if width < 1e-6:
      width = FOOT_WIDTH_PER_LENGTH * length
      extent += "; width from human proportions (0.36 x foot length)"
      notes.append("no foot width in the geometry")
  else:
    length = FOOT_LENGTH_PER_SHANK_THIGH * leg_length
    heel, toe = -HEEL_PER_FOOT_LENGTH * length, (1.0 - HEEL_PER_FOOT_LENGTH) * length
    width = FOOT_WIDTH_PER_LENGTH * length
    extent = ("human proportions: length 0.31 x hip-to-ankle length, heel at a quarter of "
              "it, width 0.36 x length")
    notes.append("no collision primitive near the sole")
  if meshes:
    notes.insert(0, f"{meshes} collision mesh(es) not read")
  if notes:
    warnings.append(f"foot {side}: {'; '.join(notes)}: {how}; {extent}")
  return Foot(sole, z_frame, z_geom, heel, toe, width, f"{how}; {extent}")


# ----------------------------------------------------------------------------------------
# 7. Figures
# ----------------------------------------------------------------------------------------

def _clean(x) -> float:
  """A JSON-friendly float: rounding noise below 1e-12 becomes 0, 12 significant digits."""
  x = float(x)
  return 0.0 if abs(x) < 1e-12 else float(f"{x:.12g}")


def _vec(v) -> list:
  """A vector as a JSON list of clean floats."""
  return [_clean(x) for x in v]


def _joint_entry(urdf: Urdf, zero: Pose, nominal: Pose, joint: str, reverse=False) -> dict:
  """One joint of the `joints` block (robot-data README section 2, 'Joint signs')."""
  j = urdf.joints[joint]
  sign, rng = _range_about_y(urdf, nominal, joint, reverse)
  return {
      "source_name": joint,
      "source_range_rad": None if j.lower is None else [_clean(j.lower), _clean(j.upper)],
      "source_axis_world_zero_pose": _vec(zero.joint_axis[joint]),
      "source_axis_world_nominal_pose": _vec(nominal.joint_axis[joint]),
      "alignment_with_world_y": _clean(_y_alignment(nominal, joint)),
      "range_about_world_plus_y_rad": None if rng is None else _vec(rng),
      "sign_source_vs_world_plus_y": sign,
      "position_world_zero_pose_m": _vec(zero.joint_pos[joint]),
  }


def _segment_entry(urdf: Urdf, pose: Pose, links, origin, origin_text: str, extras: dict) -> dict:
  """One segment: lumped mass properties, then `extras` (distal joint, sole, ...)."""
  lump = _lump(urdf, pose, links)
  com = lump.com if lump.mass > 0 else np.asarray(origin)
  return {
      "links": sorted(n for n in links if _mass(urdf.links[n]) > 0.0),
      "mass_kg": _clean(lump.mass),
      "frame_origin": origin_text,
      "com_m": _vec(com - origin),
      "Iyy_com_kgm2": _clean(lump.inertia[1, 1]),
      "inertia_com_kgm2": [_vec(row) for row in lump.inertia],
      **extras,
      "com_world_m": _vec(com),
  }


def _at(name: str, position, origin) -> dict:
  """A joint's name and position in a segment frame."""
  return {"name": name, "position_m": _vec(np.asarray(position) - origin)}


def _distal(name: str, position, origin) -> dict:
  """The distal joint of a limb segment and the segment's length in the x-z plane."""
  d = np.asarray(position) - origin
  return {"distal_joint": _at(name, position, origin),
          "segment_length_sagittal_m": _clean(math.hypot(d[0], d[2]))}


def _segments(urdf: Urdf, pose: Pose, skel: Skeleton, feet: dict, model: str,
              warnings: list) -> dict:
  """The segment set of model A (trunk and legs) or B (torso and arms too) at `pose`.

  Model B's trunk is split at the torso pitch joint into `pelvis` (the hips' side) and
  `upper_body_without_arms` (the shoulders' side), or is `trunk_without_arms` when the robot
  has no torso pitch.  The root link may sit on either side of the torso joint.
  """
  legs, arms = skel.legs, (skel.arms if model == "B" else {})
  torso = skel.torso if model == "B" else None
  kept = {}
  for s, leg in legs.items():
    kept.update({leg.hip: f"thigh_{s}", leg.knee: f"shank_{s}", leg.ankle: f"foot_{s}"})
  for s, arm in arms.items():
    kept[arm.shoulder] = f"upper_arm_{s}"
    if arm.elbow:
      kept[arm.elbow] = f"forearm_hand_{s}"
  lower = "trunk" if model == "A" else ("trunk_without_arms" if torso is None else "pelvis")
  upper = None if torso is None else "upper_body_without_arms"
  root_segment = lower
  if torso is not None:
    kept[torso] = lower if skel.torso_reversed else upper
    root_segment = upper if skel.torso_reversed else lower
  members = {}
  for link, seg in assign_segments(urdf, kept, root_segment).items():
    members.setdefault(seg, []).append(link)

  joint = pose.joint_pos
  mid = 0.5 * (joint[legs["L"].hip] + joint[legs["R"].hip])
  mid_text = f"midpoint of the two hip pitch joint origins ({legs['L'].hip}, {legs['R'].hip})"
  out = {}

  def add(seg, origin, text, extras):
    out[seg] = _segment_entry(urdf, pose, members.get(seg, []), origin, text, extras)
    if out[seg]["mass_kg"] == 0.0:
      warnings.append(f"model {model} segment {seg} has no mass")

  shoulders = {f"shoulder_joint_{s}": (arm.shoulder, joint[arm.shoulder])
               for s, arm in arms.items()}
  if upper is None:
    add(lower, mid, mid_text, {k: _at(n, p, mid) for k, (n, p) in shoulders.items()})
  else:
    add(lower, mid, mid_text, {"distal_joint": _at(torso, joint[torso], mid)})
    add(upper, joint[torso], f"origin of joint {torso}",
        {k: _at(n, p, joint[torso]) for k, (n, p) in shoulders.items()})
  for s, arm in arms.items():
    origin = joint[arm.shoulder]
    add(f"upper_arm_{s}", origin, f"origin of joint {arm.shoulder}",
        _distal(arm.elbow, joint[arm.elbow], origin) if arm.elbow else {})
    if arm.elbow:
      origin = joint[arm.elbow]
      add(f"forearm_hand_{s}", origin, f"origin of joint {arm.elbow}",
          {"wrist_joint": _at(arm.wrist, joint[arm.wrist], origin)} if arm.wrist else {})
  for name, proximal, distal in (("thigh", "hip", "knee"), ("shank", "knee", "ankle")):
    for s in SIDES:
      a, b = getattr(legs[s], proximal), getattr(legs[s], distal)
      add(f"{name}_{s}", joint[a], f"origin of joint {a}", _distal(b, joint[b], joint[a]))
  for s in SIDES:
    origin = joint[legs[s].ankle]
    add(f"foot_{s}", origin, f"origin of joint {legs[s].ankle}",
        {"sole_point_m": [0.0, 0.0, _clean(feet[s].sole_z - origin[2])]})
  return out


def _leg_geometry(pose: Pose, leg: Leg, foot: Foot) -> dict:
  """One side of `leg_geometry_per_side`: joint positions, lengths, sole and footprint."""
  hip, knee, ankle = (pose.joint_pos[j] for j in (leg.hip, leg.knee, leg.ankle))
  thigh, shank = knee - hip, ankle - knee
  return {
      "hip_pitch_joint_m": _vec(hip),
      "knee_joint_m": _vec(knee),
      "ankle_pitch_joint_m": _vec(ankle),
      "hip_to_knee_m": _clean(math.hypot(thigh[0], thigh[2])),
      "hip_to_knee_sagittal_dx_dz_m": _vec([thigh[0], thigh[2]]),
      "hip_to_knee_3d_m": _clean(np.linalg.norm(thigh)),
      "thigh_axis_angle_from_vertical_rad": _clean(math.atan2(thigh[0], -thigh[2])),
      "knee_to_ankle_m": _clean(math.hypot(shank[0], shank[2])),
      "knee_to_ankle_sagittal_dx_dz_m": _vec([shank[0], shank[2]]),
      "knee_to_ankle_3d_m": _clean(np.linalg.norm(shank)),
      "shank_axis_angle_from_vertical_rad": _clean(math.atan2(shank[0], -shank[2])),
      "sole_z_from_frame_m": None if foot.sole_z_frame is None else _clean(foot.sole_z_frame),
      "sole_z_from_collision_geometry_m":
          None if foot.sole_z_geometry is None else _clean(foot.sole_z_geometry),
      "ankle_height_above_sole_m": _clean(ankle[2] - foot.sole_z),
      "hip_pitch_axis_height_above_sole_m": _clean(hip[2] - foot.sole_z),
      "root_frame_height_above_sole_m": _clean(-foot.sole_z),
      "heel_from_ankle_x_m": _clean(foot.heel_x),
      "toe_from_ankle_x_m": _clean(foot.toe_x),
      "foot_width_m": _clean(foot.width),
      "foot_extent_source": foot.source,
      "foot_length_m": _clean(foot.toe_x - foot.heel_x),
  }


def _resolve_pose(urdf: Urdf, nominal_pose, warnings: list) -> dict:
  """Checks the caller's joint values (unknown joints are an error, odd ones a warning)."""
  values = dict(nominal_pose or {})
  for name, v in values.items():
    if name not in urdf.joints:
      raise UrdfError(f"{urdf.path}: nominal_pose names joint {name!r}, which the URDF does "
                      "not have")
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
      raise UrdfError(f"{urdf.path}: nominal_pose {name!r} = {v!r} is not a finite number")
    j = urdf.joints[name]
    if j.kind not in _MOVABLE:
      warnings.append(f"nominal_pose: joint {name!r} is {j.kind}; its value is ignored")
    elif not _within_limits(urdf, name, v):
      warnings.append(f"nominal_pose: {name!r} = {v:g} lies outside its limits "
                      f"[{j.lower:g}, {j.upper:g}]")
  return values


def figures_from_urdf(path, *, name: str | None = None, nominal_pose=None) -> tuple[dict, list]:
  """The sagittal segment figures of a URDF, in the schema of ../shared/robot-data/*.json.

  Args:
    path: the URDF file (xacro must already be expanded).
    name: the robot's name for the `robot` field; defaults to the URDF's <robot name>.
    nominal_pose: the pose the segments are lumped at: a dict {joint: value} (other joints
      0), None for the zero pose, or 'arms_down' for the zero pose with each arm's first
      joints turned so the arm hangs down (see arms_down_pose).  The legs must be straight.

  Returns:
    (figures, warnings): the figures dict and a list of one-line warnings about everything
    the URDF left open (fallbacks, ignored elements, skipped joints, a backward root frame).

  Raises:
    UrdfError: the file is missing, not XML, not a URDF or not a tree, or has no two legs of
      hip, knee and ankle pitch, or a negative mass or inertia.
  """
  urdf, warnings = parse_urdf(path)
  mimics = sorted(j.name for j in urdf.joints.values() if j.mimic is not None)
  if mimics:
    warnings.append(f"{len(mimics)} mimic joint(s) locked at multiplier x leader + offset: "
                    f"{', '.join(mimics[:6])}{', ...' if len(mimics) > 6 else ''}")
  arms_down = isinstance(nominal_pose, str)
  if arms_down and nominal_pose != "arms_down":
    raise UrdfError(f"{urdf.path}: nominal_pose must be a dict, None or 'arms_down', got "
                    f"{nominal_pose!r}")
  values = {} if arms_down else _resolve_pose(urdf, nominal_pose, warnings)

  # Legs at the nominal pose first: they tell which way the robot faces.
  base = np.eye(4)
  q = joint_angles(urdf, values)
  legs = find_legs(urdf, forward_kinematics(urdf, q))
  if faces_backward(urdf, forward_kinematics(urdf, q), legs, warnings):
    base = homogeneous(rpy_matrix((0.0, 0.0, math.pi)), (0.0, 0.0, 0.0))
    warnings.append(f"the root frame {urdf.root!r} faces backward (knees flex forward about "
                    "its y): figures are given in that frame turned 180 deg about z")
  if arms_down:
    values = arms_down_pose(urdf, q, base)
    q = joint_angles(urdf, values)
  nominal = forward_kinematics(urdf, q, base)
  zero = forward_kinematics(urdf, joint_angles(urdf, {}), base)
  legs = find_legs(urdf, nominal)
  skel = find_skeleton(urdf, nominal, warnings, legs)
  for leg in legs.values():
    if leg.locked_pitch:
      warnings.append(f"leg {leg.side}: joint(s) about y below the ankle locked in the foot: "
                      f"{', '.join(leg.locked_pitch)}")
    if leg.locked_leg:
      warnings.append(f"leg {leg.side}: {len(leg.locked_leg) + 3} joints about y between hip "
                      f"and ankle; kept hip {leg.hip!r}, knee {leg.knee!r}, ankle {leg.ankle!r}"
                      f", locked {', '.join(repr(j) for j in leg.locked_leg)} (passive or "
                      "coupled joints the URDF does not mark)")
    if abs(nominal.joint_pos[leg.hip][0] - nominal.joint_pos[leg.ankle][0]) > 0.1 * abs(
        nominal.joint_pos[leg.hip][2] - nominal.joint_pos[leg.ankle][2]):
      warnings.append(f"leg {leg.side} is not straight at the nominal pose")
  kept = [j for leg in legs.values() for j in (leg.hip, leg.knee, leg.ankle)]
  kept += [j for a in skel.arms.values() for j in (a.shoulder, a.elbow) if j]
  kept += [skel.torso] if skel.torso else []
  no_range = [j for j in kept if urdf.joints[j].kind == "revolute"
              and urdf.joints[j].lower == urdf.joints[j].upper]
  if no_range:
    warnings.append(f"joint(s) {', '.join(repr(j) for j in no_range)}: <limit> gives no lower "
                    "and upper (or equal ones): taken as unlimited (no hardware stop)")
  feet = {s: foot_figures(urdf, nominal, legs[s], warnings) for s in SIDES}
  figures = _assemble(urdf, name, values, zero, nominal, skel, feet, warnings)
  return figures, warnings


def _assemble(urdf, name, values, zero, nominal, skel, feet, warnings) -> dict:
  """All the figure blocks, keys in robot-data's order."""
  legs, arms = skel.legs, skel.arms
  all_links = subtree_links(urdf, urdf.root)
  body = _lump(urdf, nominal, all_links)
  body_zero = _lump(urdf, zero, all_links)
  sole = feet["L"].sole_z
  top = max([nominal.link[n][2, 3] for n in all_links] +
            [hi[2] for _, _, hi in _primitives(urdf, nominal, all_links)])
  geometry = {s: _leg_geometry(nominal, legs[s], feet[s]) for s in SIDES}
  for key in ("hip_to_knee_m", "knee_to_ankle_m", "ankle_height_above_sole_m",
              "heel_from_ankle_x_m", "toe_from_ankle_x_m", "foot_width_m"):
    if abs(geometry["L"][key] - geometry["R"][key]) > 1e-3:
      warnings.append(f"legs are not mirror images: {key} L {geometry['L'][key]:g}, "
                      f"R {geometry['R'][key]:g}")
  g = geometry["L"]
  hip_pos = {s: nominal.joint_pos[legs[s].hip] for s in SIDES}
  knee_pos = {s: nominal.joint_pos[legs[s].knee] for s in SIDES}

  joints = {role: {s: _joint_entry(urdf, zero, nominal, getattr(legs[s], attr)) for s in SIDES}
            for role, attr in (("hip_pitch", "hip"), ("knee_pitch", "knee"),
                               ("ankle_pitch", "ankle"))}
  joints["torso_pitch"] = None if skel.torso is None else _joint_entry(
      urdf, zero, nominal, skel.torso, skel.torso_reversed)
  joints["shoulder_pitch"] = None if not arms else {
      s: _joint_entry(urdf, zero, nominal, arms[s].shoulder) for s in SIDES}
  joints["elbow_pitch"] = None if not arms or not all(a.elbow for a in arms.values()) else {
      s: _joint_entry(urdf, zero, nominal, arms[s].elbow) for s in SIDES}
  kept = {j for leg in legs.values() for j in (leg.hip, leg.knee, leg.ankle)}
  kept |= {j for a in arms.values() for j in (a.shoulder, a.elbow) if j}
  kept |= {skel.torso} if skel.torso else set()
  locked = sorted(j for j in subtree_joints(urdf, urdf.root)
                  if urdf.joints[j].kind in _MOVABLE and j not in kept)

  digest = hashlib.sha256(urdf.path.read_bytes()).hexdigest()
  root_text = urdf.root + (" (turned 180 deg about z: it faces backward)"
                           if nominal.link[urdf.root][0, 0] < 0 else "")
  return {
      "robot": name or urdf.name,
      "source": {"path": str(urdf.path), "file": urdf.path.name, "sha256": digest,
                 "urdf_robot_name": urdf.name, "reader": "jaxwalk.assembly.urdf.figures_from_urdf"},
      "conventions": CONVENTIONS,
      "recommended_segment_set": "segments_model_A_nominal_pose",
      "total_mass_kg": _clean(body.mass),
      "total_mass_all_links_in_file_kg": _clean(sum(_mass(l) for l in urdf.links.values())),
      "n_links_with_mass": sum(_mass(urdf.links[n]) > 0 for n in all_links),
      "standing_height_m": {
          "value": _clean(top - sole),
          "method": "highest link frame or collision primitive at the nominal pose minus sole "
                    "z (meshes are not read)"},
      "hip": {
          "hip_pitch_joint_in_root_frame_m": {s: _vec(hip_pos[s]) for s in SIDES},
          "root_frame": root_text,
          "hip_pitch_joint_origin_spacing_y_m": _clean(hip_pos["L"][1] - hip_pos["R"][1]),
          "leg_line_spacing_y_m": _clean(knee_pos["L"][1] - knee_pos["R"][1]),
          "leg_line_spacing_note": "lateral distance between the left and right knee joint "
                                   "origins",
          "legs_branch_link": skel.hips_parent,
          "legs_branch_link_height_above_sole_m":
              _clean(nominal.link[skel.hips_parent][2, 3] - sole)},
      "leg_summary": {k: g[k] for k in (
          "hip_to_knee_m", "knee_to_ankle_m", "ankle_height_above_sole_m",
          "hip_pitch_axis_height_above_sole_m", "root_frame_height_above_sole_m",
          "foot_length_m", "heel_from_ankle_x_m", "toe_from_ankle_x_m", "foot_width_m")},
      "leg_geometry_per_side": geometry,
      "joints": joints,
      "other_movable_joints_locked_at_nominal_pose": locked,
      "locked_joints_world_axis_nominal_pose": {j: _vec(nominal.joint_axis[j]) for j in locked},
      "arm_lengths_nominal_pose": {s: _arm_lengths(nominal, arms[s]) for s in arms},
      "whole_body_com": {
          "zero_pose_root_frame_m": _vec(body_zero.com),
          "zero_pose_height_above_sole_m": _clean(body_zero.com[2] - sole),
          "nominal_pose_root_frame_m": _vec(body.com),
          "nominal_pose_height_above_sole_m": _clean(body.com[2] - sole)},
      "sole_z_in_root_frame_m": _clean(sole),
      "segments_model_A_zero_pose": _segments(urdf, zero, skel, _feet_at(urdf, zero, legs),
                                              "A", []),
      "segments_model_A_nominal_pose": _segments(urdf, nominal, skel, feet, "A", warnings),
      "segments_model_B_nominal_pose": _segments(urdf, nominal, skel, feet, "B", warnings),
      "nominal_pose": {"joint_values_rad": {k: _clean(v) for k, v in sorted(values.items())},
                       "note": "joints not listed are 0 (mimic joints follow their leader)"},
  }


def _feet_at(urdf: Urdf, pose: Pose, legs: dict) -> dict:
  """Feet at another pose (the zero pose), warnings dropped: the nominal ones were given."""
  return {s: foot_figures(urdf, pose, legs[s], []) for s in SIDES}


def _arm_lengths(pose: Pose, arm: Arm) -> dict:
  """Shoulder-to-elbow and elbow-to-wrist distances (3-D) at the nominal pose."""
  shoulder = pose.joint_pos[arm.shoulder]
  out = {"shoulder_to_elbow_m": None, "elbow_to_wrist_m": None, "wrist_joint": arm.wrist}
  if arm.elbow:
    elbow = pose.joint_pos[arm.elbow]
    out["shoulder_to_elbow_m"] = _clean(np.linalg.norm(elbow - shoulder))
    if arm.wrist:
      out["elbow_to_wrist_m"] = _clean(np.linalg.norm(pose.joint_pos[arm.wrist] - elbow))
  return out
