"""Exit 0 when MuJoCo can render offscreen here (used by the Makefile's set-up).

Not a jaxwalk command: a probe of the machine for the Makefile's set-up, run before jaxwalk is
installed.
"""
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")
try:
  import mujoco
  m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1' type='sphere'/></worldbody></mujoco>")
  r = mujoco.Renderer(m, 32, 32)
  r.update_scene(mujoco.MjData(m))
  r.render()
  r.close()
except Exception as e:  # noqa: BLE001
  print(f"offscreen rendering unavailable ({type(e).__name__}: {e})", file=sys.stderr)
  sys.exit(1)
