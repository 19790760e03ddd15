"""jaxwalk: batch optimization of Geyer-Herr muscle-reflex walking controllers in MJX."""

import os as _os

# MuJoCo picks its OpenGL backend once, at import: headless EGL unless the user chose.
_os.environ.setdefault("MUJOCO_GL", "egl")


def _quiet_mjx_import():
  # mujoco.mjx prints "Failed to import warp" on every import when the optional warp
  # backend is absent; jaxwalk never uses it, so that line is only noise on stdout.
  import contextlib
  import io
  with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401


_quiet_mjx_import()

__version__ = "0.1.0"
