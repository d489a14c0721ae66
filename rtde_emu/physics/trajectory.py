"""Motion planning for movej, movel, movep, stopj and stopl on top of Ruckig.

Theory of operation
-------------------
Every move is a geometric path plus a one-dimensional time profile ``s(t)`` of the path
parameter, computed by Ruckig with unlimited jerk (``max_jerk = inf``; Ruckig 0.19 then plans
second-order, i.e. trapezoidal / triangular velocity profiles, exactly UR's movej/movel shape).

* **movej** (``JointMotion``): the path is the straight joint-space line
  ``q(s) = q_start + u * s`` with ``u = dq / max|dq|``, so ``s`` is the travel of the leading
  joint (the one with the largest ``|dq|``) and every joint starts, cruises and stops together
  (phase synchronisation). The leading joint follows UR's trapezoid with ``a`` and ``v``:
  duration ``d/v + v/a`` when ``d > v^2/a``, else ``2 sqrt(d/a)``. The path speed is further
  capped so that no joint exceeds ``model.qd_max`` / ``model.qdd_max`` (joint i moves at
  ``|u_i| * sdot``), which can only lower ``v`` and ``a``. When the start velocity is non-zero
  and not along ``dq``, the straight line is impossible: a 6-DOF Ruckig problem with phase
  synchronisation is solved instead (Ruckig falls back to time synchronisation if needed).
* **t > 0** (both moves): UR ignores ``v`` then. The emulator keeps ``a`` as the ramp
  acceleration and lowers the cruise speed so the trapezoid lasts exactly ``t``; if ``t`` is too
  short for ``a`` (``a t^2 < 4 d``) the profile becomes a triangle with ``a = 4 d / t^2``. If the
  joint limits forbid that, the move is stretched (never faster than the hardware allows).
* **movel** (``LinearMotion``): the TCP moves on the straight base-frame line from the current
  FK pose to the goal, and the orientation turns about the fixed base-frame axis of
  ``R_goal R_start^T`` (a slerp), both driven by the same normalised parameter ``s / L``. The
  translation trapezoid uses ``v`` [m/s] and ``a`` [m/s^2]; the rotation trapezoid uses
  ``ROTATION_SPEED_RATIO * v`` [rad/s] and ``ROTATION_SPEED_RATIO * a`` [rad/s^2]. The longer of
  the two sets the motion (``s`` is then metres or radians) and the other follows along, so a
  pure rotation (translation ~0) runs at ``ROTATION_SPEED_RATIO * v`` rad/s. Each tick solves IK
  nearest the previous joint setpoint; joint speeds come from the Jacobian.
* **Reachability**: before a movel starts, the goal and samples along the path are solved by
  IK; any failure or configuration flip raises ``MotionError`` and nothing moves. During the
  motion an IK failure, or a joint step above ``JOINT_JUMP_FACTOR * qd_max * dt`` in one tick
  (a wrist flip near a singularity), raises ``MotionError``; the controller turns that into a
  protective stop. The motion keeps its last good setpoint and never hands out NaN.
* **Limits** (UR3e: +-2 pi on every joint but the unlimited wrist 3; 180 deg/s on base,
  shoulder and elbow, 360 deg/s on the wrists). movej refuses a goal outside the position
  limits (its straight joint path then stays inside) and slows to the speed limits, as before.
  movel (and movep, movec) keeps its path but not always its speed: where the IK needs a joint
  faster than its safety limit at the planned path speed, the whole move is slowed uniformly
  until every joint fits, as the controller's trajectory limiter scales a move down rather
  than break a joint speed limit (URSim runs UR's client-library suite on a UR20, whose
  shoulder needs 2.6 rad/s at 2.5 m/s there, above its 2.3 rad/s limit). Choice: the slowing
  is done once, when the move is planned; the real limiter scales on the fly, so only the
  local shape of the speed profile differs. Next to a singularity the speed needed is
  unbounded and the move is refused instead (C204A7). A path whose IK branch
  would carry a limited joint past +-2 pi is refused with the joint-limit text (the nearest
  in-range solution would be a jump). Errors end with UR's controller texts: C150 "Position
  close to joint limits", C191A2 "Joint speed limit violated", C204A7 "Robot approaching
  singularity - Acceleration threshold failed"; a speed-limit breach next to a singular
  configuration (``kinematics.singularity`` with wide tolerances) is reported as C204A7.
* **movep**: a lone movep is a movel (constant tool speed v with UR's ramps); its blends are
  planned by ``rtde_emu.physics.blend.plan_sequence``; movec lives in
  ``rtde_emu.physics.circular``.
* **stopj / stopl**: ``stop(a)`` replaces the remaining profile by a Ruckig velocity-interface
  profile that brings the path speed to zero at ``a`` (leading joint rad/s^2 for joint motions,
  TCP m/s^2 for linear ones), along the same path, so the arm keeps its current direction. The
  deceleration is raised just enough never to run past the move's target (the target is the
  last point known to be reachable). ``plan_stop`` / ``plan_stopl`` build the same thing from a
  bare joint state (for speedj/speedl or a servo stream).
* **Speed slider**: ``speed_scale`` (0..1) scales time: each ``step(dt)`` advances the profile
  by ``dt * speed_scale`` and reports velocities times ``speed_scale`` and accelerations times
  ``speed_scale^2``. A stop issued while scaled converts ``a`` so the wall-clock deceleration is
  ``a``. Note: changes of the scale act instantly here; UR ramps the slider, which the
  controller may emulate by ramping ``speed_scale``.
"""

