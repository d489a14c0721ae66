"""Motion planning for movej, movel, movep, stopj and stopl on top of Ruckig.

Theory of operation
-------------------
Every move is a geometric path plus a one-dimensional time profile ``s(t)`` of the path
parameter, computed by Ruckig; the controller drives the result tick by tick through the
:class:`Motion` protocol. The modules, each with its part of the theory:

* ``motion``: the :class:`Motion` protocol, the setpoint type, :class:`MotionError`, the
  speed slider (``speed_scale`` scales time).
* ``profiles``: the profiles ``s(t)``: UR's trapezoids (``t > 0`` sets the duration), stops
  along the path that never run past the target.
* ``limits``: joint limits, the IK path check before a tool-space move, the jump check while
  it runs, and UR's controller texts the errors end with (C150, C191A2, C204A7).
* ``planned``: the motions planned as a whole, stepped tick by tick: :class:`JointMotion`
  (movej / stopj: the straight joint-space line, or a 6-DOF Ruckig trajectory) and
  :class:`LinearMotion` (movel / movep / stopl: the TCP pose along the path, IK at knots along it).
* ``planners``: planning them: UR's trapezoids within the joint limits, the straight TCP line
  and the slerp of the orientation, a tool-space path too fast for the joints slowed until it
  fits, the stops from a bare joint state.

movec (``rtde_emu.physics.circular``) runs a :class:`LinearMotion` on an arc; blended
sequences are ``rtde_emu.physics.blend``; streaming motions (speedj, servoj, ...) are
``rtde_emu.physics.servo``.
"""

from __future__ import annotations

from rtde_emu.physics.trajectory.limits import (
    JOINT_JUMP_FACTOR,
    JOINT_NAMES,
    MSG_JOINT_LIMITS,
    MSG_JOINT_SPEED,
    MSG_SINGULARITY,
    SAFETY_SPEED_MARGIN,
    beyond_limits,
    check_joint_limits,
    jump_error,
    safety_speed_limits,
)
from rtde_emu.physics.trajectory.motion import (
    TICK,
    JointSpeedError,
    Motion,
    MotionError,
    Setpoint,
    Vec,
)
from rtde_emu.physics.trajectory.planned import JointMotion, LinearMotion
from rtde_emu.physics.trajectory.planners import (
    ROTATION_SPEED_RATIO,
    plan_movej,
    plan_movel,
    plan_movep,
    plan_stop,
    plan_stopl,
)

__all__ = [
    "JOINT_JUMP_FACTOR",
    "JOINT_NAMES",
    "MSG_JOINT_LIMITS",
    "MSG_JOINT_SPEED",
    "MSG_SINGULARITY",
    "ROTATION_SPEED_RATIO",
    "SAFETY_SPEED_MARGIN",
    "TICK",
    "JointMotion",
    "JointSpeedError",
    "LinearMotion",
    "Motion",
    "MotionError",
    "Setpoint",
    "Vec",
    "beyond_limits",
    "check_joint_limits",
    "jump_error",
    "plan_movej",
    "plan_movel",
    "plan_movep",
    "plan_stop",
    "plan_stopl",
    "safety_speed_limits",
]
