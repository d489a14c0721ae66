"""Velocity kinematics: the geometric Jacobian, the per-tick TCP readout, singularities.

The Jacobian's column i is ``[z_i x (p_tcp - o_i); z_i]`` with the axis ``z_i`` and origin
``o_i`` of DH frame i (frame 0 = base); rows are (vx, vy, vz, wx, wy, wz). Both forms are
derived: :func:`jacobian_ur` from the closed-form frames of the UR structure
(``fk.ur_frames``; every tick of a tool-space move, a third of the cost of the chain),
:func:`jacobian_dh` from the scalar DH chain of :func:`tcp_readout` (any DH table; the
definition the closed form is tested against). :func:`tcp_readout` multiplies the DH links
out in floats and gives pose, ``J(q) qd`` and the elbow of one joint state in that one pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec, rotvec_of
from rtde_emu.physics.kinematics.fk import fk_frames, is_ur_type, per_model, ur_frames
from rtde_emu.physics.kinematics.poses import rotvec_to_matrix
from rtde_emu.physics.robots import RobotModel
from rtde_emu.state import Vec6

_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_UNIT_SPEEDS = tuple(tuple(float(i == j) for j in range(6)) for i in range(6))


def jacobian(
    model: RobotModel, q: FloatVec, tcp: FloatVec = (0, 0, 0, 0, 0, 0)
) -> NDArray[np.float64]:
    """Geometric 6x6 Jacobian of the TCP point in the base frame (see the module docstring).

    Scalar code for speed; for a UR-type DH table (every UR arm) the frames in closed form
    (:func:`jacobian_ur`, a third of the cost: it runs every tick of a tool-space move).
    """
    if is_ur_type(model):
        return jacobian_ur(model, q, tcp)
    return jacobian_dh(model, q, tcp)


def jacobian_ur(model: RobotModel, q: FloatVec, tcp: FloatVec) -> NDArray[np.float64]:
    """:func:`jacobian` for the UR structure, from the closed-form frames (``fk.ur_frames``).
    Agrees with :func:`jacobian_dh` to rounding (tests/physics/test_kinematics.py)."""
    tx, ty, tz = float(tcp[0]), float(tcp[1]), float(tcp[2])
    offset = bool(tx or ty or tz)
    s1, c1, z4, z5, o2, o3, o4, o5, o6, x6, y6 = ur_frames(model, q, offset)
    if offset:
        px = o6[0] + tx * x6[0] + ty * y6[0] + tz * z5[0]
        py = o6[1] + tx * x6[1] + ty * y6[1] + tz * z5[1]
        pz = o6[2] + tx * x6[2] + ty * y6[2] + tz * z5[2]
    else:
        px, py, pz = o6
    zx, zy = s1, -c1  # z1 (zz = 0)
    # column 0: z0 = e3 at the origin
    j0 = (-py, px, 0.0)
    # columns 1-3: z1 x (p - o_i); z1 has no e3 component
    cols = []
    for ox, oy, oz in ((0.0, 0.0, model.dh_d[0]), o2, o3):
        dx, dy, dz = px - ox, py - oy, pz - oz
        cols.append((zy * dz, -zx * dz, zx * dy - zy * dx))
    dx, dy, dz = px - o4[0], py - o4[1], pz - o4[2]
    j4 = (z4[1] * dz - z4[2] * dy, z4[2] * dx - z4[0] * dz, z4[0] * dy - z4[1] * dx)
    dx, dy, dz = px - o5[0], py - o5[1], pz - o5[2]
    j5 = (z5[1] * dz - z5[2] * dy, z5[2] * dx - z5[0] * dz, z5[0] * dy - z5[1] * dx)
    v1, v2, v3 = cols
    return np.array(
        (
            (j0[0], v1[0], v2[0], v3[0], j4[0], j5[0]),
            (j0[1], v1[1], v2[1], v3[1], j4[1], j5[1]),
            (j0[2], v1[2], v2[2], v3[2], j4[2], j5[2]),
            (0.0, zx, zx, zx, z4[0], z5[0]),
            (0.0, zy, zy, zy, z4[1], z5[1]),
            (1.0, 0.0, 0.0, 0.0, z4[2], z5[2]),
        )
    )


def jacobian_dh(model: RobotModel, q: FloatVec, tcp: FloatVec) -> NDArray[np.float64]:
    """:func:`jacobian` for any DH table: column i is the TCP speed of a unit speed of joint i,
    from the scalar chain (:func:`tcp_readout`; no tick runs this, every arm has the UR
    structure)."""
    parts = (_IDENTITY, (float(tcp[0]), float(tcp[1]), float(tcp[2])))
    columns = [tcp_readout(model, q, unit, parts)[1] for unit in _UNIT_SPEEDS]
    return np.array(list(zip(*columns, strict=True)))


@per_model
def _dh_rows(model: RobotModel) -> tuple[tuple[float, float, float, float, float], ...]:
    return tuple(
        (
            float(model.dh_theta[i]),
            math.cos(model.dh_alpha[i]),
            math.sin(model.dh_alpha[i]),
            float(model.dh_a[i]),
            float(model.dh_d[i]),
        )
        for i in range(6)
    )


def tcp_readout(
    model: RobotModel,
    q: FloatVec,
    qd: FloatVec,
    tcp: tuple[Sequence[float], Sequence[float]],
) -> tuple[Vec6, Vec6, tuple[float, float, float]]:
    """TCP pose, TCP speed and elbow position of one joint state, in one scalar pass.

    Args:
        q, qd: joint positions and speeds.
        tcp: the TCP offset as (row-major 3x3 rotation as 9 values, translation), see
            :func:`tcp_parts`.

    Returns:
        ``(pose, speed, elbow)``: the TCP pose ``p[x, y, z, rx, ry, rz]`` (as
        ``fk.fk_tcp``), its speed ``J(q) qd`` (as :func:`jacobian` times ``qd``: linear
        speed of the TCP point, then angular speed, base frame) and the origin of DH frame 2
        (the elbow, as ``fk_frames(model, q)[1]``). Plain floats: this runs for every
        published snapshot somebody reads, and scalar code beats small numpy arrays here;
        the chain is written out here once, :func:`jacobian_dh` reads its columns from it.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    ox = oy = oz = 0.0
    moving = any(qd)
    axes: list[tuple[float, float, float, float, float, float, float]] = []
    elbow = (0.0, 0.0, 0.0)
    cos, sin = math.cos, math.sin
    for i, (th0, ca, sa, a, d) in enumerate(_dh_rows(model)):
        if moving:
            axes.append((float(qd[i]), r02, r12, r22, ox, oy, oz))
        th = q[i] + th0
        ct, st = cos(th), sin(th)
        # link columns (ct, st, 0), (-st ca, ct ca, sa), (st sa, -ct sa, ca); origin (a ct, a st, d)
        l10, l11 = -st * ca, ct * ca
        l20, l21 = st * sa, -ct * sa
        ax_, ay_ = a * ct, a * st
        ox, oy, oz = (
            ox + r00 * ax_ + r01 * ay_ + r02 * d,
            oy + r10 * ax_ + r11 * ay_ + r12 * d,
            oz + r20 * ax_ + r21 * ay_ + r22 * d,
        )
        r00, r01, r02 = (
            r00 * ct + r01 * st,
            r00 * l10 + r01 * l11 + r02 * sa,
            r00 * l20 + r01 * l21 + r02 * ca,
        )
        r10, r11, r12 = (
            r10 * ct + r11 * st,
            r10 * l10 + r11 * l11 + r12 * sa,
            r10 * l20 + r11 * l21 + r12 * ca,
        )
        r20, r21, r22 = (
            r20 * ct + r21 * st,
            r20 * l10 + r21 * l11 + r22 * sa,
            r20 * l20 + r21 * l21 + r22 * ca,
        )
        if i == 1:
            elbow = (ox, oy, oz)
    (t00, t01, t02, t10, t11, t12, t20, t21, t22), (tx, ty, tz) = tcp
    px = ox + r00 * tx + r01 * ty + r02 * tz
    py = oy + r10 * tx + r11 * ty + r12 * tz
    pz = oz + r20 * tx + r21 * ty + r22 * tz
    rx, ry, rz = rotvec_of(
        r00 * t00 + r01 * t10 + r02 * t20,
        r00 * t01 + r01 * t11 + r02 * t21,
        r00 * t02 + r01 * t12 + r02 * t22,
        r10 * t00 + r11 * t10 + r12 * t20,
        r10 * t01 + r11 * t11 + r12 * t21,
        r10 * t02 + r11 * t12 + r12 * t22,
        r20 * t00 + r21 * t10 + r22 * t20,
        r20 * t01 + r21 * t11 + r22 * t21,
        r20 * t02 + r21 * t12 + r22 * t22,
    )
    pose = (px, py, pz, rx, ry, rz)
    if not moving:
        return pose, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), elbow
    vx = vy = vz = wx = wy = wz = 0.0
    for w, zx, zy, zz, cx, cy, cz in axes:
        dx, dy, dz = px - cx, py - cy, pz - cz
        vx += w * (zy * dz - zz * dy)
        vy += w * (zz * dx - zx * dz)
        vz += w * (zx * dy - zy * dx)
        wx += w * zx
        wy += w * zy
        wz += w * zz
    return pose, (vx, vy, vz, wx, wy, wz), elbow


