"""The MuJoCo plant's readings of its joints, fingers, contacts and free bodies.

:class:`PlantReadings` is the base class of :class:`rtde_emu.physics.mujoco_plant.MujocoPlant`
(and itself a :class:`~rtde_emu.physics.mujoco_sensing.ToolSensing`, the tool's readings): the
arm's joint positions, speeds and motor torques, the Hand-E's opening, speed, force and
``blocked`` (mujoco_plant's docstring, *Gripper*), the contacts that count as the arm's
collisions, the free bodies' poses and the raw simulation state. The cached readings are
computed once per stepped tick (the plant's cache, keyed by its tick generation). The plant
sets every attribute declared below (its ``__init__``, ``reset`` and gripper commands); these
methods only read them.
"""

from __future__ import annotations

from typing import cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from rtde_emu.physics.mujoco_lookup import _FINGER, _OBJECT, _ROBOT
from rtde_emu.physics.mujoco_sensing import ToolSensing, Vector
from rtde_emu.physics.plant import HANDE_STROKE_M, GripperReading
from rtde_emu.state import Vec6

__all__ = ["PlantReadings"]

_BLOCKED_FORCE_FRACTION = 0.9  # of the force limit
_BLOCKED_SPEED_M_S = 0.005  # a finger slower than this has stopped
_BLOCKED_SHORT_M = 0.001  # ... and is this far short of its goal


class PlantReadings(ToolSensing):
    """The joint, gripper, collision and body readings of a MuJoCo plant."""

    # set by MujocoPlant (see its __init__, reset and set_gripper_target)
    _aq: slice | NDArray[np.intp]
    _aa: slice | NDArray[np.intp]
    _fq: tuple[int, ...]
    _fv: tuple[int, ...]
    _fa: tuple[int, ...]
    _force: float
    _fin_goal: float
    _geom_class: list[int]
    _free_bodies: list[tuple[str, int]]
    _state_views: tuple[Vector, Vector, Vector, Vector]  # qpos, qvel, actuator_force, ctrl
    _joint_views: tuple[Vector, Vector, Vector]  # the arm's part of the first three

    def joint_state(self) -> tuple[Vec6, Vec6, Vec6]:
        """Joint positions, speeds and motor torques as tuples (computed once per step)."""
        hit = self._cache.get("joints")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        q, qd, tau = self._joint_views
        value = (tuple(q.tolist()), tuple(qd.tolist()), tuple(tau.tolist()))
        self._cache["joints"] = (self._generation, value)
        return value

    def joint_positions(self) -> Vector:
        return np.array(self._d.qpos[self._aq])

    def joint_velocities(self) -> Vector:
        return np.array(self._d.qvel[self._av])

    def joint_torques(self) -> Vector:
        """Motor torques of the last physics step, Nm (gravity compensation included)."""
        return np.array(self._d.actuator_force[self._aa])

    def gripper(self) -> GripperReading:
        hit = self._cache.get("gripper")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        reading = self._gripper_reading()
        self._cache["gripper"] = (self._generation, reading)
        return reading

    def _gripper_reading(self) -> GripperReading:
        qpos, qvel, force_a, _ctrl = self._state_views
        (i0, i1), (j0, j1), (k0, k1) = self._fq, self._fv, self._fa
        q0, q1 = qpos.item(i0), qpos.item(i1)
        v = qvel.item(j0) + qvel.item(j1)
        f0, f1 = abs(force_a.item(k0)), abs(force_a.item(k1))
        force, goal = self._force, self._fin_goal
        # the opening's rate, not each finger's: a held object swings both fingers together
        # when the arm accelerates, and the grip is no less firm for that
        pushing = _BLOCKED_FORCE_FRACTION * force
        blocked = (
            force > 0.0
            and abs(v) < _BLOCKED_SPEED_M_S
            and (
                (f0 >= pushing and abs(goal - q0) > _BLOCKED_SHORT_M)
                or (f1 >= pushing and abs(goal - q1) > _BLOCKED_SHORT_M)
            )
        )
        return GripperReading(max(0.0, HANDE_STROKE_M - q0 - q1), -v, (f0 + f1) / 2.0, blocked)

    def arm_collisions(self) -> list[tuple[str, str]]:
        hit = self._cache.get("collisions")
        if hit is not None and hit[0] == self._generation:
            return list(cast("tuple[tuple[str, str], ...]", hit[1]))
        pairs = self._arm_collisions()
        self._cache["collisions"] = (self._generation, tuple(pairs))
        return pairs

    def _arm_collisions(self) -> list[tuple[str, str]]:
        d = self._d
        ncon = d.ncon
        if ncon == 0:
            return []
        cls = self._geom_class
        names = self._geom_body_name
        pairs: set[tuple[str, str]] = set()
        for g1, g2 in d.contact.geom[:ncon].tolist():
            c1, c2 = cls[g1], cls[g2]
            if c1 < _ROBOT and c2 < _ROBOT:
                continue  # the robot is not involved
            if (c1 == _FINGER and c2 == _OBJECT) or (c2 == _FINGER and c1 == _OBJECT):
                continue  # grasping
            a, b = names[g1], names[g2]
            if c1 < _ROBOT or (c2 >= _ROBOT and b < a):
                a, b = b, a
            pairs.add((a, b))
        return sorted(pairs)

    def body_poses(self) -> dict[str, tuple[float, ...]]:
        d = self._d
        base = self._base_inverse()
        out: dict[str, tuple[float, ...]] = {}
        quat = np.zeros(4)
        for name, adr in self._free_bodies:
            t = np.eye(4)
            t[:3, 3] = d.qpos[adr : adr + 3]
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, d.qpos[adr + 3 : adr + 7])
            t[:3, :3] = mat.reshape(3, 3)
            rel = base @ t
            mujoco.mju_mat2Quat(quat, rel[:3, :3].reshape(-1))
            out[name] = (*(float(v) for v in rel[:3, 3]), *(float(v) for v in quat))
        return out

    def qpos_bytes(self) -> bytes:
        """The whole simulation state ``qpos`` as float64 bytes (once per stepped tick)."""
        hit = self._cache.get("qpos")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        value: bytes = self._d.qpos.tobytes()
        self._cache["qpos"] = (self._generation, value)
        return value

    def qpos_copy(self) -> Vector:
        """A copy of the whole simulation state ``qpos`` (for rendering on another thread)."""
        return np.array(self._d.qpos)
