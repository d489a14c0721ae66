"""Planning the moves: movej, movel, movep and the stops from a bare joint state.

* **movej** (:func:`plan_movej`): the path is the straight joint-space line
  ``q(s) = q_start + u * s`` with ``u = dq / max|dq|``, so ``s`` is the travel of the leading
  joint (the one with the largest ``|dq|``) and every joint starts, cruises and stops together
  (phase synchronisation). The leading joint follows UR's trapezoid with ``a`` and ``v``:
  duration ``d/v + v/a`` when ``d > v^2/a``, else ``2 sqrt(d/a)``. The path speed is further
  capped so that no joint exceeds ``model.qd_max`` / ``model.qdd_max`` (joint i moves at
  ``|u_i| * sdot``), which can only lower ``v`` and ``a``. When the start velocity is non-zero
  and not along ``dq``, the straight line is impossible: a 6-DOF Ruckig problem with phase
  synchronisation is solved instead (Ruckig falls back to time synchronisation if needed).
* **t > 0** (both moves): UR ignores ``v`` then; the trapezoid lasts exactly ``t``
  (``profiles.trapezoid_for_duration``). If the joint limits forbid that, the move is
  stretched (never faster than the hardware allows).
* **movel** (:func:`plan_movel`): the TCP moves on the straight base-frame line from the
  current FK pose to the goal, and the orientation turns about the fixed base-frame axis of
  ``R_goal R_start^T`` (a slerp), both driven by the same normalised parameter ``s / L``. The
  translation trapezoid uses ``v`` [m/s] and ``a`` [m/s^2]; the rotation trapezoid uses
  ``ROTATION_SPEED_RATIO * v`` [rad/s] and ``ROTATION_SPEED_RATIO * a`` [rad/s^2]. The longer of
  the two sets the motion (``s`` is then metres or radians) and the other follows along, so a
  pure rotation (translation ~0) runs at ``ROTATION_SPEED_RATIO * v`` rad/s. Before it starts
  the path is solved by IK at samples (``limits.path_check``); a path too fast for the joints'
  safety speed limits is slowed uniformly until it fits.
* **movep**: a lone movep is a movel (constant tool speed v with UR's ramps); its blends are
  planned by ``rtde_emu.physics.blend.plan_sequence``; movec lives in
  ``rtde_emu.physics.circular``.
* **stopj / stopl from a bare joint state** (:func:`plan_stop`, :func:`plan_stopl`, for speedj /
  speedl or a servo stream): the profile that brings the current joint velocity (or TCP twist)
  to zero at ``a``, along its direction.
"""

from __future__ import annotations

import math

import numpy as np
import ruckig
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import fk_flange, jacobian, matrix_to_rotvec, pose_to_matrix
from rtde_emu.physics.robots import UR3E, RobotModel
from rtde_emu.physics.trajectory.limits import check_joint_limits
from rtde_emu.physics.trajectory.motion import JointSpeedError, MotionError, Vec, check_positive
from rtde_emu.physics.trajectory.planned import JointMotion, LinearMotion
from rtde_emu.physics.trajectory.profiles import (
    REST,
    move_segment,
    run_ruckig,
    stop_segment,
    trapezoid_duration,
    trapezoid_for_duration,
)

_INF = math.inf
# movel rotation limits relative to the tool limits: w_max = ratio * v, alpha_max = ratio * a.
# Reported by a UR forum answer (rad/s = 4 x m/s); the script manual does not say.
ROTATION_SPEED_RATIO = 4.0
# Below this translation [m] / rotation [rad] a movel component counts as absent.
_MIN_TRANSLATION = 1e-7
_MIN_ROTATION = 1e-9
# How often a tool-space plan too fast for the joints is slowed before it is given up.
SLOWING_ROUNDS = 4


def _joint_caps(model: RobotModel, u: Vec, v: float, a: float) -> tuple[float, float]:
    """Path speed/acceleration caps so that every joint respects qd_max and qdd_max."""
    au = np.abs(u)
    nz = au > 1e-12
    vcap = float(np.min(np.asarray(model.qd_max)[nz] / au[nz]))
    acap = float(np.min(np.asarray(model.qdd_max)[nz] / au[nz]))
    return min(v, vcap), min(a, acap)


