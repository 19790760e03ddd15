"""Whether an MJCF's visual shapes join up: every body's geometry and its parent's both reach
the joint that connects them (issue 17, item 7).  Shared by the tests of the bundled and the
imported robots."""

import mujoco
import numpy as np


def _signed_distance(model, data, g: int, point) -> float:
  """Distance from `point` to geom g's surface, negative inside (sphere, capsule, box)."""
  pos, rot, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
  local = rot.T @ (np.asarray(point) - pos)
  kind = model.geom_type[g]
  if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
    return float(np.linalg.norm(local) - size[0])
  if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
    z = np.clip(local[2], -size[1], size[1])
    return float(np.linalg.norm(local - np.array([0.0, 0.0, z])) - size[0])
  if kind == mujoco.mjtGeom.mjGEOM_BOX:
    q = np.abs(local) - size
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0))
  raise ValueError(f"geom {model.geom(g).name}: type {kind} not checked")


def visual_gaps(model) -> dict:
  """body -> (gap to the parent's shapes, gap to its own) at its joint [m], at qpos0;
  a gap <= 0 means the shapes reach the joint.  Bodies without shapes count as infinite."""
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  shapes = {}
  for g in range(model.ngeom):
    shapes.setdefault(int(model.geom_bodyid[g]), []).append(g)
  out = {}
  for b in range(1, model.nbody):
    parent = int(model.body_parentid[b])
    if parent == 0:
      continue
    anchor = data.xpos[b]
    gap = lambda body: min((_signed_distance(model, data, g, anchor) for g in shapes.get(body, [])),
                           default=np.inf)
    out[model.body(b).name] = (gap(parent), gap(b))
  return out


def disjoint(model, tol: float = 1e-6) -> list:
  """The bodies whose shapes or whose parent's shapes miss their joint, with the gaps."""
  return [f"{name}: parent {a:.4g} m, own {b:.4g} m" for name, (a, b) in visual_gaps(model).items()
          if a > tol or b > tol]
