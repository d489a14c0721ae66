"""The plant port: what the controller asks of the simulated robot, once per 2 ms tick.

Theory of operation
-------------------
A plant is the mechanical robot: six joints and a Robotiq Hand-E. The controller owns all
robot logic (modes, motion planning, registers); each tick it hands the plant a joint
setpoint and a gripper goal, advances it by exactly one controller period, and reads back
what the robot did::

    plant.set_joint_target(q, qd, qdd)        # the setpoint for the END of this tick
    plant.set_gripper_target(width, speed, force)
    plant.step_tick()                          # exactly tick_s (2 ms) of robot time
    plant.joint_positions(), plant.gripper(), plant.arm_collisions(), ...

Invariants every implementation keeps:

* Time advances only in :meth:`Plant.step_tick`, by ``tick_s``; nothing reads a clock.
* A joint setpoint is valid for one tick. If none arrives before the next ``step_tick`` the
  plant holds the last commanded position with zero velocity.
* A gripper goal persists until replaced: the fingers travel towards ``width_m`` at
  ``speed_m_s`` (rate of change of the opening) and push with at most ``force_n`` newtons.
* Poses are in the UR base frame (metres, quaternions ``w, x, y, z``).
* Units are SI; joint vectors have six entries in UR order (base .. wrist 3).

Hand-E conventions (Robotiq manual; protocol-primary-dashboard-gripper.md section 3.6): the
opening ``width_m`` is the distance between the finger pads, 0.050 m fully open and 0 m
closed. Each finger travels 25 mm.

Implementations: :class:`rtde_emu.physics.mujoco_plant.MujocoPlant` (the real simulation) and
:class:`rtde_emu.physics.kinematic_plant.KinematicPlant` (ideal tracking, for fast tests).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ARM_JOINT_NAMES",
    "FINGER_JOINT_NAMES",
    "HANDE_FORCE_MAX_N",
    "HANDE_FORCE_MIN_N",
    "HANDE_SPEED_MAX_M_S",
    "HANDE_SPEED_MIN_M_S",
    "HANDE_STROKE_M",
    "HANDE_TCP_Z_M",
    "GripperReading",
    "JointValues",
    "PhysicsError",
    "Plant",
    "as_joint_vector",
]

ARM_JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
"""UR's joint names, as in UR's own robot descriptions and in the generated arm models
(physics/arm_model.py)."""

FINGER_JOINT_NAMES: tuple[str, str] = ("hande_left_finger_joint", "hande_right_finger_joint")
"""Hand-E slide joints: finger closure from the open stop, 0 (open) .. 0.025 m (closed)."""

HANDE_STROKE_M = 0.050
"""Hand-E opening when fully open; each finger travels half of it."""

HANDE_TCP_Z_M = 0.150
"""Fingertip centre (site ``tcp``) along tool0 z: 13.9 mm coupling + housing + fingers."""

HANDE_FORCE_MIN_N = 20.0
HANDE_FORCE_MAX_N = 185.0
HANDE_SPEED_MIN_M_S = 0.020
HANDE_SPEED_MAX_M_S = 0.150


JointValues = Sequence[float] | NDArray[np.float64]
"""Six joint values (rad, rad/s or rad/s^2), as a sequence or a numpy vector."""


class PhysicsError(RuntimeError):
    """The physics cannot go on: bad model, bad timestep, or a MuJoCo warning during a tick."""


class GripperReading(NamedTuple):
    """What the Hand-E fingers did during the last tick (a named tuple: the plant makes one
    every tick, and a tuple is made in a fraction of a frozen dataclass's time).

    Attributes:
        width_m: distance between the finger pads, 0 (closed) .. 0.050 m (open).
        velocity_m_s: rate of change of ``width_m``; negative while closing.
        force_n: force the fingers press with (mean over the two fingers), N.
        blocked: a contact stopped the fingers short of the requested width and they now
            push at the force limit (Robotiq "object detected").
    """

    width_m: float
    velocity_m_s: float
    force_n: float
    blocked: bool


@runtime_checkable
class Plant(Protocol):
    """The simulated robot, as the controller drives it (see the module docstring)."""

    tick_s: float

    def reset(self, q: JointValues, *, gripper_width_m: float | None = None) -> None:
        """Put the arm at rest at ``q`` and the fingers at ``gripper_width_m`` (None: open).

        Objects return to their initial poses. The joint target becomes ``q``.
        """
        ...

    def set_joint_target(self, q: JointValues, qd: JointValues, qdd: JointValues) -> None:
        """Setpoint (rad, rad/s, rad/s^2) the joints must be at when the next tick ends."""
        ...

    def set_gripper_target(self, width_m: float, speed_m_s: float, force_n: float) -> None:
        """Move the fingers towards opening ``width_m`` at ``speed_m_s``, force <= ``force_n``."""
        ...

    def seek_contact(self) -> None:
        """The coming tick belongs to a task that seeks contact (force mode, freedrive): a
        plant that steps free space in fewer physics steps takes its full steps in it."""
        ...

    def step_tick(self) -> None:
        """Advance exactly one controller period (``tick_s``)."""
        ...

    def joint_state(
        self,
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Actual joint angles (rad), speeds (rad/s) and motor torques (Nm) as tuples of six.

        The same values as :meth:`joint_positions`, :meth:`joint_velocities` and
        :meth:`joint_torques`, in the form a snapshot stores them.
        """
        ...

    def joint_positions(self) -> NDArray[np.float64]:
        """Actual joint angles q (6), rad."""
        ...

    def joint_velocities(self) -> NDArray[np.float64]:
        """Actual joint speeds qd (6), rad/s."""
        ...

    def joint_torques(self) -> NDArray[np.float64]:
        """Motor torques (6), Nm: the drive output, gravity compensation included."""
        ...

    def gripper(self) -> GripperReading:
        """The Hand-E fingers after the last tick."""
        ...

    def flange_pose(self) -> NDArray[np.float64]:
        """4x4 transform of tool0 (the flange) in the base frame."""
        ...

    def arm_collisions(self) -> list[tuple[str, str]]:
        """Body pairs in contact that a real robot would feel as a collision.

        Arm links and the gripper against the environment, objects or each other. Not
        reported: finger pads on objects (that is grasping) and adjacent links. Each pair is
        ``(robot body, other body)``, sorted, without duplicates.
        """
        ...

    def body_poses(self) -> dict[str, tuple[float, ...]]:
        """Free objects by name: ``(x, y, z, qw, qx, qy, qz)`` in the base frame."""
        ...

    def tcp_wrench(self) -> NDArray[np.float64]:
        """External wrench on the tool, ``(Fx, Fy, Fz, Tx, Ty, Tz)`` in N and Nm.

        What the flange force/torque sensor of an e-series arm measures, payload compensated
        for the gripper itself: the contact forces the world exerts on the Hand-E (fingers
        included, so a held object's weight shows), in the base frame, torques about the TCP.
        """
        ...


def as_joint_vector(values: JointValues, what: str) -> NDArray[np.float64]:
    """Return ``values`` as a finite float vector of six joint values.

    Raises:
        ValueError: not six entries, or a NaN / infinity among them.
    """
    if (  # the controller's own vectors: one check and a copy (a float sum: ~1 us less)
        type(values) is np.ndarray
        and values.shape == (6,)
        and values.dtype == np.float64
        and math.isfinite(sum(values.tolist()))
    ):
        return values.copy()
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.shape != (6,):
        raise ValueError(f"{what} needs 6 joint values, got {v.shape[0]}")
    if not math.isfinite(v.sum()):  # noqa: SIM102 - the cheap test first (NaN, inf: sum not finite)
        if not np.isfinite(v).all():
            raise ValueError(f"{what} is not finite: {v.tolist()}")
    return v.copy()