from __future__ import annotations

import atexit
import math
import weakref
from dataclasses import dataclass
from typing import Protocol, cast, runtime_checkable

import numpy as np
import ruckig
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import (
    fk_flange,
    ik_all,
    ik_nearest,
    jacobian,
    matrix_to_rotvec,
    pose_to_matrix,
    singularity,
)
from rtde_emu.physics.robots import UR3E, RobotModel

Vec = NDArray[np.float64]
Setpoint = tuple[Vec, Vec, Vec]

# Controller period [s]; the default step.
TICK = 0.002
# movel rotation limits relative to the tool limits: w_max = ratio * v, alpha_max = ratio * a.
# Reported by a UR forum answer (rad/s = 4 x m/s); the script manual does not say.
ROTATION_SPEED_RATIO = 4.0
# Below this translation [m] / rotation [rad] a movel component counts as absent.
_MIN_TRANSLATION = 1e-7
_MIN_ROTATION = 1e-9
# A joint step above this many times qd_max * dt in one tick is a jump -> MotionError.
JOINT_JUMP_FACTOR = 1.5
# Path check before a movel: at most this joint change between neighbouring samples.
_MAX_SAMPLE_JUMP = 0.5 * math.pi
_INF = math.inf


class MotionError(Exception):
    """A move cannot be planned or continued; the message is UR-style text for the log."""


class JointSpeedError(MotionError):
    """A path would need a joint faster than its safety limit; ``ratio`` is by how much."""

    def __init__(self, text: str, ratio: float) -> None:
        super().__init__(text)
        self.ratio = ratio


# UR's joint names, as the controller's messages spell them.
JOINT_NAMES = ("Base", "Shoulder", "Elbow", "Wrist 1", "Wrist 2", "Wrist 3")
# UR controller message texts (code, then text) that the planner's errors end with.
MSG_JOINT_LIMITS = "C150: Position close to joint limits"
MSG_SINGULARITY = (
    "C204A7: Path sanity check failed: Robot approaching singularity - "
    "Acceleration threshold failed"
)
MSG_JOINT_SPEED = "C191A2: Safety system violation: Joint speed limit violated"
# A movel whose IK path needs a joint faster than its safety limit is refused. The limit is
# PolyScope's default safety joint speed limit: the joint's nominal maximum plus 11 deg/s
# (191 deg/s for a 180 deg/s joint, as the e-series safety settings show by default). UR's
# client library moves a UR5e linearly at up to 3.18 rad/s on a wrist (above its nominal
# 3.14 rad/s) and URSim runs it.
SAFETY_SPEED_MARGIN = 11.0 * math.pi / 180.0


def safety_speed_limits(model: RobotModel) -> NDArray[np.float64]:
    """The default safety joint speed limits (rad/s) a linear move is checked against."""
    limits: NDArray[np.float64] = np.asarray(model.qd_max) + SAFETY_SPEED_MARGIN
    return limits


@runtime_checkable
class Motion(Protocol):
    """What the controller drives every tick."""

    speed_scale: float

    @property
    def done(self) -> bool: ...

    @property
    def duration(self) -> float: ...

    @property
    def elapsed(self) -> float: ...

    def step(self, dt: float = TICK) -> Setpoint: ...

    def stop(self, a: float) -> None: ...


# ---------------------------------------------------------------------------------------------
# One-dimensional path profiles
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Segment:
    """Profile ``s(t)`` of the path parameter, valid from motion time ``t0``."""

    t0: float
    traj: _Profile | None  # None: at rest at s_rest
    s_rest: float = 0.0

    @property
    def duration(self) -> float:
        return 0.0 if self.traj is None else float(self.traj.duration)

    @property
    def end(self) -> float:
        return self.t0 + self.duration

    def at(self, t: float) -> tuple[float, float, float]:
        if self.traj is None:
            return self.s_rest, 0.0, 0.0
        tau = t - self.t0
        if tau >= self.traj.duration:
            p, _, _ = self.traj.at_time(self.traj.duration)
            return p[0], 0.0, 0.0
        p, v, a = self.traj.at_time(max(0.0, tau))
        return p[0], v[0], a[0]


