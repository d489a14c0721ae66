"""Planned motions: a path and its profile ``s(t)``, stepped tick by tick.

Unlike a streaming motion (``rtde_emu.physics.servo``) a planned motion knows its whole path
and its timing before it starts (``planners``); each ``step(dt)`` advances the profile and
returns the joint setpoint there.

* :class:`JointMotion` (movej, stopj): the straight joint-space line ``q0 + u * s`` (``u`` has
  max-norm 1, so ``s`` is the leading joint's travel), or a 6-DOF Ruckig trajectory when it
  started with a sideways velocity.
* :class:`LinearMotion` (movel, movep, stopl; movec on an arc): the TCP pose along the path,
  IK nearest the previous setpoint (a jump or an IK failure raises ``MotionError``: the motion
  keeps its last good setpoint and never hands out NaN), joint speeds from the Jacobian.

*Knots along the path.* The joints of a tool-space path are a smooth function ``q(s)`` of the
path parameter alone (the profile ``s(t)`` carries the timing, with its corners). So the IK
and the Jacobian run at knots along the path, and the ticks between two knots take ``q(s)``
and ``dq/ds`` from the cubic Hermite curve through the knots' joints and joint derivatives, at
the ``s`` of the profile. The first span is ``KNOT_SPACING`` wide (10 mm, or 0.01 rad when the
rotation leads); each span is checked at its middle against the exact IK and Jacobian there
(the curve's error grows as ``u^2 (1 - u)^2``, largest in the middle). A span whose middle is
off by more than ``SPAN_Q_TOLERANCE`` (1e-8 rad, 10 nm at a metre from the joint) or
``SPAN_DQ_TOLERANCE`` is halved, up to ``SPAN_HALVINGS`` times; the next span starts at the
width that held, twice that where the error left a wide margin (up to ``MAX_KNOT_SPACING``).
The spans are made with the plan (``check_path``: on the planner's thread when there is one,
controller/planning.py), up to ``PRIME_SPANS`` of them; any later ones are made ahead by the
ticks, half a knot per tick at most: the end and middle knots' IK on one tick, their
Jacobian solve on the next (the start knot, once a stretch, whole), so no tick pays for more
than one IK or one Jacobian solve beyond its own setpoint. A segment of a blended sequence
keeps its spans through the blend (``follow``: the blend's setpoints come from elsewhere
meanwhile) and goes on along them after it. A tick with no span made (a move planned without
``check_path``, beyond the spans made ahead) and a stretch where no span holds (a
singularity, a branch change, a joint limit, an unreachable pose ahead) solve the exact IK
tick by tick, with its errors at the tick where they happen. The last tick lands on the goal joints.
tests/physics/test_knots.py holds every arm, in the ramps and at cruise, to 2e-8 rad of the
exact IK (up to 1e-8 rad seen) and 1e-5 rad/s of the exact joint speeds (up to 3e-6 seen in
blends); the TCP stays within a few nanometres of the path. A tick between knots costs a few
float operations per joint instead of an IK and a 6x6 solve (bench/headroom.py, target 1).
"""

from __future__ import annotations

import collections
import math
from typing import Literal, cast

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import ik_nearest, jacobian
from rtde_emu.physics.robots import RobotModel
from rtde_emu.physics.trajectory.limits import jumping_joint, path_check, step_error
from rtde_emu.physics.trajectory.motion import TICK, MotionError, Setpoint, Vec, check_positive
from rtde_emu.physics.trajectory.profiles import REST, Profile, Segment, stop_along

_INF = math.inf
KNOTS = True
"""False: every tick of a linear move solves the exact IK (bench/headroom.py's reference)."""
KNOT_SPACING = 0.01
"""Path length between the first two knots of a linear move [m, or rad when the rotation
leads]; later spans are as wide as the last one that held, or twice that (up to
``MAX_KNOT_SPACING``) where its error was far below the tolerances."""
MAX_KNOT_SPACING = 0.04
SPAN_Q_TOLERANCE = 1e-8
"""Largest joint error [rad] a span's curve may have at its middle against the exact IK (10 nm
at a metre from the joint)."""
SPAN_DQ_TOLERANCE = 1e-7
"""Largest error of ``dq/ds`` [rad per path unit] at a span's middle (at 1 m/s: 1e-7 rad/s)."""
SPAN_HALVINGS = 4
"""Times a span that misses the tolerances is halved before the ticks solve it one by one."""
PRIME_SPANS = 8
"""Spans a plan makes along its path (``LinearMotion.check_path``); beyond, the ticks make
them, half a knot a tick. Eight spans of a UR3e movel near home are 4 cm of path (5 mm each):
its acceleration ramp at a = 1.2 m/s^2 to 0.25 m/s; they add 1.2 ms to a 1.9 ms plan, where
all twenty of its 11 cm would add 3.6 ms to the time the arm holds before it moves."""


