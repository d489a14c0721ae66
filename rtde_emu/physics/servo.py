"""Streaming motions: speedj, speedl, servoj and servoc.

Theory of operation
-------------------
A streaming motion is commanded over and over (a URScript thread calls ``speedj`` or
``servoj`` in a loop, a client feeds new targets every cycle), so unlike a movej it has no
precomputed profile: each :meth:`step` moves the joint setpoint one tick towards the newest
command. Every class here implements :class:`rtde_emu.physics.trajectory.Motion` and the
controller drives it like any other motion; ``command(...)`` replaces the target without
breaking continuity (position and velocity carry over).

* **speedj** (:class:`SpeedJointMotion`): the joint velocity ramps to the target ``qd`` in a
  straight line in velocity space, the leading joint at ``a`` rad/s^2, then holds it.
* **speedl** (:class:`SpeedLinearMotion`): the same for the TCP twist in the base frame
  (linear part at ``a`` m/s^2, angular part at ``a_rot`` rad/s^2); joint speeds come from the
  inverse Jacobian at the current setpoint.
* **Expiry** (both speed motions). ``speedj(qd, a, t)`` keeps the speed for ``t`` seconds,
  or, without ``t``, until the target speed is reached; a caller that wants more must command
  again. When :data:`GRACE_S` passes after that without a new command the motion decelerates
  to rest at its last ``a`` and ends, as the robot does when a speed loop stops.
* **servoj** (:class:`ServoJointMotion`): tracks a stream of joint targets. Simplified
  control law (UR does not publish its own): the velocity is the target's velocity (the
  difference between successive targets over their period ``t``) plus the remaining error
  over ``tau = lookahead_time * 300 / gain`` (at least one tick). So the default
  ``lookahead_time=0.1, gain=300`` gives a 0.1 s time constant, and a higher gain or a
  shorter lookahead tracks tighter. Joint speed and acceleration are clipped at the model's
  limits. Without new targets it converges on the last one and ends there.
* **servoc** (:class:`ServoLinearMotion`): the TCP heads straight for the target pose at up to
  ``v`` m/s, accelerating and braking at ``a`` m/s^2 (braking so it arrives at rest); the
  orientation turns about the fixed axis of the remaining rotation, at the same fraction of
  the way. ``reached(r)`` tells when it is within the blend radius.

Joint limits: a setpoint outside ``model.q_min .. q_max``, a singular Jacobian, or a joint
speed above the model's limit in a tool-space motion raise :class:`MotionError`; the
controller turns that into a protective stop. The speed slider (``speed_scale``) scales time,
as for the other motions.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import (
    fk_flange,
    ik_nearest,
    jacobian,
    matrix_to_rotvec,
    pose_to_matrix,
    rotvec_to_matrix,
)
from rtde_emu.physics.robots import UR3E, RobotModel
from rtde_emu.physics.trajectory.limits import jumping_joint
from rtde_emu.physics.trajectory.motion import TICK, MotionError, Setpoint

Vec = NDArray[np.float64]

GRACE_S = 0.006
"""How long a speed motion keeps its speed after its command expired (3 ticks)."""

_EPS = 1e-12
_CONDITION_LIMIT = 1e8
_CONDITION_LIMIT_SQ = _CONDITION_LIMIT * _CONDITION_LIMIT


# The helpers below work on six-vectors every tick of a streaming motion: in Python floats
# where numpy's reductions (max, all, norm) would cost more than the arithmetic, with the same
# results to the bit (max and abs are exact; a 1-D norm is numpy's sqrt of the dot product).


def _vec(values: FloatVec, what: str) -> Vec:
    v = np.array(values, dtype=np.float64).reshape(-1)  # a copy
    if v.shape != (6,) or not all(map(math.isfinite, v.tolist())):
        raise ValueError(f"{what} needs 6 finite values")
    return v


def _lead(v: Vec) -> float:
    """The largest magnitude of ``v`` (its inf-norm)."""
    lead: float = max(map(abs, v.tolist()))
    return lead


def _check_limits(model: RobotModel, q: Vec, what: str) -> None:
    for j, (x, lo, hi) in enumerate(zip(q.tolist(), model.q_min, model.q_max, strict=True)):
        if x < lo - 1e-9 or x > hi + 1e-9:
            raise MotionError(f"{what}: joint {j} position limit reached ({x:.3f} rad)")


def _toward(current: Vec, target: Vec, max_step: float) -> Vec:
    """Move ``current`` towards ``target`` in a straight line, at most ``max_step`` (inf-norm)."""
    diff = target - current
    lead = _lead(diff)
    if lead <= max_step or lead < _EPS:
        return target.copy()
    return current + diff * (max_step / lead)


def _toward_norm(current: Vec, target: Vec, max_step: float) -> Vec:
    """As :func:`_toward`, with the Euclidean norm (tool-space vectors)."""
    diff = target - current
    n = math.sqrt(float(diff @ diff))
    if n <= max_step or n < _EPS:
        return target.copy()
    return current + diff * (max_step / n)


def _clamp_speed(model: RobotModel, qd: Vec) -> Vec:
    """``qd`` scaled down, direction kept, until no joint is faster than ``model.qd_max``."""
    over = max(abs(v) / m for v, m in zip(qd.tolist(), model.qd_max, strict=True))
    return qd / over if over > 1.0 else qd


def _check_accel(what: str, a: float) -> None:
    if not (a > 0 and math.isfinite(a)):
        raise ValueError(f"{what}: acceleration must be positive, got {a}")


def _joint_speeds(model: RobotModel, q: Vec, tcp: FloatVec, twist: Vec, what: str) -> Vec:
    j = jacobian(model, q, tcp)
    # The arm is at a singularity when the condition number s_max / s_min passes the limit.
    # ||J||_F ||J^-1||_F bounds it from above (each Frobenius norm bounds its 2-norm), so
    # where that product is within the limit the condition is met without the singular
    # values: an inverse and two dot products cost about half an SVD and a solve, and this
    # runs every tick of a speedl (the first one with cold caches: an SVD took ~130 us there).
    # Elsewhere (near a singularity, J not invertible, not finite) the SVD decides, as the
    # condition's definition does. The joint speeds are J^-1 times the twist: within a unit
    # in the last place of np.linalg.solve's.
    try:
        inv: Vec | None = cast(Vec, np.linalg.inv(j))
    except np.linalg.LinAlgError:
        inv = None
    if inv is None or not float(np.vdot(j, j)) * float(np.vdot(inv, inv)) <= _CONDITION_LIMIT_SQ:
        sv = np.linalg.svd(j, compute_uv=False)
        if not float(sv[0]) <= _CONDITION_LIMIT * float(sv[-1]):
            raise MotionError(f"{what}: the robot is at a singularity")
    qd = cast(Vec, inv @ twist if inv is not None else np.linalg.solve(j, twist))
    over = [abs(v) / m for v, m in zip(qd.tolist(), model.qd_max, strict=True)]
    if max(over) > 1.0 + 1e-9:
        k = over.index(max(over))
        raise MotionError(f"{what}: joint {k} would exceed its speed limit (near a singularity)")
    return qd


class _Streaming:
    """Common state of the streaming motions: the setpoint, time and the speed slider."""

    def __init__(self, model: RobotModel, q: FloatVec, qd: FloatVec) -> None:
        self._model = model
        self._q = _vec(q, "start q")
        self._qd = _vec(qd, "start qd")
        self._t = 0.0
        self._done = False
        self.speed_scale = 1.0

    @property
    def done(self) -> bool:
        return self._done

    @property
    def duration(self) -> float:
        return self._t if self._done else math.inf

    @property
    def elapsed(self) -> float:
        return self._t

    @property
    def q(self) -> Vec:
        return self._q.copy()

    @property
    def qd(self) -> Vec:
        return self._qd.copy()

    def _advance(self, q_new: Vec, qd_new: Vec, dt: float, what: str) -> Setpoint:
        _check_limits(self._model, q_new, what)
        qdd = (qd_new - self._qd) / dt if dt > 0 else np.zeros(6)
        self._q, self._qd = q_new, qd_new
        scale = self.speed_scale
        return q_new.copy(), qd_new * scale, qdd * (scale * scale)


class _SpeedMotion(_Streaming):
    """What speedj and speedl share: a target speed, approached at ``a``, held until the
    command expires, then a stop at the same ``a`` (module docstring, *Expiry*)."""

    def __init__(self, model: RobotModel, q: FloatVec, qd: FloatVec) -> None:
        super().__init__(model, q, qd)
        self._target = np.zeros(6)
        self._a = 1.0
        self._hold_until: float | None = None  # None: until the target speed is reached
        self._stopping = False

    @property
    def reached(self) -> bool:
        """The speed equals the commanded one."""
        raise NotImplementedError

    def _aim(self, target: Vec, a: float, t: float) -> None:
        """Take a new command: ``target`` at ``a``, held ``t`` s (0: until reached)."""
        self._target, self._a = target, float(a)
        self._hold_until = self._t + t if t > 0 else None
        self._stopping = False
        self._done = False

    def stop(self, a: float) -> None:
        """Decelerate to rest at ``a`` (speedj: rad/s^2 of the leading joint; speedl: m/s^2 of
        the tool); then the motion is done."""
        if not (a > 0 and math.isfinite(a)):
            raise ValueError(f"stop: deceleration must be positive, got {a}")
        self._target, self._a, self._stopping = np.zeros(6), float(a), True

    def _tick(self, dt: float) -> float:
        """Advance the clock by ``dt * speed_scale`` (returned) and stop an expired command."""
        dt_m = dt * self.speed_scale
        self._t += dt_m
        if not self._stopping:
            if self._hold_until is None and self.reached:
                self._hold_until = self._t
            if self._hold_until is not None and self._t > self._hold_until + GRACE_S:
                self.stop(self._a)
        return dt_m


class SpeedJointMotion(_SpeedMotion):
    """speedj: ramp the joint velocity to a target and hold it (see the module docstring)."""

    def __init__(self, q: FloatVec, qd: FloatVec, *, model: RobotModel = UR3E) -> None:
        super().__init__(model, q, qd)

    def command(self, qd: FloatVec, a: float, t: float = 0.0) -> None:
        """A new speedj(qd, a, t): ``a`` rad/s^2 (leading joint), ``t`` s (0: until reached)."""
        target = _vec(qd, "speedj qd")
        _check_accel("speedj", a)
        # beyond the limits: keep the direction, at the fastest allowed speed
        self._aim(_clamp_speed(self._model, target), a, t)

    @property
    def reached(self) -> bool:
        """The velocity equals the commanded one."""
        return _lead(self._qd - self._target) < 1e-9

    def step(self, dt: float = TICK) -> Setpoint:
        dt_m = self._tick(dt)
        qd_new = _toward(self._qd, self._target, self._a * dt_m)
        q_new = self._q + 0.5 * (self._qd + qd_new) * dt_m
        out = self._advance(q_new, qd_new, dt_m, "speedj")
        if self._stopping and not any(qd_new.tolist()):
            self._done = True
        return out


class SpeedLinearMotion(_SpeedMotion):
    """speedl: ramp the TCP twist (base frame) to a target and hold it."""

    def __init__(
        self,
        q: FloatVec,
        qd: FloatVec,
        *,
        tcp: FloatVec = (0, 0, 0, 0, 0, 0),
        model: RobotModel = UR3E,
    ) -> None:
        super().__init__(model, q, qd)
        self._tcp = tuple(float(x) for x in tcp)
        # from rest (a program's first speedl) the twist is zero: no Jacobian in that tick,
        # which also starts the program and wakes the physics (bench/headroom.py, target 8)
        moving = any(self._qd.tolist())
        self._twist: Vec = jacobian(model, self._q, self._tcp) @ self._qd if moving else np.zeros(6)
        self._a_rot = 1.0

    def command(self, xd: FloatVec, a: float, t: float = 0.0, a_rot: float | None = None) -> None:
        """A new speedl(xd, a, t, aRot): xd = (vx, vy, vz, wx, wy, wz) in the base frame."""
        target = _vec(xd, "speedl xd")
        _check_accel("speedl", a)
        self._aim(target, a, t)
        self._a_rot = float(a) if a_rot is None or a_rot <= 0 else float(a_rot)

    @property
    def twist(self) -> Vec:
        return self._twist.copy()

    @property
    def reached(self) -> bool:
        return _lead(self._twist - self._target) < 1e-9

    def stop(self, a: float) -> None:
        """stopl(a): decelerate the tool to rest at ``a`` m/s^2."""
        super().stop(a)
        self._a_rot = max(self._a_rot, float(a))

    def step(self, dt: float = TICK) -> Setpoint:
        dt_m = self._tick(dt)
        lin = _toward_norm(self._twist[:3], self._target[:3], self._a * dt_m)
        ang = _toward_norm(self._twist[3:], self._target[3:], self._a_rot * dt_m)
        self._twist = np.concatenate([lin, ang])
        if any(self._twist.tolist()):
            qd_new = _joint_speeds(self._model, self._q, self._tcp, self._twist, "speedl")
        else:
            qd_new = np.zeros(6)
        q_new = self._q + 0.5 * (self._qd + qd_new) * dt_m
        out = self._advance(q_new, qd_new, dt_m, "speedl")
        if self._stopping and not any(self._twist.tolist()):
            self._done = True
        return out


class ServoJointMotion(_Streaming):
    """servoj: follow a stream of joint targets (simplified law, see the module docstring)."""

    def __init__(self, q: FloatVec, qd: FloatVec, *, model: RobotModel = UR3E) -> None:
        super().__init__(model, q, qd)
        self._target = self._q.copy()
        self._target_v = np.zeros(6)
        self._period = TICK
        self._tau = 0.1
        self._fresh_until = 0.0

    def command(self, q: FloatVec, t: float, lookahead_time: float, gain: float) -> None:
        """A new servoj target ``q``, valid for ``t`` s, with UR's lookahead_time and gain."""
        target = _vec(q, "servoj q")
        if not (0.03 - 1e-9 <= lookahead_time <= 0.2 + 1e-9):
            raise ValueError(f"servoj: lookahead_time must be in [0.03, 0.2], got {lookahead_time}")
        if not (100 - 1e-9 <= gain <= 2000 + 1e-9):
            raise ValueError(f"servoj: gain must be in [100, 2000], got {gain}")
        period = max(float(t), TICK)
        # the target's own velocity: only from consecutive commands of one stream
        fresh = self._t <= self._fresh_until + GRACE_S
        self._target_v = (target - self._target) / period if fresh else np.zeros(6)
        self._target = target
        self._period = period
        self._tau = max(lookahead_time * 300.0 / gain, TICK)
        self._fresh_until = self._t + period
        self._done = False

    @property
    def target(self) -> Vec:
        return self._target.copy()

    def step(self, dt: float = TICK) -> Setpoint:
        dt_m = dt * self.speed_scale
        self._t += dt_m
        model = self._model
        # reference: the straight line from the previous target to this one over its period,
        # then the target itself (no extrapolation past a command: no overshoot)
        ahead = self._fresh_until - self._t
        ff = self._target_v if ahead > 0.0 else np.zeros(6)
        ref = self._target - ff * max(0.0, ahead)
        v_des = ff + (ref - self._q) / max(self._tau, dt_m)
        v_des = _clamp_speed(model, v_des)
        qd_new = _toward(self._qd, v_des, min(model.qdd_max) * dt_m)
        q_new = self._q + 0.5 * (self._qd + qd_new) * dt_m
        out = self._advance(q_new, qd_new, dt_m, "servoj")
        if (
            self._t > self._fresh_until + GRACE_S
            and _lead(self._target - q_new) < 1e-7
            and _lead(qd_new) < 1e-6
        ):
            self._done = True
        return out