class _Profile:
    """A computed ``ruckig.Trajectory``, let go of at interpreter exit.

    A motion can outlive its robot's use to the very end of the process: the controller that
    drives it is held by a thread that is never unwound (a daemon thread's frame, an idle
    worker's last job), or simply still in use when the process exits. A Ruckig trajectory
    still alive when the interpreter tears down its modules makes nanobind report "leaked
    instances ... ruckig.Trajectory" (and every type and function of the module with it). So
    every profile is registered (weakly: no lifetime changes) and :func:`_release_all` drops
    the trajectories at exit; a profile released so holds its end state (rest at the goal),
    in case a daemon thread still steps it in the last moments. The tick pays one Python
    call per sample for this.
    """

    __slots__ = ("__weakref__", "_end", "_traj", "duration")

    def __init__(self, traj: ruckig.Trajectory) -> None:
        self._traj: ruckig.Trajectory | None = traj
        self._end: tuple[list[float], list[float], list[float]] | None = None
        self.duration = float(traj.duration)
        _LIVE_PROFILES.add(self)

    def at_time(self, t: float) -> tuple[list[float], list[float], list[float]]:
        traj = self._traj
        if traj is None:  # released at exit
            return self._end  # type: ignore[return-value]
        return traj.at_time(t)  # type: ignore[no-any-return]

    def release(self) -> None:
        traj = self._traj
        if traj is not None:
            p, v, _ = traj.at_time(self.duration)
            self._end = (list(p), [0.0] * len(v), [0.0] * len(v))
            self._traj = None


_LIVE_PROFILES: weakref.WeakSet[_Profile] = weakref.WeakSet()


@atexit.register
def _release_all() -> None:
    """Drop every Ruckig trajectory still alive before the interpreter frees its modules."""
    for profile in list(_LIVE_PROFILES):
        profile.release()


def _run_ruckig(inp: ruckig.InputParameter, dofs: int, what: str) -> _Profile:
    traj = ruckig.Trajectory(dofs)
    try:
        result = ruckig.Ruckig(dofs).calculate(inp, traj)
    except RuntimeError as exc:  # ruckig.RuckigError derives from RuntimeError
        raise MotionError(f"{what}: trajectory generation failed ({exc})") from exc
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise MotionError(f"{what}: trajectory generation failed ({result.name})")
    return _Profile(traj)


def _move_segment(
    t0: float, s0: float, sd0: float, s_goal: float, v: float, a: float, t_min: float, what: str
) -> _Segment:
    """Time-optimal (or at least ``t_min`` long) rest-to-rest profile in the path parameter."""
    if abs(s_goal - s0) < 1e-15 and abs(sd0) < 1e-15:
        return _Segment(t0, None, s_goal)
    inp = ruckig.InputParameter(1)
    inp.current_position = [s0]
    inp.current_velocity = [sd0]
    inp.current_acceleration = [0.0]
    inp.target_position = [s_goal]
    inp.target_velocity = [0.0]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [v]
    inp.max_acceleration = [a]
    inp.max_jerk = [_INF]
    if t_min > 0.0:
        inp.minimum_duration = t_min
    return _Segment(t0, _run_ruckig(inp, 1, what), s_goal)


def _stop_segment(t0: float, s0: float, sd0: float, a: float, what: str) -> _Segment:
    """Decelerate the path speed ``sd0`` to zero at ``a`` (Ruckig velocity interface)."""
    if abs(sd0) < 1e-15:
        return _Segment(t0, None, s0)
    inp = ruckig.InputParameter(1)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position = [s0]
    inp.current_velocity = [sd0]
    inp.current_acceleration = [0.0]
    inp.target_velocity = [0.0]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [max(abs(sd0), 1e-9)]
    inp.max_acceleration = [a]
    inp.max_jerk = [_INF]
    return _Segment(t0, _run_ruckig(inp, 1, what), s0)


def _trapezoid_for_duration(d: float, t: float, a: float) -> tuple[float, float]:
    """Cruise speed and acceleration of the trapezoid covering ``d`` in exactly ``t``.

    Keeps ``a`` when ``a t^2 >= 4 d`` (cruise ``v = (a t - sqrt(a^2 t^2 - 4 a d)) / 2``),
    otherwise the triangle with ``a = 4 d / t^2``, ``v = 2 d / t``.
    """
    if a > 0.0 and a * t * t >= 4.0 * d:
        v = 0.5 * (a * t - math.sqrt(max(0.0, a * a * t * t - 4.0 * a * d)))
        return v, a
    return 2.0 * d / t, 4.0 * d / (t * t)


def _check_positive(what: str, **values: float) -> None:
    for name, val in values.items():
        if not (val > 0.0 and math.isfinite(val)):
            raise ValueError(f"{what}: {name} must be a positive number, got {val}")


def _stop_accel(a: float, scale: float, s: float, sd: float, s_end: float) -> float | None:
    """Path deceleration for a stop request ``a`` (wall clock) that does not pass ``s_end``.

    None means the plan is already at its end: keep it.
    """
    a_m = a / (scale * scale) if scale > 1e-6 else a
    remaining = s_end - s
    if math.isfinite(remaining) and sd > 0.0:
        if remaining <= 1e-12:
            return None
        a_m = max(a_m, sd * sd / (2.0 * remaining))
    return a_m


