"""jaxwalk: batch optimization of Geyer-Herr muscle-reflex walking controllers in MJX."""

import os as _os

# MuJoCo picks its OpenGL backend once, at import: headless EGL unless the user chose.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