def plan_movej(
    q_start: FloatVec,
    q_goal: FloatVec,
    a: float,
    v: float,
    t: float = 0.0,
    qd_start: FloatVec | None = None,
    *,
    model: RobotModel = UR3E,
) -> JointMotion:
    """movej(q, a, v, t): synchronised joint move; see the module docstring for the profile.

    ``a`` [rad/s^2] and ``v`` [rad/s] apply to the leading joint; ``t > 0`` sets the duration.
    Joint speeds are capped at ``model.qd_max`` and accelerations at ``model.qdd_max``.
    """
    qs = np.asarray(q_start, dtype=np.float64).copy()
    qg = np.asarray(q_goal, dtype=np.float64).copy()
    if t > 0.0:
        check_positive("movej", t=t)
    else:
        check_positive("movej", a=a, v=v)
    if not (np.all(np.isfinite(qs)) and np.all(np.isfinite(qg))):
        raise ValueError("movej: joint positions must be finite numbers")
    check_joint_limits(model, qg, "movej")
    dq = qg - qs
    d = float(np.max(np.abs(dq)))
    qd0 = np.zeros(6) if qd_start is None else np.asarray(qd_start, dtype=np.float64)
    lead0 = float(np.max(np.abs(qd0)))
    along = lead0 < 1e-12
    if not along and d > 1e-12:
        proj = dq * float(qd0 @ dq) / float(dq @ dq)
        along = float(qd0 @ dq) >= 0.0 and float(np.max(np.abs(qd0 - proj))) < 1e-9
    if along:
        if d < 1e-12:
            return JointMotion(q0=qs, q_end=qg)
        u = dq / d
        sd0 = float(qd0 @ u / (u @ u)) if lead0 >= 1e-12 else 0.0
        if t > 0.0:
            v_t, a_t = trapezoid_for_duration(d, t, a if a > 0.0 else 0.0)
            v_c, a_c = _joint_caps(model, u, v_t, a_t)
            seg = move_segment(0.0, 0.0, sd0, d, v_c, a_c, t, "movej")
        else:
            v_c, a_c = _joint_caps(model, u, v, a)
            seg = move_segment(0.0, 0.0, sd0, d, v_c, a_c, 0.0, "movej")
        return JointMotion(q0=qs, u=u, segment=seg, s_end=d, q_end=qg)
    # Sideways start velocity: 6-DOF Ruckig, phase synchronised where possible.
    acc = a if a > 0.0 else float(np.min(model.qdd_max))
    vel = v if v > 0.0 else float(np.min(model.qd_max))
    inp = ruckig.InputParameter(6)
    inp.current_position = qs.tolist()
    inp.current_velocity = qd0.tolist()
    inp.current_acceleration = [0.0] * 6
    inp.target_position = qg.tolist()
    inp.target_velocity = [0.0] * 6
    inp.target_acceleration = [0.0] * 6
    inp.max_velocity = [min(vel, m) for m in model.qd_max]
    inp.max_acceleration = [min(acc, m) for m in model.qdd_max]
    inp.max_jerk = [_INF] * 6
    inp.synchronization = ruckig.Synchronization.Phase
    if t > 0.0:
        inp.minimum_duration = t
    return JointMotion(q0=qs, q_end=qg, nd=run_ruckig(inp, 6, "movej"))


def plan_stop(q: FloatVec, qd: FloatVec, a: float) -> JointMotion:
    """stopj(a) from a bare joint state: decelerate along ``qd`` until rest, leading joint at a."""
    check_positive("stopj", a=a)
    q0 = np.asarray(q, dtype=np.float64).copy()
    qd0 = np.asarray(qd, dtype=np.float64)
    lead = float(np.max(np.abs(qd0)))
    if lead < 1e-12:
        return JointMotion(q0=q0, q_end=q0)
    seg = stop_segment(0.0, 0.0, lead, a, "stopj")
    return JointMotion(q0=q0, u=qd0 / lead, segment=seg, s_end=_INF, q_end=None)


def _at_rest(model: RobotModel, q0: Vec, t0: NDArray[np.float64], tcp: FloatVec) -> LinearMotion:
    """A tool-space motion that does not move: done at once, at ``q0``."""
    return LinearMotion(
        model=model, q_start=q0, t_start=t0, dp=np.zeros(3), dw=np.zeros(3), length=0.0,
        segment=REST, tcp=tcp, unit_accel=1.0, q_end=q0,
    )  # fmt: skip


def linear_limits(d: float, th: float, a: float, v: float) -> tuple[float, float, float, float]:
    """Path length, its speed/accel limits and the stopl conversion for a tool-space move.

    ``d`` [m] is the translation, ``th`` [rad] the rotation. The governing component is the one
    whose own trapezoid takes longer; ``s`` is then in its unit (m or rad) and the other
    component follows.
    """
    k = ROTATION_SPEED_RATIO
    if d >= _MIN_TRANSLATION and trapezoid_duration(d, v, a) >= trapezoid_duration(
        th, k * v, k * a
    ):
        return d, v, a, 1.0
    return th, k * v, k * a, k