# ---------------------------------------------------------------------------------------------
# Joint-space motion
# ---------------------------------------------------------------------------------------------


class JointMotion:
    """A movej / stopj in progress; implements :class:`Motion`.

    Either a straight joint-space line ``q0 + u * s(t)`` (``u`` has max-norm 1, so ``s`` is the
    leading joint's travel) or, when started with a sideways velocity, a 6-DOF Ruckig
    trajectory. ``stop`` always turns it into a line along the current velocity.
    """

    def __init__(
        self,
        *,
        q0: Vec,
        u: Vec,
        segment: _Segment,
        s_end: float,
        q_end: Vec | None,
        nd: _Profile | None = None,
    ) -> None:
        self._q0 = q0
        self._u = u
        self._seg = segment
        self._s_end = s_end
        self._q_end = q_end
        self._nd = nd
        self._t = 0.0
        self.speed_scale = 1.0

    @property
    def duration(self) -> float:
        """Total motion time of the current plan [s] (at speed_scale 1)."""
        return float(self._nd.duration) if self._nd is not None else self._seg.end

    @property
    def elapsed(self) -> float:
        return self._t

    @property
    def done(self) -> bool:
        return self._t >= self.duration

    @property
    def q_target(self) -> Vec:
        """Where the current plan comes to rest."""
        if self._q_end is not None:
            return self._q_end.copy()
        return self.sample(self.duration)[0]

    def sample(self, t: float) -> Setpoint:
        """Position, velocity, acceleration at motion time ``t`` (unscaled derivatives)."""
        t = min(max(t, 0.0), self.duration)
        if self._nd is not None:
            p, v, a = self._nd.at_time(t)
            if t >= self.duration:
                return np.array(p), np.zeros(6), np.zeros(6)
            return np.array(p), np.array(v), np.array(a)
        if t >= self.duration and self._q_end is not None:
            return self._q_end.copy(), np.zeros(6), np.zeros(6)
        s, sd, sdd = self._seg.at(t)
        return self._q0 + self._u * s, self._u * sd, self._u * sdd

    def step(self, dt: float = TICK) -> Setpoint:
        """Advance by ``dt * speed_scale`` and return the setpoint for the next tick."""
        scale = self.speed_scale
        self._t = min(self._t + dt * scale, self.duration)
        q, qd, qdd = self.sample(self._t)
        return q, qd * scale, qdd * (scale * scale)

    def stop(self, a: float) -> None:
        """stopj(a): decelerate along the current direction at ``a`` rad/s^2 (leading joint)."""
        _check_positive("stopj", a=a)
        if self.done:
            return
        if self._nd is not None:
            q, qd, _ = self.sample(self._t)
            lead = float(np.max(np.abs(qd)))
            self._nd = None
            self._q_end = None
            self._q0 = q
            self._u = qd / lead if lead > 0.0 else np.zeros(6)
            self._s_end = _INF
            s, sd = 0.0, lead
        else:
            s, sd, _ = self._seg.at(self._t)
        a_m = _stop_accel(a, self.speed_scale, s, sd, self._s_end)
        if a_m is None:
            return
        self._seg = _stop_segment(self._t, s, sd, a_m, "stopj")
        if s + 0.5 * sd * sd / a_m < self._s_end - 1e-12:
            self._q_end = None


def check_joint_limits(model: RobotModel, q: FloatVec, what: str) -> None:
    """Raise MotionError when ``q`` leaves the joint position limits (wrist 3 may be unlimited)."""
    for j in range(6):
        if j == 5 and model.wrist3_unlimited:
            continue
        lo, hi = model.q_min[j], model.q_max[j]
        if not (lo - 1e-9 <= float(q[j]) <= hi + 1e-9):
            raise MotionError(
                f"{what}: {JOINT_NAMES[j]} target {float(q[j]):.4f} rad is outside its limits "
                f"[{lo:.4f}, {hi:.4f}] rad. {MSG_JOINT_LIMITS}"
            )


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
        _check_positive("movej", t=t)
    else:
        _check_positive("movej", a=a, v=v)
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
            return JointMotion(
                q0=qs, u=np.zeros(6), segment=_Segment(0.0, None, 0.0), s_end=0.0, q_end=qg
            )
        u = dq / d
        sd0 = float(qd0 @ u / (u @ u)) if lead0 >= 1e-12 else 0.0
        if t > 0.0:
            v_t, a_t = _trapezoid_for_duration(d, t, a if a > 0.0 else 0.0)
            v_c, a_c = _joint_caps(model, u, v_t, a_t)
            seg = _move_segment(0.0, 0.0, sd0, d, v_c, a_c, t, "movej")
        else:
            v_c, a_c = _joint_caps(model, u, v, a)
            seg = _move_segment(0.0, 0.0, sd0, d, v_c, a_c, 0.0, "movej")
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
    traj = _run_ruckig(inp, 6, "movej")
    return JointMotion(
        q0=qs, u=np.zeros(6), segment=_Segment(0.0, None, 0.0), s_end=0.0, q_end=qg, nd=traj
    )