def tcp_parts(tcp: FloatVec) -> tuple[tuple[float, ...], tuple[float, float, float]]:
    """A TCP offset pose as (row-major rotation, translation) for :func:`tcp_readout`."""
    r = rotvec_to_matrix(tcp[3:6])
    return tuple(float(v) for v in r.reshape(-1)), (float(tcp[0]), float(tcp[1]), float(tcp[2]))


def singularity(
    model: RobotModel,
    q: FloatVec,
    *,
    shoulder_tol: float = 0.01,
    elbow_tol: float = 0.01,
    wrist_tol: float = 0.01,
) -> str | None:
    """Name of the singularity ``q`` is near: "shoulder", "elbow", "wrist" or None.

    * shoulder: the wrist point (frame-5 origin) is within ``shoulder_tol`` metres of the plane
      through the joint-1 axis parallel to joint 2 (the two shoulder branches merge);
    * elbow: the arm is stretched or folded, ``|sin q3| < elbow_tol``;
    * wrist: axes 4 and 6 are parallel, ``|sin q5| < wrist_tol``.

    The first match in that order is returned.
    """
    frames = fk_frames(model, q)
    p5 = frames[4][:3, 3]
    d4 = model.dh_d[3]
    h = math.sqrt(max(0.0, p5[0] ** 2 + p5[1] ** 2 - d4 * d4))
    if h < shoulder_tol:
        return "shoulder"
    if abs(math.sin(q[2] + model.dh_theta[2])) < elbow_tol:
        return "elbow"
    if abs(math.sin(q[4] + model.dh_theta[4])) < wrist_tol:
        return "wrist"
    return None


__all__ = [
    "Vec6",
    "jacobian",
    "jacobian_dh",
    "jacobian_ur",
    "singularity",
    "tcp_parts",
    "tcp_readout",
]