def plan_movel(
    model: RobotModel,
    q_start: FloatVec,
    pose_goal: FloatVec,
    a: float,
    v: float,
    t: float = 0.0,
    tcp: FloatVec = (0, 0, 0, 0, 0, 0),
    *,
    what: str = "movel",
) -> LinearMotion:
    """movel(pose, a, v, t): straight TCP line in the base frame; see the module docstring.

    ``a`` [m/s^2], ``v`` [m/s]; ``t > 0`` sets the duration. ``tcp`` is the active TCP offset.
    Raises MotionError (nothing has moved) when the goal or the path is not reachable, when the
    path would need a joint faster than its speed limit, or when it crosses a singularity.
    ``what`` names the command in error messages.
    """
    if t > 0.0:
        check_positive(what, t=t)
    else:
        check_positive(what, a=a, v=v)
    q0 = np.asarray(q_start, dtype=np.float64).copy()
    tcp_m = pose_to_matrix(tcp)
    t0 = fk_flange(model, q0) @ tcp_m
    t1 = pose_to_matrix(pose_goal)
    dp = t1[:3, 3] - t0[:3, 3]
    dw = np.array(matrix_to_rotvec(t1[:3, :3] @ t0[:3, :3].T))
    d = float(np.linalg.norm(dp))
    th = float(np.linalg.norm(dw))
    if d < _MIN_TRANSLATION and th < _MIN_ROTATION:
        return _at_rest(model, q0, t0, tcp)
    a_lim = a if a > 0.0 else 1.0
    v_lim = v if v > 0.0 else 1.0
    length, v_p, a_p, unit = linear_limits(d, th, a_lim, v_lim)
    n = int(min(64, max(8, math.ceil(d / 0.01 + th / 0.05))))
    # A time or a speed the joints cannot make is stretched until they can, as the
    # controller's trajectory limiter slows such a move (UR's client library: "Unfeasible
    # time constraints should simply result in speed scaling slowing down the robot"); see
    # the module docstring.
    for _ in range(SLOWING_ROUNDS):
        if t > 0.0:
            v_p, a_p = trapezoid_for_duration(length, t, a_p if a > 0.0 else 0.0)
            seg = move_segment(0.0, 0.0, 0.0, length, v_p, a_p, t, what)
        else:
            seg = move_segment(0.0, 0.0, 0.0, length, v_p, a_p, 0.0, what)
        motion = LinearMotion(
            model=model, q_start=q0, t_start=t0, dp=dp, dw=dw, length=length, segment=seg,
            tcp=tcp, unit_accel=unit, q_end=None,
        )  # fmt: skip
        motion.what = what
        try:
            motion.check_path(n, v_p, a_p)
            return motion
        except JointSpeedError as exc:
            if t > 0.0:
                t *= exc.ratio * 1.02
            else:
                k = exc.ratio * 1.02
                v_p, a_p = v_p / k, a_p / (k * k)
    raise MotionError(f"{what}: the path cannot be timed within the joint speed limits")


def plan_stopl(
    model: RobotModel,
    q: FloatVec,
    qd: FloatVec,
    a: float,
    tcp: FloatVec = (0, 0, 0, 0, 0, 0),
) -> LinearMotion:
    """stopl(a) from a bare joint state: keep the current TCP twist's direction, decelerate at a.

    The TCP twist ``J(q) qd`` fixes a straight line (and a rotation axis); the path parameter is
    the TCP travel [m], or the rotation [rad] when the tool mainly turns (then the deceleration
    is ``ROTATION_SPEED_RATIO * a`` rad/s^2, as for movel).
    """
    check_positive("stopl", a=a)
    q0 = np.asarray(q, dtype=np.float64).copy()
    t0 = fk_flange(model, q0) @ pose_to_matrix(tcp)
    twist = jacobian(model, q0, tcp) @ np.asarray(qd, dtype=np.float64)
    v_lin = float(np.linalg.norm(twist[:3]))
    w = float(np.linalg.norm(twist[3:]))
    k = ROTATION_SPEED_RATIO
    if v_lin < 1e-12 and w < 1e-12:
        return _at_rest(model, q0, t0, tcp)
    if v_lin * k >= w:
        speed, accel, unit = v_lin, a, 1.0
    else:
        speed, accel, unit = w, k * a, k
    length = speed * speed / (2.0 * accel)
    seg = stop_segment(0.0, 0.0, speed, accel, "stopl")
    return LinearMotion(
        model=model, q_start=q0, t_start=t0, dp=twist[:3] / speed * length,
        dw=twist[3:] / speed * length, length=length, segment=seg, tcp=tcp, unit_accel=unit,
        q_end=None,
    )  # fmt: skip


def plan_movep(
    model: RobotModel,
    q_start: FloatVec,
    pose_goal: FloatVec,
    a: float,
    v: float,
    r: float = 0.0,
    tcp: FloatVec = (0, 0, 0, 0, 0, 0),
) -> LinearMotion:
    """movep(pose, a, v, r): a move at constant tool speed ``v`` [m/s], ramps at ``a`` [m/s^2].

    A single movep runs exactly like a movel (straight line, same trapezoid); the blend radius
    ``r`` only matters between moves, which ``rtde_emu.physics.blend.plan_sequence`` plans.
    """
    del r  # a lone move ends at rest; see plan_sequence for blends
    return plan_movel(model, q_start, pose_goal, a, v, 0.0, tcp, what="movep")


__all__ = [
    "ROTATION_SPEED_RATIO",
    "SLOWING_ROUNDS",
    "linear_limits",
    "plan_movej",
    "plan_movel",
    "plan_movep",
    "plan_stop",
    "plan_stopl",
]