def plan_stop(q: FloatVec, qd: FloatVec, a: float) -> JointMotion:
    """stopj(a) from a bare joint state: decelerate along ``qd`` until rest, leading joint at a."""
    _check_positive("stopj", a=a)
    q0 = np.asarray(q, dtype=np.float64).copy()
    qd0 = np.asarray(qd, dtype=np.float64)
    lead = float(np.max(np.abs(qd0)))
    if lead < 1e-12:
        return JointMotion(
            q0=q0, u=np.zeros(6), segment=_Segment(0.0, None, 0.0), s_end=0.0, q_end=q0
        )
    seg = _stop_segment(0.0, 0.0, lead, a, "stopj")
    return JointMotion(q0=q0, u=qd0 / lead, segment=seg, s_end=_INF, q_end=None)


# ---------------------------------------------------------------------------------------------
# Linear (tool-space) motion
# ---------------------------------------------------------------------------------------------


class LinearMotion:
    """A movel / stopl in progress; implements :class:`Motion`.

    TCP pose at path parameter s: ``p = p0 + dp * s/L``, ``R = exp([dw] s/L) R0`` (base frame).
    ``unit_accel`` converts a stopl deceleration [m/s^2] into the path unit (1 when ``s`` is in
    metres, ``ROTATION_SPEED_RATIO`` when the rotation leads and ``s`` is in radians).
    """

    def __init__(
        self,
        *,
        model: RobotModel,
        q_start: Vec,
        t_start: NDArray[np.float64],
        dp: Vec,
        dw: Vec,
        length: float,
        segment: _Segment,
        tcp: FloatVec,
        unit_accel: float,
        q_end: Vec | None,
    ) -> None:
        self._model = model
        self._tcp = tuple(float(x) for x in tcp)
        self._p0 = t_start[:3, 3].copy()
        self._r0 = t_start[:3, :3].copy()
        self._dp = dp
        self._dw = dw
        self._len = length
        self._seg = segment
        self._s_end = length
        self._unit_accel = unit_accel
        self._q = q_start.copy()
        self._qd = np.zeros(6)
        self._q_end = q_end
        self._t = 0.0
        self._qd_max = np.asarray(model.qd_max)
        self.speed_scale = 1.0
        self.what = "movel"  # the command name in error messages
        # R(s) R0 = R0 + sin(a) K R0 + (1 - cos(a)) K^2 R0 with a = |dw| s/L (Rodrigues about
        # the fixed axis of dw, K its cross-product matrix): two products once, not per tick
        angle = float(np.linalg.norm(dw))
        self._angle = angle
        if angle > 1e-12:
            kx, ky, kz = (float(v) / angle for v in dw)
            k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
            self._k_r0 = k @ self._r0
            self._k2_r0 = k @ self._k_r0
        self._pose_template = np.eye(4)
        self._twist_unit = np.concatenate([dp, dw]) / length if length > 0.0 else np.zeros(6)

    @property
    def duration(self) -> float:
        return self._seg.end

    @property
    def length(self) -> float:
        """Path length in the path unit (m, or rad when the rotation leads)."""
        return self._len

    @property
    def elapsed(self) -> float:
        return self._t

    @property
    def done(self) -> bool:
        return self._t >= self.duration

    @property
    def q(self) -> Vec:
        """The last joint setpoint."""
        return self._q.copy()

    def pose_matrix(self, s: float) -> NDArray[np.float64]:
        """TCP transform at path parameter ``s``."""
        lam = s / self._len if self._len > 0.0 else 0.0
        t = self._pose_template.copy()
        a = self._angle * lam
        if a > 1e-12:
            t[:3, :3] = self._r0 + math.sin(a) * self._k_r0 + (1.0 - math.cos(a)) * self._k2_r0
        else:
            t[:3, :3] = self._r0
        t[:3, 3] = self._p0 + self._dp * lam
        return t

    def unit_twist(self, s: float) -> Vec:
        """TCP twist (v, w) in the base frame per unit of path speed at path parameter ``s``."""
        return self._twist_unit.copy()

    def tcp_pose_at(self, t: float) -> NDArray[np.float64]:
        """TCP transform the plan prescribes at motion time ``t``."""
        return self.pose_matrix(self._seg.at(min(max(t, 0.0), self.duration))[0])

    def tcp_twist_at(self, t: float) -> Vec:
        """TCP twist (v, w) the plan prescribes at motion time ``t`` (unscaled)."""
        s, sd, _ = self._seg.at(min(max(t, 0.0), self.duration))
        return self.unit_twist(s) * sd

    def sample(self, t: float) -> Setpoint:
        """Setpoint at motion time ``t``, solved nearest the last stepped joints (no advance)."""
        return self._solve(min(max(t, 0.0), self.duration), 0.0, 1.0, commit=False)

    def step(self, dt: float = TICK) -> Setpoint:
        """Advance by ``dt * speed_scale``; raise MotionError on IK failure or a joint jump."""
        scale = self.speed_scale
        t_new = min(self._t + dt * scale, self.duration)
        out = self._solve(t_new, dt, scale, commit=True)
        self._t = t_new
        return out

    def follow(self, t: float, q: FloatVec, qd: FloatVec) -> None:
        """Move the plan's clock to ``t`` with a setpoint solved elsewhere (blends).

        The next ``step`` continues from ``q`` (IK nearest it, jump check against it).
        """
        self._t = min(max(t, 0.0), self.duration)
        self._q = np.asarray(q, dtype=np.float64).copy()
        self._qd = np.asarray(qd, dtype=np.float64).copy()

    def _solve(self, t: float, dt: float, scale: float, *, commit: bool) -> Setpoint:
        s, sd, _ = self._seg.at(t)
        at_end = t >= self.duration
        if at_end and self._q_end is not None and s >= self._s_end - 1e-12:
            q = self._q_end.copy()
        else:
            q_sol = ik_nearest(self._model, self.pose_matrix(s), self._q, self._tcp)
            if q_sol is None:
                raise MotionError(
                    f"{self.what}: Inverse kinematics failed, the pose is not reachable"
                )
            q = q_sol
        if dt > 0.0:
            jump = np.abs(q - self._q)
            if np.any(jump > JOINT_JUMP_FACTOR * self._qd_max * dt + 1e-9):
                out = beyond_limits(self._model, self.pose_matrix(s), self._q, self._tcp)
                if out is not None:
                    raise _limit_error(self.what, out, "in one step")
                j = int(np.argmax(jump / self._qd_max))
                raise jump_error(self._model, self.what, j, float(jump[j]), q, "in one step")
        if at_end or sd == 0.0 or self._len == 0.0:
            qd = np.zeros(6)
        else:
            twist = self.unit_twist(s) * (sd * scale)
            try:
                qd = cast(Vec, np.linalg.solve(jacobian(self._model, q, self._tcp), twist))
            except np.linalg.LinAlgError:
                qd = (q - self._q) / dt if dt > 0.0 else np.zeros(6)
        qdd = (qd - self._qd) / dt if dt > 0.0 else np.zeros(6)
        if commit:
            self._q, self._qd = q, qd
        return q.copy(), qd, qdd

    def stop(self, a: float) -> None:
        """stopl(a): decelerate along the line at ``a`` m/s^2 (see ``unit_accel``)."""
        _check_positive("stopl", a=a)
        if self.done:
            return
        s, sd, _ = self._seg.at(self._t)
        a_m = _stop_accel(a * self._unit_accel, self.speed_scale, s, sd, self._s_end)
        if a_m is None:
            return
        self._seg = _stop_segment(self._t, s, sd, a_m, "stopl")
        if s + 0.5 * sd * sd / a_m < self._s_end - 1e-12:
            self._q_end = None


