"""Pose helpers: URScript poses, 4x4 transforms, rotation vectors and pose errors.

Poses follow URScript: ``p[x, y, z, rx, ry, rz]`` with the rotation as an axis-angle vector,
in the robot base frame, metres and radians. Rotation vectors convert through
``rtde_emu.geometry``, the one conversion every layer uses.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec, rotvec_of, rotvec_to_rows

Mat4 = NDArray[np.float64]
Pose = tuple[float, float, float, float, float, float]


def rotvec_to_matrix(r: FloatVec) -> NDArray[np.float64]:
    """Rodrigues: axis-angle vector to 3x3 rotation matrix (rtde_emu.geometry)."""
    return np.array(rotvec_to_rows(r))


def matrix_to_rotvec(m: NDArray[np.float64]) -> tuple[float, float, float]:
    """3x3 rotation matrix to axis-angle vector, angle in [0, pi] (rtde_emu.geometry)."""
    return rotvec_of(
        float(m[0, 0]), float(m[0, 1]), float(m[0, 2]),
        float(m[1, 0]), float(m[1, 1]), float(m[1, 2]),
        float(m[2, 0]), float(m[2, 1]), float(m[2, 2]),
    )  # fmt: skip


def pose_to_matrix(p: FloatVec) -> Mat4:
    """URScript pose ``p[x,y,z,rx,ry,rz]`` to a 4x4 transform."""
    t = np.eye(4)
    t[:3, :3] = rotvec_to_matrix(p[3:6])
    t[:3, 3] = (p[0], p[1], p[2])
    return t


def matrix_to_pose(t: Mat4) -> Pose:
    """4x4 transform to a URScript pose."""
    r = matrix_to_rotvec(t[:3, :3])
    return (float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), r[0], r[1], r[2])


def _rot_angle(r: NDArray[np.float64]) -> float:
    """Angle of a 3x3 rotation matrix, accurate near zero (atan2 of sine and cosine parts)."""
    vx, vy, vz = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
    return math.atan2(math.sqrt(vx * vx + vy * vy + vz * vz), r[0, 0] + r[1, 1] + r[2, 2] - 1.0)


def pose_error(t_actual: Mat4, t_target: Mat4) -> tuple[float, float]:
    """Position error [m] and orientation error [rad] between two 4x4 transforms."""
    dp = float(np.linalg.norm(t_actual[:3, 3] - t_target[:3, 3]))
    return dp, _rot_angle(t_target[:3, :3].T @ t_actual[:3, :3])


def pose_residual(t_act: Mat4, t_tgt: Mat4) -> NDArray[np.float64]:
    """Base-frame error twist (dp, dtheta) that moves ``t_act`` onto ``t_tgt``."""
    e = np.empty(6)
    e[:3] = t_tgt[:3, 3] - t_act[:3, 3]
    e[3:] = matrix_to_rotvec(t_tgt[:3, :3] @ t_act[:3, :3].T)
    return e


__all__ = [
    "Mat4",
    "Pose",
    "matrix_to_pose",
    "matrix_to_rotvec",
    "pose_error",
    "pose_residual",
    "pose_to_matrix",
    "rotvec_to_matrix",
]
