"""jaxwalk: batch optimization of Geyer-Herr muscle-reflex walking controllers.

Layers, each importing only those listed before it: ``model`` (the equations),
``assembly`` (building a robot from its data), ``sim`` (engines, the walker step, rollout),
``analysis`` (gait analysis, reports, rendering), ``search`` (CMA-ES, runs, sweeps), and
``cli`` on top.  Importing the package loads none of them.
"""

import os as _os

# MuJoCo picks its OpenGL backend once, at import: headless EGL unless the user chose.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
