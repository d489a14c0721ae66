"""Rotation vectors and rotation matrices: the one conversion every layer uses.

URScript poses carry their orientation as a rotation vector (axis times angle, UR's Script
Manual). The script layer (``script/spatial.py``, pure Python on tuples) and the physics
layer (``physics/kinematics/``, numpy) both convert through this module, so the two can
never drift apart. Lowest layer: it imports nothing of the package.

Accuracy over the whole range of angles:

* the angle comes from ``atan2(|antisymmetric part|, (trace - 1) / 2)``, never from ``acos``
  of a trace alone (near zero a trace that rounds to 3.0 would drop a rotation of a few
  nanoradians that the antisymmetric part still carries, and ``pose_inv(p)`` would no longer
  undo ``p``);
* above pi/2 the axis comes from the symmetric part, whose precision does not degrade
  towards pi (the antisymmetric part vanishes there), with its sign from the antisymmetric
  part;
* a returned angle is in [0, pi].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, TypeAlias

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

FloatVec: TypeAlias = "Sequence[float] | NDArray[np.float64]"
"""A vector of floats as the layers pass it: a sequence or a float64 numpy vector. For type
annotations only (a string at run time: this module does not import numpy)."""


def rotvec_to_rows(r: FloatVec) -> Mat3:
    """Rodrigues' formula: rotation vector to rotation matrix (row tuples)."""
    rx, ry, rz = float(r[0]), float(r[1]), float(r[2])
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    if th == 0.0:
        return IDENTITY
    kx, ky, kz = rx / th, ry / th, rz / th
    c, s = math.cos(th), math.sin(th)
    v = 1.0 - c
    return (
        (kx * kx * v + c, kx * ky * v - kz * s, kx * kz * v + ky * s),
        (kx * ky * v + kz * s, ky * ky * v + c, ky * kz * v - kx * s),
        (kx * kz * v - ky * s, ky * kz * v + kx * s, kz * kz * v + c),
    )


def rotvec_of(
    m00: float, m01: float, m02: float,
    m10: float, m11: float, m12: float,
    m20: float, m21: float, m22: float,
) -> Vec3:  # fmt: skip
    """Rotation matrix (its nine entries, row by row) to rotation vector (see the module text)."""
    sx = 0.5 * (m21 - m12)
    sy = 0.5 * (m02 - m20)
    sz = 0.5 * (m10 - m01)
    sin_th = math.sqrt(sx * sx + sy * sy + sz * sz)
    cos_th = 0.5 * (m00 + m11 + m22 - 1.0)
    th = math.atan2(sin_th, cos_th)
    if sin_th == 0.0 and cos_th > 0.0:
        return (0.0, 0.0, 0.0)
    if cos_th >= 0.0:
        k = th / sin_th
        return (sx * k, sy * k, sz * k)
    # (R + R^T)/2 - cos(th) I = (1 - cos(th)) k k^T: take the best-conditioned column.
    m = ((m00, m01, m02), (m10, m11, m12), (m20, m21, m22))
    diag = (m00 - cos_th, m11 - cos_th, m22 - cos_th)
    i = max(range(3), key=lambda n: diag[n])
    col = [0.5 * (m[r][i] + m[i][r]) for r in range(3)]
    col[i] = diag[i]
    n = math.sqrt(col[0] ** 2 + col[1] ** 2 + col[2] ** 2)
    ax = [c / n for c in col]
    if ax[0] * sx + ax[1] * sy + ax[2] * sz < 0.0:
        ax = [-a for a in ax]
    return (ax[0] * th, ax[1] * th, ax[2] * th)


def rows_to_rotvec(m: Sequence[Sequence[float]]) -> Vec3:
    """Rotation matrix (3x3, row-indexable) to rotation vector, angle in [0, pi]."""
    return rotvec_of(
        float(m[0][0]), float(m[0][1]), float(m[0][2]),
        float(m[1][0]), float(m[1][1]), float(m[1][2]),
        float(m[2][0]), float(m[2][1]), float(m[2][2]),
    )  # fmt: skip