class _PlannedMotion:
    """The clock, the speed slider, the profile ``s(t)`` up to ``s_end`` and the goal joints
    (None when unknown, or once a stop ends short of them) of a planned motion."""

    def __init__(self, segment: Segment, s_end: float, q_end: Vec | None) -> None:
        self._seg = segment
        self._s_end = s_end
        self._q_end = q_end
        self._t = 0.0
        self.speed_scale = 1.0

    @property
    def duration(self) -> float:
        """Total motion time of the current plan [s] (at speed_scale 1)."""
        return self._seg.end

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
        """Setpoint at motion time ``t`` (unscaled derivatives), without advancing."""
        raise NotImplementedError

    def path_rates(self, ts: list[float]) -> list[float] | None:
        """The plan's path speed ``ds/dt`` at each motion time of ``ts`` (unscaled, times
        within the plan): the joint or tool speeds are it times the move's constant direction
        (a line's ``u``, a straight tool path's unit twist). None where no single path
        parameter drives the joints."""
        return self._seg.rates(ts)

    def _stop_from(self, s: float, sd: float, a: float, what: str) -> None:
        """Replace the profile by a stop from path position ``s`` and speed ``sd`` at ``a``."""
        stopping = stop_along(self._t, s, sd, a, self.speed_scale, self._s_end, what)
        if stopping is None:
            return
        self._seg, short = stopping
        if short:
            self._q_end = None


class JointMotion(_PlannedMotion):
    """A movej / stopj in progress; implements :class:`~.motion.Motion`.

    Either a straight joint-space line ``q0 + u * s(t)`` (``u`` has max-norm 1, so ``s`` is the
    leading joint's travel) or, when started with a sideways velocity, a 6-DOF Ruckig
    trajectory. ``stop`` always turns it into a line along the current velocity. Without a
    direction ``u`` and a profile it stands still at ``q0`` (and reports ``q_end``).
    """

    def __init__(
        self,
        *,
        q0: Vec,
        q_end: Vec | None,
        u: Vec | None = None,
        segment: Segment = REST,
        s_end: float = 0.0,
        nd: Profile | None = None,
    ) -> None:
        super().__init__(segment, s_end, q_end)
        self._q0 = q0
        self._u = np.zeros(6) if u is None else u
        self._nd = nd

    @property
    def duration(self) -> float:
        """Total motion time of the current plan [s] (at speed_scale 1)."""
        return float(self._nd.duration) if self._nd is not None else self._seg.end

    def path_rates(self, ts: list[float]) -> list[float] | None:
        if self._nd is not None:  # a 6-DOF Ruckig trajectory: each joint its own profile
            return None
        return super().path_rates(ts)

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
        check_positive("stopj", a=a)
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
        self._stop_from(s, sd, a, "stopj")


