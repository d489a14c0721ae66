"""Inverse kinematics of a UR arm: URScript's ``get_inverse_kin`` and all the analytic branches.

Theory of operation
-------------------
The UR arm has three parallel joints (2, 3, 4) between a base joint and a non-spherical wrist,
which gives a closed-form solution with up to eight branches (2 shoulder x 2 wrist x 2 elbow):

1. The frame-5 origin (the "wrist point") is ``p5 = p6 - d6 * z6``. Seen from above it lies at
   the fixed lateral offset ``d4`` from the arm plane, so ``theta1 = atan2(p5y, p5x)
   +- acos(d4 / r) + pi/2`` with ``r = |p5xy|`` (no solution when ``r < d4``).
2. With theta1 known, the flange position along the joint-1 axis normal fixes theta5:
   ``cos(theta5) = (px sin theta1 - py cos theta1 - d4) / d6`` (two signs).
3. theta6 follows from the base x/y axes seen in the flange frame, divided by sin(theta5). At a
   wrist singularity (sin theta5 = 0) only theta4 + theta6 is defined: theta6 then takes a
   caller-supplied value (the current wrist-3 angle) and theta4 absorbs the rest.
4. Joints 2, 3, 4 are parallel to z1, so the frame-4 origin and x axis expressed in frame 1
   give a planar 2R problem (links a2, a3) solved by the law of cosines (two elbow signs), and
   theta4 = theta234 - theta2 - theta3.

Every candidate is verified by the closed-form forward kinematics at the TCP
(``fk.ur_flange``). Candidates
off by a tiny numerical amount (acos loses precision close to a singularity) are polished by a
few Gauss-Newton steps. ``ik_nearest`` moves each solution to the 2*pi-equivalent nearest the
reference joints inside the joint limits (wrist 3 unlimited), and picks the one with the
smallest Euclidean joint distance ``||q - q_near||_2``. If no exact solution exists and the
caller allows a larger error (URScript ``get_inverse_kin`` maxPositionError /
maxOrientationError above 1e-10), a damped least-squares refinement from the best candidates
looks for a configuration within those tolerances.

A path followed tick by tick stays on one branch: ``ik_nearest`` first solves only the row of
``q_near``'s branch and keeps it when it provably is the one the full table would pick
(:func:`follow_branch`); a quarter of the cost of the full table.

The hot path (``ik_nearest``, called every 2 ms tick by linear moves) is plain scalar Python:
for six joints and eight branches that is several times faster than small numpy arrays. The
candidates are sorted by joint distance first, so usually only one FK check is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import cast

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics.fk import fk_flange, ur_flange, ur_structure
from rtde_emu.physics.kinematics.poses import Mat4, pose_error, pose_residual, pose_to_matrix
from rtde_emu.physics.kinematics.velocity import jacobian
from rtde_emu.physics.robots import RobotModel

_TWO_PI = 2.0 * math.pi
# URScript get_inverse_kin default tolerances; "exact" solutions meet them.
EXACT_POSITION_ERROR = 1e-10
EXACT_ORIENTATION_ERROR = 1e-10
# Candidates worse than this are a non-existent branch (clipped acos) and are not polished.
_POLISH_LIMIT = 1e-4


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
    r, p = ur_flange(model, q)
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
        e = pose_residual(t_act, t_tcp)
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
    ur_structure(model)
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


def follow_branch(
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
    ur_structure(model)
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
    near = follow_branch(model, t_tcp, tcp, qn, max_position_error, max_orientation_error)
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


__all__ = [
    "EXACT_ORIENTATION_ERROR",
    "EXACT_POSITION_ERROR",
    "follow_branch",
    "ik_all",
    "ik_nearest",
    "nearest_equivalent",
]