def _linear_limits(d: float, th: float, a: float, v: float) -> tuple[float, float, float, float]:
    """Path length, its speed/accel limits and the stopl conversion for a movel.

    The governing component is the one whose own trapezoid takes longer; ``s`` is then in its
    unit (m or rad) and the other component follows.
    """
    k = ROTATION_SPEED_RATIO

    def trap(dist: float, vv: float, aa: float) -> float:
        if dist <= 0.0:
            return 0.0
        return dist / vv + vv / aa if dist > vv * vv / aa else 2.0 * math.sqrt(dist / aa)

    if d >= _MIN_TRANSLATION and trap(d, v, a) >= trap(th, k * v, k * a):
        return d, v, a, 1.0
    return th, k * v, k * a, k


def jump_error(
    model: RobotModel, what: str, j: int, jump: float, q: Vec, where: str
) -> MotionError:
    """The error for a joint that would jump: a 2*pi unwrap is a joint limit, else a singularity.

    Near a joint limit the IK solution nearest the path wraps a full turn; anywhere else a jump
    means the path crosses a singularity (wrist flip, shoulder or elbow branch change).
    """
    limited = not (j == 5 and model.wrist3_unlimited)
    if limited and abs(jump - 2.0 * math.pi) < 0.5 * math.pi:
        return MotionError(
            f"{what}: {JOINT_NAMES[j]} would leave its position limits {where}. {MSG_JOINT_LIMITS}"
        )
    kind = singularity(model, q, shoulder_tol=0.05, elbow_tol=0.1, wrist_tol=0.1) or "wrist"
    return MotionError(
        f"{what}: {JOINT_NAMES[j]} would jump {jump:.3f} rad {where} ({kind} singularity). "
        f"{MSG_SINGULARITY}"
    )