class LinearMotion(_PlannedMotion):
    """A movel / stopl in progress; implements :class:`~.motion.Motion`.

    TCP pose at path parameter s: ``p = p0 + dp * s/L``, ``R = exp([dw] s/L) R0`` (base frame).
    ``unit_accel`` converts a stopl deceleration [m/s^2] into the path unit (1 when ``s`` is in
    metres, ``ROTATION_SPEED_RATIO`` when the rotation leads and ``s`` is in radians). A
    subclass may run another path (``circular.ArcMotion``) by overriding :meth:`pose_matrix`
    and :meth:`unit_twist`.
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
        segment: Segment,
        tcp: FloatVec,
        unit_accel: float,
        q_end: Vec | None,
    ) -> None:
        super().__init__(segment, length, q_end)
        self._model = model
        self._tcp = tuple(float(x) for x in tcp)
        self._p0 = t_start[:3, 3].copy()
        self._r0 = t_start[:3, :3].copy()
        self._dp = dp
        self._dw = dw
        self._len = length
        self._unit_accel = unit_accel
        self._q = q_start.copy()
        self._qd = np.zeros(6)
        self._qd_max = np.asarray(model.qd_max)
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
        self._span: HermiteSpan | None = None  # the knots around the setpoint (docstring)
        self._ahead: collections.deque[HermiteSpan] = collections.deque()  # the spans after it
        self._draft: _Draft | None = None  # the next span being made, half a knot a tick
        self._s = 0.0  # path parameter of the last setpoint
        self._exact_until = 0.0  # the ticks solve one by one up to here
        self._width = KNOT_SPACING  # of the last span that held

    @property
    def length(self) -> float:
        """Path length in the path unit (m, or rad when the rotation leads)."""
        return self._len

    @property
    def start_rotation(self) -> NDArray[np.float64]:
        """TCP orientation at the start of the path (3x3, base frame; do not modify)."""
        return self._r0

    @property
    def tcp(self) -> tuple[float, ...]:
        """The TCP offset the path is planned for (flange frame)."""
        return self._tcp

    @property
    def segment(self) -> Segment:
        """The current profile ``s(t)`` of the path parameter."""
        return self._seg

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

    def check_path(self, n: int, v_path: float, a_path: float) -> None:
        """Before the first step: solve the path by IK at ``n`` samples (``limits.path_check``,
        at the path speed of the trapezoid ``v_path``, ``a_path``) and keep the goal joints.

        Raises:
            JointSpeedError: a joint would be too fast (by ``ratio``): slow the plan down.
            MotionError: the path is not reachable or crosses a singularity or a joint limit.
        """
        self._q_end = path_check(self._model, self, self._q, n, v_path, a_path)
        self._prime()

    def _prime(self) -> None:
        """The spans of knots along the path, up to ``PRIME_SPANS`` of them, made with the
        plan (module docstring): the move's ticks then take their setpoints from them instead
        of solving the IK. They are the spans the ticks would make one knot at a time, in the
        same order from the same knots. A span that cannot be made (a singularity ahead, a
        branch change) ends them there; the ticks go on from it as ever."""
        if not KNOTS or self._len == 0.0:
            return
        for _ in range(PRIME_SPANS * (2 * SPAN_HALVINGS + 3)):
            gave_up = self._exact_until
            self._draft_step(PRIME_SPANS, halves=False)  # a start, end or middle knot, or a halving
            if self._exact_until != gave_up or (self._draft is None and not self._ahead):
                return  # no span from here (or no start knot): the ticks solve it
            last = self._ahead[-1] if self._ahead else None
            if (
                self._draft is None
                and last is not None
                and (last.s_b >= self._len - 1e-9 or len(self._ahead) >= PRIME_SPANS)
            ):
                return  # the path is covered, or as much of it as the plan makes

    def sample(self, t: float) -> Setpoint:
        """Setpoint at motion time ``t``, solved nearest the last stepped joints (no advance)."""
        return self._solve(min(max(t, 0.0), self.duration), 0.0, 1.0, commit=False)

    def step(self, dt: float = TICK) -> Setpoint:
        """Advance by ``dt * speed_scale``; raise MotionError on IK failure or a joint jump."""
        scale = self.speed_scale
        t_new = min(self._t + dt * scale, self.duration)
        knots = KNOTS and dt > 0.0
        out = self._between_knots(t_new, dt, scale) if knots else None
        if out is None:
            out = self._solve(t_new, dt, scale, commit=True)
        if knots and self._t > 0.0:  # not on the move's first tick, which takes the plan
            self._draft_step()
        self._t = t_new
        return out

    def follow(self, t: float, q: FloatVec, qd: FloatVec) -> None:
        """Move the plan's clock to ``t`` with a setpoint solved elsewhere (blends).

        The next ``step`` continues from ``q`` (IK nearest it, jump check against it).
        """
        self._t = min(max(t, 0.0), self.duration)
        self._q = np.asarray(q, dtype=np.float64).copy()
        self._qd = np.asarray(qd, dtype=np.float64).copy()
        self._s = self._seg.at(self._t)[0]
        # q need not lie on this path meanwhile, but the spans made along it stay: once the
        # blend is over the setpoint is on this path again (from the zone's end on the sum is
        # this segment's own pose), so the next step takes the span around its s, the ones
        # the plan made for the start included (a setpoint off them, or a jump, falls back to
        # the exact solve, see _between_knots)
        self._span = self._draft = None

    def _knot(self, s: float, q_near: Vec) -> tuple[Vec, Vec] | None:
        """The exact joints at path parameter ``s`` (IK nearest ``q_near``) and ``dq/ds``."""
        q = self._knot_q(s, q_near)
        return None if q is None else self._knot_dq(s, q)

    def _knot_q(self, s: float, q_near: Vec) -> Vec | None:
        """A knot's first half: the exact joints at ``s`` (IK nearest ``q_near``)."""
        return ik_nearest(self._model, self.pose_matrix(s), q_near, self._tcp)

    def _knot_dq(self, s: float, q: Vec) -> tuple[Vec, Vec] | None:
        """A knot's second half: ``dq/ds`` at the joints ``q`` of path parameter ``s``."""
        try:
            dq = np.linalg.solve(jacobian(self._model, q, self._tcp), self.unit_twist(s))
        except np.linalg.LinAlgError:
            return None
        return q, cast(Vec, dq)

    def _draft_step(self, ahead: int = 1, halves: bool = True) -> None:
        """One knot (at most) of the span after the last one made, while fewer than ``ahead``
        are made ahead of the current one (module docstring: the tick that needs a span finds
        it made by the ticks before, or by the plan). With ``halves`` (a tick's share) the end
        and middle knots come in two steps each, the IK and then the derivative, so that no
        tick carries both; the plan (``_prime``) makes a whole knot a step."""
        if len(self._ahead) >= ahead or self._len == 0.0:
            return
        d = self._draft
        if d is None:
            span = self._ahead[-1] if self._ahead else self._span
            if span is not None:
                if span.s_b >= self._len - 1e-9:
                    return  # the last span: the motion ends on it
                d = self._draft = _Draft(span.s_b, span.q_b, span.dq_b, self._width)
            else:
                if self._s < self._exact_until or self._t >= self.duration:
                    return
                knot_a = self._knot(self._s, self._q)  # the setpoint's own s: its exact IK
                if knot_a is None:
                    self._exact_until = self._s + KNOT_SPACING
                    return
                self._draft = _Draft(self._s, *knot_a, self._width)
                return
        s_b = min(d.s_a + d.width, self._len)
        if d.knot_b is None:
            knot_b = None if s_b - d.s_a < 1e-9 else self._draft_knot(d, s_b, halves)
            if knot_b is False:
                return
            if knot_b is None:
                self._give_up(d)
                return
            d.knot_b = knot_b
            return
        middle = self._draft_knot(d, 0.5 * (d.s_a + s_b), halves)
        if middle is False:
            return
        span = HermiteSpan(d.s_a, s_b, d.q_a, d.dq_a, *d.knot_b)
        worst = span.miss(middle, SPAN_DQ_TOLERANCE)
        if worst <= 1.0:
            self._width = next_width(d.width, worst, MAX_KNOT_SPACING)
            self._ahead.append(span)
            self._draft = None
        elif d.halvings < SPAN_HALVINGS:
            d.width *= 0.5
            d.halvings += 1
            d.knot_b = None
        else:
            self._give_up(d)

    def _draft_knot(
        self, d: _Draft, s: float, halves: bool
    ) -> tuple[Vec, Vec] | Literal[False] | None:
        """The knot at ``s`` of the span ``d`` is making (IK nearest its start), or None: no
        exact solve there. With ``halves``, False: its IK is made (``d.q_half``), its
        derivative comes at the next step."""
        if d.q_half is None:
            d.q_half = self._knot_q(s, d.q_a)
            if d.q_half is None:
                return None
            if halves:
                return False
        knot = self._knot_dq(s, d.q_half)
        d.q_half = None
        return knot

    def _give_up(self, d: _Draft) -> None:
        """No span from ``d``: the ticks solve one by one for a knot spacing beyond it."""
        self._draft = None
        self._exact_until = d.s_a + KNOT_SPACING

    def _between_knots(self, t: float, dt: float, scale: float) -> Setpoint | None:
        """The setpoint at motion time ``t`` from the span around its ``s``, or None: the
        tick solves it exactly (the last tick, no span made yet, a path the spans cannot
        follow)."""
        if t >= self.duration or self._len == 0.0:
            return None
        s, sd, _ = self._seg.at(t)
        span = self._span
        if span is None or s > span.s_b:
            ahead = self._ahead
            while len(ahead) > 1 and ahead[0].s_b < s:
                ahead.popleft()  # the spans are contiguous: one a tick passed over entirely
            span = ahead.popleft() if ahead else None
            self._span = span
            if span is None:
                return None  # not made yet: the draft goes on
            if not span.s_a <= s <= span.s_b:
                # the path ran past the spans made ahead: start again from this setpoint
                self._span = self._draft = None
                ahead.clear()
                return None
        elif s < span.s_a:
            return None
        q, dq = span.at(s)
        if jumping_joint(self._q, q, self._qd_max, dt) is not None:
            self._span = self._draft = None
            self._ahead.clear()
            self._exact_until = s + KNOT_SPACING
            return None  # the exact solve of this tick reports it
        qd = dq * (sd * scale) if sd != 0.0 else np.zeros(6)
        qdd = (qd - self._qd) / dt
        self._q, self._qd, self._s = q, qd, s
        return q.copy(), qd, qdd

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
            j = jumping_joint(self._q, q, self._qd_max, dt)
            if j is not None:
                raise step_error(self._model, self, s, self._q, j, q, "in one step")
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
            self._q, self._qd, self._s = q, qd, s
        return q.copy(), qd, qdd

    def stop(self, a: float) -> None:
        """stopl(a): decelerate along the line at ``a`` m/s^2 (see ``unit_accel``)."""
        check_positive("stopl", a=a)
        if self.done:
            return
        s, sd, _ = self._seg.at(self._t)
        self._stop_from(s, sd, a * self._unit_accel, "stopl")


