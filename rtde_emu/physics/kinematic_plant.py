"""An ideal robot without MuJoCo: joints follow the setpoint exactly, fingers never meet anything.

Theory of operation
-------------------
For fast, deterministic tests of everything above the physics. After each tick the joints are
exactly at the setpoint (``q = q_T``, ``qd = qd_T``); without a new setpoint they hold.
The fingers move towards the requested opening at the requested speed and stop there; nothing
ever blocks them and they report no grip force.

Readings that need a body model are computed with UR's DH kinematics:

* ``joint_torques``: the static torque holding the arm against gravity, from the link masses
  and centres of mass of ur3e-parameters.md plus a 1.0 kg Hand-E (the masses of the MJCF model,
  so both plants agree on a static arm).
* ``arm_collisions``: the collision shapes of the MJCF model (cylinders, capsules and boxes of
  the links and the Hand-E), placed by the DH frames, against the table plane ``z = table_z``
  of the base frame (infinite). A shape reaching below it is reported as ``(body, "table")``
  with the MJCF body name. There is no self-collision check and there are no objects.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rtde_emu.physics.arm_model import dh_to_body, geometry_scales, wrist_1_drive
from rtde_emu.physics.kinematics import fk_frames
from rtde_emu.physics.plant import HANDE_STROKE_M, GripperReading, JointValues, as_joint_vector
from rtde_emu.physics.robots import UR3E, RobotModel
from rtde_emu.state import TICK_S

__all__ = ["HANDE_COM_M", "HANDE_MASS_KG", "LINK_COMS_M", "KinematicPlant"]

GRAVITY_M_S2 = 9.81

LINK_COMS_M: tuple[tuple[float, float, float], ...] = UR3E.link_coms
"""UR3e link centres of mass in their DH frames (UR's DH article, ur3e-parameters.md): the
fallback for an arm without its own."""

HANDE_MASS_KG = 1.0
HANDE_COM_M = (0.0, 0.0, 0.065)
"""The Hand-E of models/hande/hande.xml: its mass and centre of mass in the tool0 frame."""

# Collision shapes for the table check: the geoms of the arm physics/arm_model.py generates
# (and of hande.xml), each in its body's own frame. A body frame is its DH frame times a
# constant transform (the MJCF bodies use the Menagerie layout, DH frames UR's convention);
# _body_in_dh gives (DH frame index, rotation rows, translation) of that transform. Frame 6 is
# tool0, the Hand-E's frame. The sizes follow arm_model's: the UR3e's, scaled by
# arm_model.geometry_scales (sb, sw), lengths from the DH table.
_Point = tuple[float, float, float]
_Shape = tuple[str, _Point, _Point, float]
_BodyInDh = tuple[int, tuple[tuple[float, ...], ...], tuple[float, float, float]]
_IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _body_in_dh(model: RobotModel) -> dict[str, _BodyInDh]:
    out: dict[str, _BodyInDh] = {}
    rt = dh_to_body(model)
    for name, k in (("upper_arm_link", 2), ("forearm_link", 3), ("wrist_2_link", 5),
                    ("wrist_3_link", 6)):  # fmt: skip
        r, t = rt[k - 1]  # x_body = r x_dh + t, so the body in the DH frame is (r^T, -r^T t)
        rot = r.T
        trans = -rot @ t
        out[name] = (
            k,
            tuple(tuple(float(round(v, 12)) + 0.0 for v in row) for row in rot),
            (float(trans[0]), float(trans[1]), float(trans[2])),
        )
    out["tool0"] = (6, _IDENTITY, (0.0, 0.0, 0.0))
    return out


def _shapes(model: RobotModel) -> tuple[tuple[str, str, tuple[_Shape, ...]], ...]:
    """body name, frame (a key of _body_in_dh), shapes: ("cylinder" | "capsule", end a, end b,
    radius) or ("box", centre, half sizes, 0)."""
    sb, sw = geometry_scales(model)
    w1_lo, w1_hi = wrist_1_drive(model)
    l2, l3, d6 = -model.dh_a[1], -model.dh_a[2], model.dh_d[5]
    return (
        (
            "upper_arm_link",
            "upper_arm_link",
            (
                ("cylinder", (0.0, -0.055 * sb, 0.0), (0.0, 0.045 * sb, 0.0), 0.045 * sb),
                ("capsule", (0.0, 0.0, 0.05 * sb), (0.0, 0.0, l2 - 0.04855 * sb), 0.035 * sb),
                ("cylinder", (0.0, -0.05 * sb, l2), (0.0, 0.04 * sb, l2), 0.040 * sb),
            ),
        ),
        (
            "forearm_link",
            "forearm_link",
            (
                ("cylinder", (0.0, -0.033 * sb, 0.0), (0.0, 0.043 * sb, 0.0), 0.038 * sb),
                ("capsule", (0.0, 0.0, 0.045 * sb), (0.0, 0.0, l3 - 0.0382 * sb), 0.030 * sb),
                ("cylinder", (0.0, w1_lo, l3), (0.0, w1_hi, l3), 0.032 * sw),
            ),
        ),
        (
            "wrist_2_link",
            "wrist_2_link",
            (("cylinder", (0.0, 0.0, -0.025 * sw), (0.0, 0.0, 0.05 * sw), 0.032 * sw),),
        ),
        (
            "wrist_3_link",
            "wrist_3_link",
            (
                ("cylinder", (0.0, -0.032 * sw, 0.0), (0.0, 0.036 * sw, 0.0), 0.032 * sw),
                ("cylinder", (0.0, d6 - 0.029 * sw, 0.0), (0.0, d6, 0.0), 0.0315 * sw),
            ),
        ),
        ("wrist_3_link", "tool0", (("box", (0.049, 0.0, 0.011), (0.0125, 0.018, 0.011), 0.0),)),
        (
            "hande_body",
            "tool0",
            (
                ("cylinder", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0139), 0.0375),
                ("box", (0.0, 0.0, 0.05945), (0.0325, 0.0425, 0.04555), 0.0),
            ),
        ),
    )


# one box per finger (plate and pad), in the Hand-E frame, for an open gripper
_FINGER_BOX_CENTRE_Y = 0.030
_FINGER_BOX_CENTRE_Z = 0.1275
_FINGER_BOX_HALF = (0.0105, 0.005, 0.0225)


class KinematicPlant:
    """Ideal-tracking plant (see the module docstring).

    Args:
        model: the arm's DH description.
        tick_s: controller period.
        table_z: height of the table plane in the base frame; ``None`` for no table.
    """

    def __init__(
        self,
        model: RobotModel = UR3E,
        *,
        tick_s: float = TICK_S,
        table_z: float | None = 0.0,
    ) -> None:
        self.model = model
        self._body_in_dh = _body_in_dh(model)
        self._shapes = _shapes(model)
        self.tick_s = float(tick_s)
        self.table_z = table_z
        self._q = np.zeros(6)
        self._qd = np.zeros(6)
        self._q_t = np.zeros(6)
        self._qd_t = np.zeros(6)
        self._width = HANDE_STROKE_M
        self._width_v = 0.0
        self._width_goal = HANDE_STROKE_M
        self._width_speed = 0.0
        self._frames: list[NDArray[np.float64]] | None = None

    def reset(self, q: JointValues, *, gripper_width_m: float | None = None) -> None:
        """Arm at rest at ``q``, fingers at ``gripper_width_m`` (None: open).

        Raises:
            ValueError: ``q`` is not six finite values within the joint ranges.
        """
        qv = as_joint_vector(q, "reset q")
        lo, hi = np.array(self.model.q_min), np.array(self.model.q_max)
        if self.model.wrist3_unlimited:
            lo[5], hi[5] = -np.inf, np.inf
        if np.any(qv < lo - 1e-9) or np.any(qv > hi + 1e-9):
            raise ValueError(f"reset q outside the joint ranges: {qv.tolist()}")
        self._q = qv
        self._qd = np.zeros(6)
        self._q_t = self._q.copy()
        self._qd_t = np.zeros(6)
        w = HANDE_STROKE_M if gripper_width_m is None else float(gripper_width_m)
        self._width = min(max(w, 0.0), HANDE_STROKE_M)
        self._width_goal = self._width
        self._width_v = 0.0
        self._frames = None

    def set_joint_target(self, q: JointValues, qd: JointValues, qdd: JointValues) -> None:
        self._q_t = as_joint_vector(q, "target q")
        self._qd_t = as_joint_vector(qd, "target qd")
        as_joint_vector(qdd, "target qdd")

    def seek_contact(self) -> None:
        """Nothing to do: this plant has no contacts and steps every tick the same way."""

    def set_gripper_target(self, width_m: float, speed_m_s: float, force_n: float) -> None:
        width, speed, force = float(width_m), float(speed_m_s), float(force_n)
        if not all(math.isfinite(v) for v in (width, speed, force)) or speed < 0 or force < 0:
            raise ValueError(f"bad gripper target {width_m!r}, {speed_m_s!r}, {force_n!r}")
        self._width_goal = min(max(width, 0.0), HANDE_STROKE_M)
        self._width_speed = speed

    def step_tick(self) -> None:
        self._q = self._q_t.copy()
        self._qd = self._qd_t.copy()
        self._qd_t = np.zeros(6)
        self._frames = None
        step = self._width_speed * self.tick_s
        delta = self._width_goal - self._width
        if abs(delta) <= step:
            self._width_v = delta / self.tick_s if delta else 0.0
            self._width = self._width_goal
        else:
            self._width_v = math.copysign(self._width_speed, delta)
            self._width += math.copysign(step, delta)

    def joint_state(
        self,
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        return (
            tuple(self._q.tolist()),
            tuple(self._qd.tolist()),
            tuple(self.joint_torques().tolist()),
        )

    def joint_positions(self) -> NDArray[np.float64]:
        return self._q.copy()

    def joint_velocities(self) -> NDArray[np.float64]:
        return self._qd.copy()

    def joint_torques(self) -> NDArray[np.float64]:
        """Static gravity torques at the current joint angles, Nm (what the motors hold)."""
        frames = self._dh_frames()
        masses = np.array([*self.model.link_masses, HANDE_MASS_KG])
        links = np.array([0, 1, 2, 3, 4, 5, 5])  # the Hand-E rides on link 6
        local = np.array([*(self.model.link_coms or LINK_COMS_M), HANDE_COM_M])
        coms = np.array(
            [
                frames[min(i + 1, 6)][:3, :3] @ local[i] + frames[min(i + 1, 6)][:3, 3]
                for i in range(7)
            ]
        )
        tau = np.zeros(6)
        for j in range(6):
            axis = frames[j][:3, 2]
            r = coms[links >= j] - frames[j][:3, 3]
            m = masses[links >= j]
            # axis . (r x m g) with g = (0, 0, -G): m G (a_y r_x - a_x r_y)
            tau[j] = -float(np.sum(m * GRAVITY_M_S2 * (axis[1] * r[:, 0] - axis[0] * r[:, 1])))
        return tau

    def gripper(self) -> GripperReading:
        return GripperReading(
            width_m=self._width, velocity_m_s=self._width_v, force_n=0.0, blocked=False
        )

    def flange_pose(self) -> NDArray[np.float64]:
        return self._dh_frames()[6].copy()

    def arm_collisions(self) -> list[tuple[str, str]]:
        if self.table_z is None:
            return []
        frames = self._dh_frames()
        poses = {name: _body_pose(frames, spec) for name, spec in self._body_in_dh.items()}
        hits: set[str] = set()
        for name, frame, shapes in self._shapes:
            pose = poses[frame]
            if any(_lowest_z(pose, *shape) < self.table_z for shape in shapes):
                hits.add(name)
        closure = (HANDE_STROKE_M - self._width) / 2.0
        y = _FINGER_BOX_CENTRE_Y - closure
        hand = poses["tool0"]
        for name, side in (("hande_left_finger", 1.0), ("hande_right_finger", -1.0)):
            centre = (0.0, side * y, _FINGER_BOX_CENTRE_Z)
            if _lowest_z(hand, "box", centre, _FINGER_BOX_HALF, 0.0) < self.table_z:
                hits.add(name)
        return sorted((name, "table") for name in hits)

    def body_poses(self) -> dict[str, tuple[float, ...]]:
        return {}

    def tcp_wrench(self) -> NDArray[np.float64]:
        """Always zero: nothing touches the ideal robot's tool."""
        return np.zeros(6)

    def _dh_frames(self) -> list[NDArray[np.float64]]:
        if self._frames is None:
            self._frames = [np.eye(4), *fk_frames(self.model, self._q.tolist())]
        return self._frames


def _body_pose(
    frames: list[NDArray[np.float64]],
    spec: tuple[int, tuple[tuple[float, ...], ...], tuple[float, float, float]],
) -> NDArray[np.float64]:
    k, rot, offset = spec
    local = np.eye(4)
    local[:3, :3] = np.array(rot)
    local[:3, 3] = offset
    return frames[k] @ local


def _lowest_z(pose: NDArray[np.float64], kind: str, a: _Point, b: _Point, r: float) -> float:
    """Lowest height (base z) of one collision shape placed by the body ``pose``."""
    rot, origin = pose[:3, :3], pose[:3, 3]
    if kind == "box":
        return float(rot[2] @ np.array(a) + origin[2] - np.abs(rot[2]) @ np.array(b))
    za = float(rot[2] @ np.array(a) + origin[2])
    zb = float(rot[2] @ np.array(b) + origin[2])
    if kind == "capsule":
        return min(za, zb) - r
    axis = rot @ (np.array(b) - np.array(a))
    cos_z = float(axis[2] / np.linalg.norm(axis))
    return min(za, zb) - r * math.sqrt(max(0.0, 1.0 - cos_z * cos_z))
