"""Physics layer: kinematics, trajectory planning and the MuJoCo plant.

Imports only :mod:`rtde_emu.state` from the package; never protocol, script or controller.
"""

import os as _os
import sys as _sys

if "mujoco" not in _sys.modules and "MUJOCO_GL" not in _os.environ:
    # MuJoCo opens a GL platform library (GLFW by default) at import, a tenth of the
    # emulator's start-up. Only the render worker draws, and it is started with MUJOCO_GL set
    # (server/camera.py); elsewhere the import goes without GL. The variable is set for the
    # import only, so that child processes see the user's environment unchanged.
    _os.environ["MUJOCO_GL"] = "disable"
    try:
        import mujoco  # noqa: F401
    finally:
        del _os.environ["MUJOCO_GL"]
