"""Importing this module imports MuJoCo without a GL platform: for processes that never render.

MuJoCo opens a GL platform library (GLFW by default) when it is first imported, a tenth of the
emulator's start-up. The emulator's own process never draws (the render worker does, started
with ``MUJOCO_GL`` set: server/camera.py), so its entry point (``rtde_emu/__main__.py``)
imports this module before anything else imports MuJoCo. A library user's process, which may
render with MuJoCo itself, is left alone: nothing else imports this module. ``MUJOCO_GL`` is set
for the import only, so child processes see the user's environment unchanged, and a value the
user set is kept.
"""

import os
import sys

if "mujoco" not in sys.modules and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "disable"
    try:
        import mujoco  # noqa: F401
    finally:
        del os.environ["MUJOCO_GL"]
