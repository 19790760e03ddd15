"""Offscreen pictures of a recorded walk with MuJoCo's renderer: frames, strips and MP4s.

Rendering needs an OpenGL context without a display.  MuJoCo reads MUJOCO_GL once, when
it is first imported; jaxwalk/__init__.py defaults it to EGL (Mesa's software EGL works on
a machine without a GPU).  Set MUJOCO_GL=osmesa before starting Python to use OSMesa.
"""

from __future__ import annotations

import os
import pathlib
import warnings

import numpy as np

def _renderer(mj_model, height, width):
  import mujoco
  try:
    return mujoco.Renderer(mj_model, height=height, width=width)
  except Exception as e:  # noqa: BLE001 -- report any backend failure in one line
    raise RuntimeError(f"offscreen rendering with MUJOCO_GL={os.environ.get('MUJOCO_GL')} "
                       f"failed: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None


def frames(robot, qpos: np.ndarray, *, width=640, height=360, camera="side"):
  """Render each row of qpos (T, nq) with the tracking side camera.  Yields RGB arrays."""
  import mujoco
  m = robot.mj_model
  d = mujoco.MjData(m)
  r = _renderer(m, height, width)
  try:
    for q in qpos:
      d.qpos[:] = q
      mujoco.mj_forward(m, d)
      r.update_scene(d, camera=camera)
      yield r.render().copy()
  finally:
    r.close()


def strip(robot, qpos: np.ndarray, path, *, width=320, height=360) -> pathlib.Path:
  """One PNG with the given poses side by side."""
  import imageio.v3 as iio
  images = list(frames(robot, qpos, width=width, height=height))
  path = pathlib.Path(path)
  path.parent.mkdir(parents=True, exist_ok=True)
  iio.imwrite(path, np.concatenate(images, axis=1))
  return path


def video(robot, qpos: np.ndarray, sample_dt: float, path, *, fps=30, width=640, height=360,
          max_seconds: float | None = None) -> pathlib.Path:
  """An MP4 of the walk in real time (qpos sampled every sample_dt seconds)."""
  import imageio.v2 as iio2
  stride = max(1, int(round(1.0 / (fps * sample_dt))))
  rows = qpos[::stride]
  if max_seconds is not None:
    rows = rows[: int(max_seconds * fps)]
  path = pathlib.Path(path)
  path.parent.mkdir(parents=True, exist_ok=True)
  # imageio-ffmpeg starts ffmpeg with fork/exec; the child only execs ffmpeg and never
  # touches JAX, so Python's warning about forking a multithreaded process does not apply.
  with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning)
    with iio2.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as w:
      for img in frames(robot, rows, width=width, height=height):
        w.append_data(img)
  return path
