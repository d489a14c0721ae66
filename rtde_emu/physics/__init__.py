"""Physics layer: kinematics, trajectory planning and the MuJoCo plant.

Imports only :mod:`rtde_emu.state` from the package; never protocol, script or controller.
"""
