"""UR forward and inverse kinematics, Jacobian, singularities and rotation-vector pose helpers.

Poses follow URScript: ``p[x, y, z, rx, ry, rz]`` with the rotation as an axis-angle vector,
in the robot base frame, metres and radians.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache, wraps
from typing import TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec, rotvec_of, rotvec_to_rows
from rtde_emu.physics.robots import RobotModel

Mat4 = NDArray[np.float64]


_T = TypeVar("_T")


def _per_model(fn: Callable[[RobotModel], _T]) -> Callable[[RobotModel], _T]:
    """Memoise ``fn`` per model object, by identity: a RobotModel hashes all of its ~40
    fields (tens of microseconds), and the functions below run on every tick of a motion."""
    memo: dict[int, tuple[RobotModel, _T]] = {}

    @wraps(fn)
    def wrapper(model: RobotModel) -> _T:
        hit = memo.get(id(model))
        if hit is not None and hit[0] is model:
            return hit[1]
        value = fn(model)
        if len(memo) >= 64:  # models made on the fly (tests): forget the oldest
            memo.pop(next(iter(memo)))
        memo[id(model)] = (model, value)
        return value

    return wrapper


@_per_model
def _dh_constants(model: RobotModel) -> tuple[NDArray[np.float64], ...]:
    alpha = np.asarray(model.dh_alpha, dtype=float)
    return (
        np.asarray(model.dh_theta, dtype=float),
        np.cos(alpha),
        np.sin(alpha),
        np.asarray(model.dh_a, dtype=float),
        np.asarray(model.dh_d, dtype=float),
    )


def dh_stack(model: RobotModel, q: FloatVec) -> NDArray[np.float64]:
    """The six DH link transforms T_{i-1,i} as one (6, 4, 4) array (built vectorised)."""
    theta0, ca, sa, a, d = _dh_constants(model)
    th = np.asarray(q, dtype=float) + theta0
    ct, st = np.cos(th), np.sin(th)
    t = np.zeros((6, 4, 4))
    t[:, 0, 0] = ct
    t[:, 0, 1] = -st * ca
    t[:, 0, 2] = st * sa
    t[:, 0, 3] = a * ct
    t[:, 1, 0] = st
    t[:, 1, 1] = ct * ca
    t[:, 1, 2] = -ct * sa
    t[:, 1, 3] = a * st
    t[:, 2, 1] = sa
    t[:, 2, 2] = ca
    t[:, 2, 3] = d
    t[:, 3, 3] = 1.0
    return t


def dh_transforms(model: RobotModel, q: FloatVec) -> list[Mat4]:
    """Return the six DH link transforms T_{i-1,i} for joint vector ``q``."""
    return list(dh_stack(model, q))


def fk_flange(model: RobotModel, q: FloatVec) -> Mat4:
    """Homogeneous transform of the tool flange (tool0) in the base frame."""
    t = dh_stack(model, q)
    out: Mat4 = t[0] @ t[1] @ t[2] @ t[3] @ t[4] @ t[5]
    return out


def fk_frames(model: RobotModel, q: FloatVec) -> list[Mat4]:
    """Base-frame transforms of DH frames 1..6 (index 1 is the elbow, index 5 the flange)."""
    links = dh_stack(model, q)
    t = links[0]
    frames = [t]
    for i in range(1, 6):
        t = t @ links[i]
        frames.append(t)
    return frames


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


def matrix_to_pose(t: Mat4) -> tuple[float, float, float, float, float, float]:
    """4x4 transform to a URScript pose."""
    r = matrix_to_rotvec(t[:3, :3])
    return (float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), r[0], r[1], r[2])


def fk_tcp(
    model: RobotModel, q: FloatVec, tcp: FloatVec = (0, 0, 0, 0, 0, 0)
) -> tuple[float, float, float, float, float, float]:
    """TCP pose in the base frame for joints ``q`` and TCP offset ``tcp`` (flange frame)."""
    return matrix_to_pose(fk_flange(model, q) @ pose_to_matrix(tcp))


# ---------------------------------------------------------------------------------------------
# Inverse kinematics
# ---------------------------------------------------------------------------------------------
#
# Theory of operation
# -------------------
# The UR arm has three parallel joints (2, 3, 4) between a base joint and a non-spherical wrist,
# which gives a closed-form solution with up to eight branches (2 shoulder x 2 wrist x 2 elbow):
#
# 1. The frame-5 origin (the "wrist point") is ``p5 = p6 - d6 * z6``. Seen from above it lies at
#    the fixed lateral offset ``d4`` from the arm plane, so ``theta1 = atan2(p5y, p5x)
#    +- acos(d4 / r) + pi/2`` with ``r = |p5xy|`` (no solution when ``r < d4``).
# 2. With theta1 known, the flange position along the joint-1 axis normal fixes theta5:
#    ``cos(theta5) = (px sin theta1 - py cos theta1 - d4) / d6`` (two signs).
# 3. theta6 follows from the base x/y axes seen in the flange frame, divided by sin(theta5). At a
#    wrist singularity (sin theta5 = 0) only theta4 + theta6 is defined: theta6 then takes a
#    caller-supplied value (the current wrist-3 angle) and theta4 absorbs the rest.
# 4. Joints 2, 3, 4 are parallel to z1, so the frame-4 origin and x axis expressed in frame 1
#    give a planar 2R problem (links a2, a3) solved by the law of cosines (two elbow signs), and
#    theta4 = theta234 - theta2 - theta3.
#
# Every candidate is verified by a closed-form forward kinematics at the TCP. Candidates
# off by a tiny numerical amount (acos loses precision close to a singularity) are polished by a
# few Gauss-Newton steps. ``ik_nearest`` moves each solution to the 2*pi-equivalent nearest the
# reference joints inside the joint limits (wrist 3 unlimited), and picks the one with the
# smallest Euclidean joint distance ``||q - q_near||_2``. If no exact solution exists and the
# caller allows a larger error (URScript ``get_inverse_kin`` maxPositionError /
# maxOrientationError above 1e-10), a damped least-squares refinement from the best candidates
# looks for a configuration within those tolerances.
#
# A path followed tick by tick stays on one branch: ``ik_nearest`` first solves only the row of
# ``q_near``'s branch and keeps it when it provably is the one the full table would pick
# (``_follow_branch``); a quarter of the cost of the full table.
#
# The hot path (``ik_nearest``, called every 2 ms tick by linear moves) is plain scalar Python:
# for six joints and eight branches that is several times faster than small numpy arrays. The
# candidates are sorted by joint distance first, so usually only one FK check is needed.

_TWO_PI = 2.0 * math.pi
# URScript get_inverse_kin default tolerances; "exact" solutions meet them.
EXACT_POSITION_ERROR = 1e-10
EXACT_ORIENTATION_ERROR = 1e-10
# Candidates worse than this are a non-existent branch (clipped acos) and are not polished.
_POLISH_LIMIT = 1e-4


@_per_model
def _geom(model: RobotModel) -> RobotModel:
    """Check once per model that the DH table has the UR structure the closed form assumes."""
    a, d, al = model.dh_a, model.dh_d, model.dh_alpha
    half = math.pi / 2
    ur_type = (
        all(abs(a[i]) < 1e-12 for i in (0, 3, 4, 5))
        and abs(d[1]) < 1e-12
        and abs(d[2]) < 1e-12
        and all(
            abs(x - y) < 1e-9 for x, y in zip(al, (half, 0.0, 0.0, half, -half, 0.0), strict=True)
        )
    )
    if not ur_type:
        raise ValueError(f"{model.name}: DH table is not a UR-type arm; analytic IK does not apply")
    return model


def _rot_angle(r: NDArray[np.float64]) -> float:
    """Angle of a 3x3 rotation matrix, accurate near zero (atan2 of sine and cosine parts)."""
    vx, vy, vz = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
    return math.atan2(math.sqrt(vx * vx + vy * vy + vz * vz), r[0, 0] + r[1, 1] + r[2, 2] - 1.0)


def pose_error(t_actual: Mat4, t_target: Mat4) -> tuple[float, float]:
    """Position error [m] and orientation error [rad] between two 4x4 transforms."""
    dp = float(np.linalg.norm(t_actual[:3, 3] - t_target[:3, 3]))
    return dp, _rot_angle(t_target[:3, :3].T @ t_actual[:3, :3])


def _wrap_pi(q: NDArray[np.float64]) -> NDArray[np.float64]:
    return q - _TWO_PI * np.round(q / _TWO_PI)


def _wrap1(v: float) -> float:
    return v - _TWO_PI * math.floor(v / _TWO_PI + 0.5)


def _clip1(v: float) -> float:
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


def _ik_candidates(
    model: RobotModel, t06: Mat4, q6_free: float, follow: Sequence[float] | None = None
) -> tuple[list[list[float]], float]:
    """The eight analytic branches for a flange transform, acos arguments clipped.

    Rows are ordered (shoulder, wrist, elbow) = (+,+,+), (+,+,-), (+,-,+), ... A row computed
    from a clipped argument is only approximate: the caller's FK check rejects it (or, if it is
    off by a tiny numerical amount, polishes it). Joint values are wrapped to (-pi, pi].
    Scalar code: with six joints and eight branches this beats small-array numpy by far.

    With ``follow`` (joint values), only one row: at each of the three choices the sign whose
    angle lies nearest ``follow``'s (same arithmetic as the full table, so the row is
    bit-identical to its twin there). Also returned: the smallest angular separation between
    the chosen branch and the other ones at the three choices (``inf`` for the full table).
    """
    d1, d4, d5, d6 = model.dh_d[0], model.dh_d[3], model.dh_d[4], model.dh_d[5]
    a2, a3 = model.dh_a[1], model.dh_a[2]
    off = model.dh_theta
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = t06[:3].tolist()
    p5x, p5y = px - d6 * r02, py - d6 * r12
    rxy = math.hypot(p5x, p5y)
    alpha1 = math.acos(_clip1(d4 / rxy)) if rxy > 1e-12 else 0.0
    base1 = math.atan2(p5y, p5x) + math.pi / 2
    # p6 - d6 z6 - d1 e3: the part of the frame-4 origin that does not depend on theta6
    wx0, wy0, wz0 = p5x, p5y, pz - d6 * r22 - d1
    k3 = a2 * a2 + a3 * a3
    out: list[list[float]] = []
    both = (1.0, -1.0)
    sep = math.inf
    for s_sh in both if follow is None else (_nearer(base1, alpha1, follow[0] + off[0]),):
        th1 = base1 + s_sh * alpha1
        s1, c1 = math.sin(th1), math.cos(th1)
        a5 = math.acos(_clip1((px * s1 - py * c1 - d4) / d6))
        num = c1 * r11 - s1 * r01
        den = s1 * r00 - c1 * r10
        if follow is not None:
            sep = min(_separation(alpha1), _separation(a5))
        for s_wr in both if follow is None else (_nearer(0.0, a5, follow[4] + off[4]),):
            th5 = s_wr * a5
            s5, c5 = math.sin(th5), math.cos(th5)
            if abs(s5) < 1e-10:
                th6 = q6_free + off[5]
            elif s5 > 0.0:
                th6 = math.atan2(num, den)
            else:
                th6 = math.atan2(-num, -den)
            s6, c6 = math.sin(th6), math.cos(th6)
            # z4 = -s6 x6 - c6 y6; frame-4 origin p4 = p6 - d6 z6 - d5 z4, seen in frame 1
            wx = wx0 + d5 * (s6 * r00 + c6 * r01)
            wy = wy0 + d5 * (s6 * r10 + c6 * r11)
            wz = wz0 + d5 * (s6 * r20 + c6 * r21)
            x1 = c1 * wx + s1 * wy
            y1 = wz
            # x4 = c5 c6 x6 - c5 s6 y6 - s5 z6 fixes theta2 + theta3 + theta4
            cc, cs = c5 * c6, c5 * s6
            x4x = cc * r00 - cs * r01 - s5 * r02
            x4y = cc * r10 - cs * r11 - s5 * r12
            x4z = cc * r20 - cs * r21 - s5 * r22
            th234 = math.atan2(x4z, c1 * x4x + s1 * x4y)
            a3c = math.acos(_clip1((x1 * x1 + y1 * y1 - k3) / (2.0 * a2 * a3)))
            phi = math.atan2(y1, x1)
            if follow is not None:
                sep = min(sep, _separation(a3c))
            for s_el in both if follow is None else (_nearer(0.0, a3c, follow[2] + off[2]),):
                th3 = s_el * a3c
                th2 = phi - math.atan2(a3 * math.sin(th3), a2 + a3 * math.cos(th3))
                th4 = th234 - th2 - th3
                out.append(
                    [
                        _wrap1(th1 - off[0]),
                        _wrap1(th2 - off[1]),
                        _wrap1(th3 - off[2]),
                        _wrap1(th4 - off[3]),
                        _wrap1(th5 - off[4]),
                        _wrap1(th6 - off[5]),
                    ]
                )
    return out, sep


def _circ(a: float, b: float) -> float:
    """Angular distance between two angles, in [0, pi]."""
    d = abs(_wrap1(a - b))
    return d if d <= math.pi else _TWO_PI - d


def _nearer(base: float, half: float, angle: float) -> float:
    """The sign s for which ``base + s * half`` lies nearer ``angle`` (+1 on a tie)."""
    return 1.0 if _circ(base + half, angle) <= _circ(base - half, angle) else -1.0


def _separation(half: float) -> float:
    """Angular distance between ``x + half`` and ``x - half``: how far two branches lie apart."""
    return _circ(half, -half)


def _fk06(model: RobotModel, q: Sequence[float]) -> tuple[list[float], list[float]]:
    """Closed-form UR flange FK in scalars: (row-major 3x3 rotation, position).

    Uses the UR structure T06 = T01 (Rz(th1) Rx(pi/2)) * T14 (planar 2R, Rz(th234) Rx(pi/2))
    * T46 (Rz(th5) Tz(d5) Rx(-pi/2) Rz(th6) Tz(d6)); valid once ``_geom`` accepted the model.
    """
    d1, d4, d5, d6 = model.dh_d[0], model.dh_d[3], model.dh_d[4], model.dh_d[5]
    a2, a3 = model.dh_a[1], model.dh_a[2]
    off = model.dh_theta
    t1 = q[0] + off[0]
    t2 = q[1] + off[1]
    t23 = t2 + q[2] + off[2]
    t234 = t23 + q[3] + off[3]
    t5 = q[4] + off[4]
    t6 = q[5] + off[5]
    c1, s1 = math.cos(t1), math.sin(t1)
    c234, s234 = math.cos(t234), math.sin(t234)
    c5, s5 = math.cos(t5), math.sin(t5)
    c6, s6 = math.cos(t6), math.sin(t6)
    # Frame 4 in frame 1
    x14 = a2 * math.cos(t2) + a3 * math.cos(t23)
    y14 = a2 * math.sin(t2) + a3 * math.sin(t23)
    # R01 = [[c1, 0, s1], [s1, 0, -c1], [0, 1, 0]], R14 = [[c234, 0, s234], [s234, 0, -c234],
    # [0, 1, 0]], R04 = R01 R14
    r04 = (
        c1 * c234, s1, c1 * s234,
        s1 * c234, -c1, s1 * s234,
        s234, 0.0, -c234,
    )  # fmt: skip
    p04 = (c1 * x14 + s1 * d4, s1 * x14 - c1 * d4, y14 + d1)
    # T46: R = [[c5c6, -c5s6, -s5], [s5c6, -s5s6, c5], [-s6, -c6, 0]], p = (-s5 d6, c5 d6, d5)
    r46 = (
        c5 * c6, -c5 * s6, -s5,
        s5 * c6, -s5 * s6, c5,
        -s6, -c6, 0.0,
    )  # fmt: skip
    p46 = (-s5 * d6, c5 * d6, d5)
    r = [0.0] * 9
    for i in range(3):
        a0, a1, a2r = r04[3 * i], r04[3 * i + 1], r04[3 * i + 2]
        r[3 * i] = a0 * r46[0] + a1 * r46[3] + a2r * r46[6]
        r[3 * i + 1] = a0 * r46[1] + a1 * r46[4] + a2r * r46[7]
        r[3 * i + 2] = a0 * r46[2] + a1 * r46[5] + a2r * r46[8]
    p = [
        p04[i] + r04[3 * i] * p46[0] + r04[3 * i + 1] * p46[1] + r04[3 * i + 2] * p46[2]
        for i in range(3)
    ]
    return r, p


@dataclass(frozen=True, slots=True)
class _Target:
    """A TCP target reduced to the flange target plus the TCP offset, in scalars."""

    r: tuple[float, ...]  # flange rotation, row-major
    p: tuple[float, ...]  # flange position
    t: tuple[float, float, float]  # TCP offset translation (flange frame)


@lru_cache(maxsize=64)
def _tcp_inverse(tcp: tuple[float, ...]) -> Mat4:
    """The inverse of a TCP offset transform (a TCP changes rarely; IK runs every tick)."""
    inv = cast(Mat4, np.linalg.inv(pose_to_matrix(tcp)))
    inv.setflags(write=False)
    return inv


def _make_target(t_tcp: Mat4, tcp: FloatVec) -> tuple[_Target, Mat4]:
    t06 = t_tcp @ _tcp_inverse(tuple(float(v) for v in tcp)) if any(tcp) else t_tcp
    rows = t06[:3].tolist()
    tgt = _Target(
        r=tuple(rows[0][:3] + rows[1][:3] + rows[2][:3]),
        p=(rows[0][3], rows[1][3], rows[2][3]),
        t=(float(tcp[0]), float(tcp[1]), float(tcp[2])),
    )
    return tgt, t06


def _errors(model: RobotModel, q: Sequence[float], tgt: _Target) -> tuple[float, float]:
    """TCP position error [m] and orientation error [rad] of joints ``q`` against ``tgt``."""
    r, p = _fk06(model, q)
    rt, tx = tgt.r, tgt.t
    dr = [r[i] - rt[i] for i in range(9)]
    ex = p[0] - tgt.p[0] + dr[0] * tx[0] + dr[1] * tx[1] + dr[2] * tx[2]
    ey = p[1] - tgt.p[1] + dr[3] * tx[0] + dr[4] * tx[1] + dr[5] * tx[2]
    ez = p[2] - tgt.p[2] + dr[6] * tx[0] + dr[7] * tx[1] + dr[8] * tx[2]
    # M = Rt^T R: trace and skew part give the residual angle accurately near zero.
    tr = sum(rt[i] * r[i] for i in range(9))

    def m(i: int, j: int) -> float:
        return rt[i] * r[j] + rt[3 + i] * r[3 + j] + rt[6 + i] * r[6 + j]

    vx, vy, vz = m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)
    ang = math.atan2(math.sqrt(vx * vx + vy * vy + vz * vz), tr - 1.0)
    return math.sqrt(ex * ex + ey * ey + ez * ez), ang


def jacobian(
    model: RobotModel, q: FloatVec, tcp: FloatVec = (0, 0, 0, 0, 0, 0)
) -> NDArray[np.float64]:
    """Geometric 6x6 Jacobian of the TCP point in the base frame.

    Rows are (vx, vy, vz, wx, wy, wz); column i is ``[z_i x (p_tcp - o_i); z_i]`` with the axis
    ``z_i`` and origin ``o_i`` of DH frame i (frame 0 = base). Scalar code for speed; for a
    UR-type DH table (every UR arm) the frames in closed form (:func:`_jacobian_ur`, a third
    of the cost: it runs every tick of a tool-space move).
    """
    if _is_ur_type(model):
        return _jacobian_ur(model, q, tcp)
    return _jacobian_dh(model, q, tcp)


@_per_model
def _is_ur_type(model: RobotModel) -> bool:
    try:
        _geom(model)
    except ValueError:
        return False
    return True


def _jacobian_ur(model: RobotModel, q: FloatVec, tcp: FloatVec) -> NDArray[np.float64]:
    """:func:`jacobian` for the UR structure (alpha = pi/2, 0, 0, pi/2, -pi/2, 0; a1 = a4 = a5
    = a6 = 0; d2 = d3 = 0), its frames written out: frame 1 has x1 = (c1, s1, 0), y1 = e3,
    z1 = (s1, -c1, 0), the shoulder, elbow and wrist 1 turn about z1 in the plane of x1 and y1,
    and z4 = c1 s234 e1 + s1 s234 e2 - c234 e3, z5 = -s5 x4 + c5 z1 (x4 = c234 x1 + s234 y1).
    Agrees with :func:`_jacobian_dh` to rounding (tests/physics/test_kinematics.py)."""
    off = model.dh_theta
    d1, d4, d5, d6 = model.dh_d[0], model.dh_d[3], model.dh_d[4], model.dh_d[5]
    a2, a3 = model.dh_a[1], model.dh_a[2]
    t1 = float(q[0]) + off[0]
    t2 = float(q[1]) + off[1]
    t23 = t2 + float(q[2]) + off[2]
    t234 = t23 + float(q[3]) + off[3]
    t5 = float(q[4]) + off[4]
    t6 = float(q[5]) + off[5]
    c1, s1 = math.cos(t1), math.sin(t1)
    c234, s234 = math.cos(t234), math.sin(t234)
    c5, s5 = math.cos(t5), math.sin(t5)
    c6, s6 = math.cos(t6), math.sin(t6)
    r2 = a2 * math.cos(t2)
    z2_ = d1 + a2 * math.sin(t2)
    x14 = r2 + a3 * math.cos(t23)
    y14 = z2_ - d1 + a3 * math.sin(t23)
    # axes: z1 = z2 = z3 = (s1, -c1, 0); x4, z4, z5
    x4 = (c1 * c234, s1 * c234, s234)
    z4 = (c1 * s234, s1 * s234, -c234)
    z5 = (-s5 * x4[0] + c5 * s1, -s5 * x4[1] - c5 * c1, -s5 * x4[2])
    # origins: o1, o2, o3, o4 = o3 + d4 z1, o5 = o4 + d5 z4, o6 = o5 + d6 z5
    o2 = (c1 * r2, s1 * r2, z2_)
    o3 = (c1 * x14, s1 * x14, d1 + y14)
    o4 = (o3[0] + d4 * s1, o3[1] - d4 * c1, o3[2])
    o5 = (o4[0] + d5 * z4[0], o4[1] + d5 * z4[1], o4[2] + d5 * z4[2])
    o6 = (o5[0] + d6 * z5[0], o5[1] + d6 * z5[1], o5[2] + d6 * z5[2])
    tx, ty, tz = float(tcp[0]), float(tcp[1]), float(tcp[2])
    if tx or ty or tz:
        # flange axes: x6 = c5 c6 x4 + s5 c6 z1 - s6 z4, y6 = -c5 s6 x4 - s5 s6 z1 - c6 z4
        k1, k2 = c5 * c6, s5 * c6
        m1, m2 = -c5 * s6, -s5 * s6
        x6 = (k1 * x4[0] + k2 * s1 - s6 * z4[0], k1 * x4[1] - k2 * c1 - s6 * z4[1],
              k1 * x4[2] - s6 * z4[2])  # fmt: skip
        y6 = (m1 * x4[0] + m2 * s1 - c6 * z4[0], m1 * x4[1] - m2 * c1 - c6 * z4[1],
              m1 * x4[2] - c6 * z4[2])  # fmt: skip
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
    for ox, oy, oz in ((0.0, 0.0, d1), o2, o3):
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


def _jacobian_dh(model: RobotModel, q: FloatVec, tcp: FloatVec) -> NDArray[np.float64]:
    """:func:`jacobian` for any DH table: the frames multiplied out link by link."""
    # Running frame as row-major rotation r (9) and origin o (3).
    r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    o = [0.0, 0.0, 0.0]
    axes: list[tuple[float, float, float]] = []
    origins: list[tuple[float, float, float]] = []
    for i in range(6):
        axes.append((r[2], r[5], r[8]))
        origins.append((o[0], o[1], o[2]))
        th = q[i] + model.dh_theta[i]
        ct, st = math.cos(th), math.sin(th)
        al = model.dh_alpha[i]
        ca, sa = math.cos(al), math.sin(al)
        a, d = model.dh_a[i], model.dh_d[i]
        # Link rotation columns and translation (standard DH)
        l0 = (ct, st, 0.0)
        l1 = (-st * ca, ct * ca, sa)
        l2 = (st * sa, -ct * sa, ca)
        lt = (a * ct, a * st, d)
        nr = [0.0] * 9
        for row in range(3):
            r0, r1, r2 = r[3 * row], r[3 * row + 1], r[3 * row + 2]
            nr[3 * row] = r0 * l0[0] + r1 * l0[1] + r2 * l0[2]
            nr[3 * row + 1] = r0 * l1[0] + r1 * l1[1] + r2 * l1[2]
            nr[3 * row + 2] = r0 * l2[0] + r1 * l2[1] + r2 * l2[2]
            o[row] += r0 * lt[0] + r1 * lt[1] + r2 * lt[2]
        r = nr
    tx, ty, tz = float(tcp[0]), float(tcp[1]), float(tcp[2])
    pe = (
        o[0] + r[0] * tx + r[1] * ty + r[2] * tz,
        o[1] + r[3] * tx + r[4] * ty + r[5] * tz,
        o[2] + r[6] * tx + r[7] * ty + r[8] * tz,
    )
    rows = [[0.0] * 6 for _ in range(6)]
    for i in range(6):
        zx, zy, zz = axes[i]
        dx, dy, dz = pe[0] - origins[i][0], pe[1] - origins[i][1], pe[2] - origins[i][2]
        rows[0][i] = zy * dz - zz * dy
        rows[1][i] = zz * dx - zx * dz
        rows[2][i] = zx * dy - zy * dx
        rows[3][i] = zx
        rows[4][i] = zy
        rows[5][i] = zz
    return np.array(rows)


Vec6 = tuple[float, float, float, float, float, float]


@_per_model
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
        :func:`fk_tcp`), its speed ``J(q) qd`` (as :func:`jacobian` times ``qd``: linear
        speed of the TCP point, then angular speed, base frame) and the origin of DH frame 2
        (the elbow, as ``fk_frames(model, q)[1]``). Plain floats: this runs for every
        published snapshot somebody reads, and scalar code beats small numpy arrays here.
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


def _pose_residual(t_act: Mat4, t_tgt: Mat4) -> NDArray[np.float64]:
    """Base-frame error twist (dp, dtheta) that moves ``t_act`` onto ``t_tgt``."""
    e = np.empty(6)
    e[:3] = t_tgt[:3, 3] - t_act[:3, 3]
    e[3:] = matrix_to_rotvec(t_tgt[:3, :3] @ t_act[:3, :3].T)
    return e


def _refine(
    model: RobotModel,
    t_tcp: Mat4,
    tcp: FloatVec,
    q0: NDArray[np.float64],
    max_position_error: float,
    max_orientation_error: float,
    iterations: int,
    damping: float,
) -> tuple[NDArray[np.float64], float, float]:
    """(Damped) least-squares refinement; returns the best q seen and its errors."""
    tcp_m = pose_to_matrix(tcp)
    q = np.array(q0, dtype=np.float64)
    best_q, best_p, best_o = q.copy(), math.inf, math.inf
    lam2 = damping * damping
    for _ in range(iterations):
        t_act = fk_flange(model, q) @ tcp_m
        dp, do = pose_error(t_act, t_tcp)
        if dp + do < best_p + best_o:
            improvement = (best_p + best_o) - (dp + do)
            best_q, best_p, best_o = q.copy(), dp, do
            if dp <= max_position_error and do <= max_orientation_error:
                break
            if improvement < 1e-6 * (dp + do):
                break  # stagnated at a least-squares minimum: unreachable
        e = _pose_residual(t_act, t_tcp)
        jac = jacobian(model, q, tcp)
        if lam2 > 0.0:
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(6), e)
        else:
            dq = np.linalg.lstsq(jac, e, rcond=1e-12)[0]
        step = float(np.max(np.abs(dq)))
        if step < 1e-15:
            break
        if step > 0.5:
            dq *= 0.5 / step
        q = q + dq
    return best_q, best_p, best_o


def _unwrap(model: RobotModel, q: Sequence[float], q_near: Sequence[float]) -> list[float] | None:
    """Move ``q`` to the 2*pi-equivalent nearest ``q_near`` inside the joint limits.

    Each joint independently: the nearest equivalent, shifted by one turn if that leaves the
    limits; None if a limited joint has no equivalent inside its limits. Wrist 3 is unlimited
    when ``model.wrist3_unlimited``.
    """
    out = [0.0] * 6
    for j in range(6):
        v = q[j] + _TWO_PI * math.floor((q_near[j] - q[j]) / _TWO_PI + 0.5)
        if j < 5 or not model.wrist3_unlimited:
            lo, hi = model.q_min[j] - 1e-9, model.q_max[j] + 1e-9
            if v > hi:
                v -= _TWO_PI
            elif v < lo:
                v += _TWO_PI
            if v < lo or v > hi:
                return None
        out[j] = v
    return out


def nearest_equivalent(
    model: RobotModel, q: FloatVec, q_near: FloatVec
) -> NDArray[np.float64] | None:
    """The 2*pi-equivalent of ``q`` nearest ``q_near`` within the joint limits, or None."""
    out = _unwrap(model, [float(x) for x in q], [float(x) for x in q_near])
    return None if out is None else np.array(out)


def _as_tcp_matrix(pose_or_t: FloatVec) -> Mat4:
    arr = np.asarray(pose_or_t, dtype=np.float64)
    if arr.shape == (4, 4):
        return arr
    if arr.shape == (6,):
        return pose_to_matrix(arr)
    raise ValueError(f"expected a pose p[x,y,z,rx,ry,rz] or a 4x4 transform, got shape {arr.shape}")


def _candidates_checked(
    model: RobotModel,
    t_tcp: Mat4,
    tcp: FloatVec,
    q6_free: float,
    max_position_error: float,
    max_orientation_error: float,
    q_near: Sequence[float] | None,
) -> tuple[list[tuple[list[float], float, bool]], _Target]:
    """FK-checked candidates as (q, error, ok), nearest ``q_near`` first when given.

    With ``q_near`` each row is unwrapped toward it (rows without a representative inside the
    joint limits are dropped) and checking stops at the first row within tolerance: rows after
    it are returned unchecked (error inf, not ok). Rows off by less than ``_POLISH_LIMIT`` are
    polished by Gauss-Newton steps before being judged.
    """
    _geom(model)
    tgt, t06 = _make_target(t_tcp, tcp)
    rows, _ = _ik_candidates(model, t06, q6_free)
    if q_near is not None:
        n0, n1, n2, n3, n4, n5 = q_near
        ranked: list[tuple[float, int, list[float]]] = []
        for r in rows:
            u = _unwrap(model, r, q_near)
            if u is not None:
                dist = (
                    (u[0] - n0) ** 2 + (u[1] - n1) ** 2 + (u[2] - n2) ** 2
                    + (u[3] - n3) ** 2 + (u[4] - n4) ** 2 + (u[5] - n5) ** 2
                )  # fmt: skip
                ranked.append((dist, len(ranked), u))
        ranked.sort()  # by distance; ties keep the branch order
        rows = [u for _, _, u in ranked]
    out: list[tuple[list[float], float, bool]] = []
    found = False
    for r in rows:
        if found:
            out.append((r, math.inf, False))
            continue
        pe, oe = _errors(model, r, tgt)
        ok = pe <= max_position_error and oe <= max_orientation_error
        if not ok and pe + oe < _POLISH_LIMIT:
            qp, pe, oe = _refine(
                model, t_tcp, tcp, np.array(r), max_position_error, max_orientation_error, 8, 0.0
            )
            ok = pe <= max_position_error and oe <= max_orientation_error
            if q_near is None:
                r = [_wrap1(float(x)) for x in qp]
            else:
                r2 = _unwrap(model, [float(x) for x in qp], q_near)
                ok = ok and r2 is not None
                r = r if r2 is None else r2
        out.append((r, pe + oe, ok))
        found = ok and q_near is not None
    return out, tgt


def ik_all(model: RobotModel, t_flange: Mat4, q6_free: float = 0.0) -> list[NDArray[np.float64]]:
    """All exact IK solutions (up to 8) of a flange transform, joints wrapped to (-pi, pi].

    Each returned solution reproduces ``t_flange`` by FK within 1e-10 m and 1e-10 rad.
    Coincident branches (at singularities) are returned once; at a wrist singularity wrist 3 is
    set to ``q6_free``.
    """
    rows, _ = _candidates_checked(
        model,
        np.asarray(t_flange, dtype=np.float64),
        (0, 0, 0, 0, 0, 0),
        q6_free,
        EXACT_POSITION_ERROR,
        EXACT_ORIENTATION_ERROR,
        None,
    )
    out: list[NDArray[np.float64]] = []
    for r, _err, ok in rows:
        q = np.array(r)
        if ok and all(np.max(np.abs(_wrap_pi(q - o))) > 1e-9 for o in out):
            out.append(q)
    return out


def _follow_branch(
    model: RobotModel,
    t_tcp: Mat4,
    tcp: FloatVec,
    qn: list[float],
    max_position_error: float,
    max_orientation_error: float,
) -> list[float] | None:
    """The solution :func:`ik_nearest` would return, when it provably lies on qn's branch.

    A path followed tick by tick stays on one branch. This computes only the row whose three
    choices (shoulder, wrist, elbow) lie nearest ``qn``. Every other row differs from it in at
    least one choice, and so by at least that choice's separation ``sep`` in one joint angle:
    its distance to ``qn`` is at least ``sep - delta``, where ``delta`` is this row's distance.
    If ``sep > 2 delta`` and the row passes the FK check, no other row is nearer or tied, and
    the full table would return this very row (same arithmetic, same bits). Otherwise (near a
    singularity, a joint limit, a jump) None, and the caller solves the full table.
    """
    _geom(model)
    tgt, t06 = _make_target(t_tcp, tcp)
    rows, sep = _ik_candidates(model, t06, qn[5], follow=qn)
    u = _unwrap(model, rows[0], qn)
    if u is None:
        return None
    delta = math.sqrt(sum((a - b) ** 2 for a, b in zip(u, qn, strict=True)))
    if not sep > 2.0 * delta + 1e-9:
        return None
    pe, oe = _errors(model, u, tgt)
    if pe <= max_position_error and oe <= max_orientation_error:
        return u
    return None


def ik_nearest(
    model: RobotModel,
    pose_or_t: FloatVec,
    q_near: FloatVec,
    tcp: FloatVec = (0, 0, 0, 0, 0, 0),
    max_position_error: float = EXACT_POSITION_ERROR,
    max_orientation_error: float = EXACT_ORIENTATION_ERROR,
) -> NDArray[np.float64] | None:
    """URScript ``get_inverse_kin``: the IK solution nearest ``q_near``, or None.

    ``pose_or_t`` is the TCP pose (``p[x,y,z,rx,ry,rz]`` or a 4x4 transform) in the base frame;
    ``tcp`` is the TCP offset in the flange frame. Each solution is moved to the 2*pi-equivalent
    nearest ``q_near`` inside the joint limits (wrist 3 unlimited); the solution with the
    smallest Euclidean joint distance ``||q - q_near||_2`` wins. Errors are measured at the TCP:
    position in metres, orientation as the residual rotation angle in radians. When no analytic
    solution is within tolerance and the tolerances are looser than the exact default, a damped
    least-squares refinement from the best candidate (then from ``q_near``) is tried, so a near
    miss of an unreachable pose can be accepted, as on the real controller.
    """
    qn = q_near.tolist() if isinstance(q_near, np.ndarray) else [float(x) for x in q_near]
    t_tcp = _as_tcp_matrix(pose_or_t)
    near = _follow_branch(model, t_tcp, tcp, qn, max_position_error, max_orientation_error)
    if near is not None:
        return np.array(near)
    rows, _ = _candidates_checked(
        model, t_tcp, tcp, qn[5], max_position_error, max_orientation_error, qn
    )
    for r, _err, ok in rows:
        if ok:
            return np.array(r)
    if max_position_error <= EXACT_POSITION_ERROR and max_orientation_error <= (
        EXACT_ORIENTATION_ERROR
    ):
        return None
    seeds = [np.array(min(rows, key=lambda row: row[1])[0])] if rows else []
    seeds.append(np.array(qn))
    for seed in seeds:
        q, pe, oe = _refine(
            model, t_tcp, tcp, seed, max_position_error, max_orientation_error, 40, 1e-3
        )
        if pe <= max_position_error and oe <= max_orientation_error:
            found = _unwrap(model, [_wrap1(float(x)) for x in q], qn)
            if found is not None:
                return np.array(found)
    return None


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