def beyond_limits(
    model: RobotModel, t_tcp: NDArray[np.float64], q_near: Vec, tcp: FloatVec
) -> int | None:
    """The limited joint that the IK branch continuing from ``q_near`` would push out of range.

    ``ik_nearest`` only returns solutions inside the joint limits, so where the natural
    continuation of a path leaves them it picks a distant solution instead (a jump). This looks
    for the solution nearest ``q_near`` without the limits: if it is close and out of range, the
    path leaves the joint limits there (rather than crossing a singularity).
    """
    flange = t_tcp @ np.linalg.inv(pose_to_matrix(tcp)) if any(tcp) else t_tcp
    best: tuple[float, Vec] | None = None
    for sol in ik_all(model, flange, q6_free=float(q_near[5])):
        q = sol + 2.0 * math.pi * np.round((q_near - sol) / (2.0 * math.pi))
        dist = float(np.max(np.abs(q - q_near)))
        if best is None or dist < best[0]:
            best = (dist, q)
    if best is None or best[0] > _MAX_SAMPLE_JUMP:
        return None
    for j in range(6):
        if j == 5 and model.wrist3_unlimited:
            continue
        if not (model.q_min[j] - 1e-9 <= best[1][j] <= model.q_max[j] + 1e-9):
            return j
    return None


def _limit_error(what: str, j: int, where: str) -> MotionError:
    return MotionError(
        f"{what}: {JOINT_NAMES[j]} would leave its position limits {where}. {MSG_JOINT_LIMITS}"
    )


def _profile_speed(s: float, length: float, v: float, a: float) -> float:
    """Path speed of the rest-to-rest trapezoid (v, a) over ``length`` at path position ``s``."""
    ramp_in = math.sqrt(2.0 * a * max(s, 0.0))
    ramp_out = math.sqrt(2.0 * a * max(length - s, 0.0))
    return max(0.0, min(v, ramp_in, ramp_out))


def _follow_finely(
    model: RobotModel,
    motion: LinearMotion,
    q: Vec,
    s_from: float,
    s_to: float,
    tcp: FloatVec,
    depth: int = 0,
) -> Vec | None:
    """The joints at path position ``s_to``, followed from ``q`` at ``s_from`` by halving the
    step until no step jumps (at most 2^7 steps); None where the path really leaves its branch
    (a singularity or a joint limit: the caller reports which)."""
    q_new = ik_nearest(model, motion.pose_matrix(s_to), q, tcp)
    if q_new is None:
        return None
    if float(np.max(np.abs(q_new - q))) <= _MAX_SAMPLE_JUMP / 4.0:
        return q_new
    if depth >= 7:
        return None
    mid = 0.5 * (s_from + s_to)
    q_mid = _follow_finely(model, motion, q, s_from, mid, tcp, depth + 1)
    if q_mid is None:
        return None
    return _follow_finely(model, motion, q_mid, mid, s_to, tcp, depth + 1)