class _Draft:
    """A span being made: its start knot, its width, and its end knot once solved."""

    __slots__ = ("dq_a", "halvings", "knot_b", "q_a", "q_half", "s_a", "width")

    def __init__(self, s_a: float, q_a: Vec, dq_a: Vec, width: float) -> None:
        self.s_a, self.q_a, self.dq_a, self.width = s_a, q_a, dq_a, width
        self.knot_b: tuple[Vec, Vec] | None = None
        self.q_half: Vec | None = None  # the IK of the knot being made, its derivative to come
        self.halvings = 0


class HermiteSpan:
    """The cubic Hermite curve ``q(s)`` between two knots of a path: each knot's joints and
    ``dq/ds``, as ``q = c0 + u (c1 + u (c2 + u c3))`` with ``u = (s - s_a) / (s_b - s_a)``.
    A blend zone's knots (physics/blend.py) use it in time: ``s`` is then the sequence's time
    and ``dq/ds`` the joint speeds."""

    __slots__ = ("_rows", "dq_b", "q_b", "s_a", "s_b")

    def __init__(self, s_a: float, s_b: float, q_a: Vec, dq_a: Vec, q_b: Vec, dq_b: Vec) -> None:
        self.s_a, self.s_b, self.q_b, self.dq_b = s_a, s_b, q_b, dq_b
        w = s_b - s_a
        two_w, three_w = 2.0 / w, 3.0 / w
        # per joint, in floats (a tick makes a span and evaluates it: six joints in floats cost a
        # fraction of the numpy operations on six-vectors, with the same operations in the same
        # order, so the same bits): q's four and dq/ds's three coefficients
        rows = []
        for qa, da, qb, db in zip(
            q_a.tolist(), dq_a.tolist(), q_b.tolist(), dq_b.tolist(), strict=True
        ):
            m_a, m_b = w * da, w * db
            c2 = 3.0 * (qb - qa) - 2.0 * m_a - m_b
            c3 = 2.0 * (qa - qb) + m_a + m_b
            rows.append((qa, m_a, c2, c3, m_a / w, two_w * c2, three_w * c3))
        self._rows = rows

    def _lists(self, s: float) -> tuple[list[float], list[float]]:
        u = (s - self.s_a) / (self.s_b - self.s_a)
        rows = self._rows
        q = [c0 + u * (c1 + u * (c2 + u * c3)) for c0, c1, c2, c3, _, _, _ in rows]
        dq = [d1 + u * (d2 + u * d3) for _, _, _, _, d1, d2, d3 in rows]
        return q, dq

    def at(self, s: float) -> tuple[Vec, Vec]:
        """``q(s)`` and ``dq/ds`` on the curve."""
        q, dq = self._lists(s)
        return np.array(q), np.array(dq)

    def miss(self, middle: tuple[Vec, Vec] | None, dq_tolerance: float) -> float:
        """How far the curve is off at its middle (where its error is largest) from ``middle``,
        the exact joints and derivatives there, in tolerances: ``SPAN_Q_TOLERANCE`` for the
        joints, ``dq_tolerance`` for the derivatives; above 1 it misses, and without an exact
        solve there (None) it misses by infinity."""
        if middle is None:
            return math.inf
        q_m, dq_m = self._lists(0.5 * (self.s_a + self.s_b))
        q_x: list[float] = middle[0].tolist()
        dq_x: list[float] = middle[1].tolist()
        return max(
            max(abs(a - b) for a, b in zip(q_m, q_x, strict=True)) / SPAN_Q_TOLERANCE,
            max(abs(a - b) for a, b in zip(dq_m, dq_x, strict=True)) / dq_tolerance,
        )


def next_width(width: float, miss: float, widest: float) -> float:
    """The width of the span after one of ``width`` that held with error ``miss`` (in
    tolerances): the error grows as the width to the fourth, so twice as wide where that
    would still hold with a margin, up to ``widest``."""
    return min(2.0 * width, widest) if miss < 1 / 32 else width


__all__ = ["HermiteSpan", "JointMotion", "LinearMotion", "next_width"]