class ServoLinearMotion(_Streaming):
    """servoc: head for a TCP pose in a straight line at up to ``v`` (see the module docstring)."""

    def __init__(
        self,
        q: FloatVec,
        qd: FloatVec,
        *,
        tcp: FloatVec = (0, 0, 0, 0, 0, 0),
        model: RobotModel = UR3E,
    ) -> None:
        super().__init__(model, q, qd)
        self._tcp = tuple(float(x) for x in tcp)
        self._tcp_m = pose_to_matrix(self._tcp)
        moving = any(self._qd.tolist())  # from rest: no Jacobian (as SpeedLinearMotion)
        twist = jacobian(model, self._q, self._tcp) @ self._qd if moving else np.zeros(6)
        self._speed = float(np.linalg.norm(twist[:3]))
        self._goal = self._pose()
        self._v = 0.25
        self._a = 1.2

    def _pose(self) -> NDArray[np.float64]:
        return fk_flange(self._model, self._q) @ self._tcp_m

    def command(self, pose: FloatVec, a: float, v: float) -> None:
        """A new servoc(pose, a, v) target; the pose must be reachable."""
        goal = pose_to_matrix(_vec(pose, "servoc pose"))
        if not (a > 0 and v > 0 and math.isfinite(a) and math.isfinite(v)):
            raise ValueError("servoc: a and v must be positive")
        if ik_nearest(self._model, goal, self._q, self._tcp) is None:
            raise MotionError("servoc: Inverse kinematics failed, the pose is not reachable")
        self._goal, self._a, self._v = goal, float(a), float(v)
        self._done = False

    def remaining(self) -> tuple[float, float]:
        """Distance (m) and rotation (rad) from the current setpoint to the target."""
        cur = self._pose()
        dp = self._goal[:3, 3] - cur[:3, 3]
        dw = matrix_to_rotvec(self._goal[:3, :3] @ cur[:3, :3].T)
        return float(np.linalg.norm(dp)), float(np.linalg.norm(dw))

    def reached(self, r: float = 0.0) -> bool:
        d, th = self.remaining()
        return (d <= max(r, 1e-6) and th <= 1e-5) or self._done

    def step(self, dt: float = TICK) -> Setpoint:
        dt_m = dt * self.speed_scale
        self._t += dt_m
        cur = self._pose()
        dp = self._goal[:3, 3] - cur[:3, 3]
        dw = np.array(matrix_to_rotvec(self._goal[:3, :3] @ cur[:3, :3].T))
        d, th = float(np.linalg.norm(dp)), float(np.linalg.norm(dw))
        # path length in metres, or in radians / 4 when the tool mainly turns
        length = max(d, th / 4.0)
        if length < 1e-9:
            self._speed = 0.0
            self._done = True
            return self._advance(self._q.copy(), np.zeros(6), dt_m, "servoc")
        brake = math.sqrt(2.0 * self._a * length)
        want = min(self._v, brake)
        speed = min(want, self._speed + self._a * dt_m) if want > self._speed else want
        travel = min(length, speed * dt_m)
        frac = travel / length
        nxt = np.eye(4)
        nxt[:3, :3] = rotvec_to_matrix(dw * frac) @ cur[:3, :3]
        nxt[:3, 3] = cur[:3, 3] + dp * frac
        q_new = ik_nearest(self._model, nxt, self._q, self._tcp)
        if q_new is None:
            raise MotionError("servoc: Inverse kinematics failed along the path")
        if jumping_joint(self._q, q_new, np.asarray(self._model.qd_max), dt_m) is not None:
            raise MotionError("servoc: joint jump (singularity along the path)")
        qd_new = (q_new - self._q) / dt_m if dt_m > 0 else np.zeros(6)
        self._speed = speed
        return self._advance(np.asarray(q_new, dtype=np.float64), qd_new, dt_m, "servoc")