def _path_check(
    model: RobotModel, motion: LinearMotion, q_start: Vec, n: int, v_path: float, a_path: float
) -> Vec:
    """Solve IK at ``n`` samples along the path; return the goal joints or raise MotionError.

    Besides reachability, each sample's joint speeds at the planned path speed (the trapezoid
    ``v_path``/``a_path`` evaluated at that point of the path) must stay within ``qd_max``: a
    linear move is not slowed to respect the joint speed limits, it is refused (see the module
    docstring). A sample where the Jacobian is singular, or where the speed limit is broken
    next to a singular configuration, is reported as a singularity.
    """
    what = motion.what
    length = motion.length
    tcp = motion._tcp
    if ik_nearest(model, motion.pose_matrix(length), q_start, tcp) is None:
        raise MotionError(f"{what}: Inverse kinematics failed, the target pose is not reachable")
    qd_max = safety_speed_limits(model)
    q = q_start
    worst = 0.0
    too_fast: MotionError | None = None  # raised once the whole path is known to be reachable
    for i in range(1, n + 1):
        s = length * i / n
        pct = f"at {100 * i / n:.0f}% of the path"
        q_new = ik_nearest(model, motion.pose_matrix(s), q, tcp)
        if q_new is None:
            raise MotionError(f"{what}: Inverse kinematics failed, the path is not reachable {pct}")
        jump = np.abs(q_new - q)
        if float(np.max(jump)) > _MAX_SAMPLE_JUMP:
            # between two coarse samples the nearest solution may belong to another branch
            # although the path itself stays on its own (a folded big arm's wrist turning
            # quickly): follow it in finer steps before calling it a jump
            q_fine = _follow_finely(model, motion, q, length * (i - 1) / n, s, tcp)
            if q_fine is None:
                out = beyond_limits(model, motion.pose_matrix(s), q, tcp)
                if out is not None:
                    raise _limit_error(what, out, pct)
                j = int(np.argmax(jump))
                raise jump_error(model, what, j, float(jump[j]), q_new, pct)
            q_new = q_fine
        q = q_new
        s_mid = length * (i - 0.5) / n
        sd = _profile_speed(s_mid, length, v_path, a_path)
        if sd <= 0.0 or (too_fast is not None and not isinstance(too_fast, JointSpeedError)):
            continue
        try:
            qd_unit = np.linalg.solve(jacobian(model, q, tcp), motion.unit_twist(s_mid))
        except np.linalg.LinAlgError:
            raise MotionError(f"{what}: Position in singularity {pct}. {MSG_SINGULARITY}") from None
        ratio = np.abs(qd_unit) * sd / qd_max
        j = int(np.argmax(ratio))
        if ratio[j] > 1.0:
            kind = singularity(model, q, shoulder_tol=0.05, elbow_tol=0.1, wrist_tol=0.1)
            if kind is not None:
                too_fast = MotionError(
                    f"{what}: the path passes close to a {kind} singularity {pct}. "
                    f"{MSG_SINGULARITY}"
                )
            elif ratio[j] > worst:
                worst = float(ratio[j])
                if too_fast is None or isinstance(too_fast, JointSpeedError):
                    too_fast = JointSpeedError(
                        f"{what}: {JOINT_NAMES[j]} would need {abs(qd_unit[j]) * sd:.2f} rad/s "
                        f"{pct}, above its {float(qd_max[j]):.2f} rad/s limit. "
                        f"{MSG_JOINT_SPEED}",
                        worst,
                    )
    if too_fast is not None:
        raise too_fast
    return q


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
        _check_positive(what, t=t)
    else:
        _check_positive(what, a=a, v=v)
    q0 = np.asarray(q_start, dtype=np.float64).copy()
    tcp_m = pose_to_matrix(tcp)
    t0 = fk_flange(model, q0) @ tcp_m
    t1 = pose_to_matrix(pose_goal)
    dp = t1[:3, 3] - t0[:3, 3]
    dw = np.array(matrix_to_rotvec(t1[:3, :3] @ t0[:3, :3].T))
    d = float(np.linalg.norm(dp))
    th = float(np.linalg.norm(dw))
    if d < _MIN_TRANSLATION and th < _MIN_ROTATION:
        return LinearMotion(
            model=model, q_start=q0, t_start=t0, dp=np.zeros(3), dw=np.zeros(3), length=0.0,
            segment=_Segment(0.0, None, 0.0), tcp=tcp, unit_accel=1.0, q_end=q0,
        )  # fmt: skip
    a_lim = a if a > 0.0 else 1.0
    v_lim = v if v > 0.0 else 1.0
    length, v_p, a_p, unit = _linear_limits(d, th, a_lim, v_lim)
    n = int(min(64, max(8, math.ceil(d / 0.01 + th / 0.05))))
    # A time or a speed the joints cannot make is stretched until they can, as the
    # controller's trajectory limiter slows such a move (UR's client library: "Unfeasible
    # time constraints should simply result in speed scaling slowing down the robot"); see
    # the module docstring.
    for _ in range(4):
        if t > 0.0:
            v_p, a_p = _trapezoid_for_duration(length, t, a_p if a > 0.0 else 0.0)
            seg = _move_segment(0.0, 0.0, 0.0, length, v_p, a_p, t, what)
        else:
            seg = _move_segment(0.0, 0.0, 0.0, length, v_p, a_p, 0.0, what)
        motion = LinearMotion(
            model=model, q_start=q0, t_start=t0, dp=dp, dw=dw, length=length, segment=seg,
            tcp=tcp, unit_accel=unit, q_end=None,
        )  # fmt: skip
        motion.what = what
        try:
            motion._q_end = _path_check(model, motion, q0, n, v_p, a_p)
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
    _check_positive("stopl", a=a)
    q0 = np.asarray(q, dtype=np.float64).copy()
    t0 = fk_flange(model, q0) @ pose_to_matrix(tcp)
    twist = jacobian(model, q0, tcp) @ np.asarray(qd, dtype=np.float64)
    v_lin = float(np.linalg.norm(twist[:3]))
    w = float(np.linalg.norm(twist[3:]))
    k = ROTATION_SPEED_RATIO
    if v_lin < 1e-12 and w < 1e-12:
        return LinearMotion(
            model=model, q_start=q0, t_start=t0, dp=np.zeros(3), dw=np.zeros(3), length=0.0,
            segment=_Segment(0.0, None, 0.0), tcp=tcp, unit_accel=1.0, q_end=q0,
        )  # fmt: skip
    if v_lin * k >= w:
        speed, accel, unit = v_lin, a, 1.0
    else:
        speed, accel, unit = w, k * a, k
    length = speed * speed / (2.0 * accel)
    seg = _stop_segment(0.0, 0.0, speed, accel, "stopl")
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
