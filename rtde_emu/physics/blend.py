"""Blended move sequences: movej / movel / movep with blend radius r, run as one Motion.

Theory of operation
-------------------
Ruckig Community has no intermediate waypoints (that needs Ruckig Pro), so a sequence is composed
from ordinary rest-to-rest segments, one per move, each planned exactly as the lone move
(``plan_movej`` / ``plan_movel`` / ``plan_movep``, UR trapezoid, joint limits, IK checks) from
the previous waypoint. A blend at waypoint k is a *time overlap*: segment k+1 starts while
segment k is still decelerating into waypoint k, and the two displacements are added:

* both moves linear (movel/movep): in tool space. The TCP position is
  ``p_k(t) + (p_k+1(t') - P_k)`` and the orientation ``R_k+1(t') R_k^T R_k(t)`` (the rotation
  still due from segment k+1 applied to segment k's current orientation); IK nearest the
  previous setpoint, or the zone's knots (below).
* otherwise (a movej on either side): in joint space, ``q_k(t) + (q_k+1(t') - Q_k)``.

Both segments have trapezoid speed profiles, so during the overlap one decelerates while the
other accelerates: the sum has a constant acceleration, i.e. it is the classic parabolic blend,
and its speed never drops to zero unless the path turns straight back. The overlap starts when
the TCP comes within ``r`` of waypoint k along segment k and lasts at most the deceleration of
segment k and the acceleration of segment k+1. With equal accelerations the blend stays within
the sphere of radius ``r`` around the waypoint (each term is within its own ramp distance, and
the two shrink and grow together); collinear moves with equal ``a`` keep a constant speed.

Overlapping blends (UR's script manual: "if the blend area of this move overlaps with the blend
radius of previous or following waypoints, this move will be skipped, and an 'Overlapping
Blends' warning message will be generated"): the waypoint of such a move is dropped (the robot
goes from the previous kept waypoint straight to the next one) and the matching controller text
is added to ``warnings``. Move k overlaps when ``r_prev + r_k`` exceeds the distance from the
previous kept waypoint, or when ``r_k`` exceeds the distance to the next waypoint (all TCP
distances, in metres, also for movej). The last move's radius is ignored: the sequence ends at
rest on the last target.

*Knots in time for a tool-space blend.* The summed pose is a smooth function of the
sequence's time alone within the zone (segment k decelerates and segment k+1 accelerates
throughout it, each on one piece of its profile), so the joints are too. Once segment k+1 is
attached, so that its start is known, its zone's knots are made (:meth:`SequenceMotion.zone_plan`:
on the planner's thread when there is one, controller/parts.py; in the call without one; with
the plan for a sequence planned at once): the exact IK and joint speeds at knots
``ZONE_SPAN_S`` apart (then as wide as the last span that held, or twice that where its error
was far below the tolerances, up to ``ZONE_MAX_SPAN_S``), each span checked at its middle
against the exact solve (``planned.SPAN_Q_TOLERANCE`` for the joints, ``ZONE_QD_TOLERANCE`` for
their speeds) and halved up to ``SPAN_HALVINGS`` times where it misses. From the tick they are
there (:meth:`SequenceMotion.add_zone`) the zone's ticks take the cubic Hermite curve through
them (``HermiteSpan``, as a linear move's knots along its path) instead of an IK and a 6x6
solve each. The ticks before, the stretch beyond a span that could not be made (a
singularity, a branch change, an unreachable pose) and a setpoint of the curve that would
jump from the last one solve the exact IK tick by tick, as before, with their errors at the
tick where they happen. tests/physics/test_blend.py holds the zone's setpoints to the exact
solve.

Limitations: movep blends are those of movel (the speed dips through the corner as for movel,
instead of UR's constant tool speed); a blend's joint speeds are not re-checked against the
limits (each term respects them); ``stop(a)`` (stopj/stopl) decelerates along the current joint
velocity (joint blends) or TCP twist (tool blends).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import (
    fk_flange,
    fk_tcp,
    ik_nearest,
    jacobian,
    pose_to_matrix,
)
from rtde_emu.physics.pacing import checkpoint
from rtde_emu.physics.robots import RobotModel
from rtde_emu.physics.trajectory.limits import jump_error, jumping_joint
from rtde_emu.physics.trajectory.motion import TICK, Motion, MotionError, Setpoint, Vec
from rtde_emu.physics.trajectory.planned import (
    SPAN_HALVINGS,
    HermiteSpan,
    JointMotion,
    LinearMotion,
    next_width,
)
from rtde_emu.physics.trajectory.planners import plan_movej, plan_movel, plan_stop, plan_stopl

MOVE_KINDS = ("movej", "movel", "movep")
LINEAR_KINDS = ("movel", "movep")

# Controller warnings for a skipped waypoint: kind -> (code, argument, text). Source: UR's
# controller error code table, C171 "Issue with blends".
BLEND_SKIPPED: dict[str, tuple[int, int, str]] = {
    "movej": (171, 4, "Overlapping Blends in a MoveJ, a Waypoint was skipped"),
    "movel": (171, 11, "Overlapping Blends in a MoveL, a Waypoint was skipped"),
    "movep": (171, 9, "A MoveP-Waypoint were skipped due to a blend."),
}

_SPEED_SAMPLES = 400
ZONE_KNOTS = True
"""False: every tick of a tool-space blend solves the exact IK (the tests' reference)."""
ZONE_SPAN_S = 0.016
"""Sequence time between the first two knots of a blend zone [s] (8 ticks); later spans are as
wide as the last one that held, or twice that (up to ``ZONE_MAX_SPAN_S``) where its error was far
below the tolerances."""
ZONE_MAX_SPAN_S = 0.064
ZONE_QD_TOLERANCE = 1e-6
"""Largest error [rad/s] of the joint speeds a zone's span may have at its middle (a
millionth of a radian a second: far below what the arm's encoders resolve in a tick)."""
_PEAK_FRACTION = 0.999


@dataclass(frozen=True, slots=True, kw_only=True)
class MoveSpec:
    """One move of a sequence, with URScript's arguments.

    ``target`` is a pose ``p[x,y,z,rx,ry,rz]`` when ``is_pose`` else joint positions; ``a`` and
    ``v`` are rad/s^2, rad/s (movej) or m/s^2, m/s (movel/movep); ``t > 0`` sets the duration
    (movej/movel); ``r`` is the blend radius [m] at this move's target.
    """

    kind: str
    target: tuple[float, ...]
    is_pose: bool
    a: float
    v: float
    t: float = 0.0
    r: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in MOVE_KINDS:
            raise ValueError(f"unknown move kind {self.kind!r}; expected one of {MOVE_KINDS}")
        if len(self.target) != 6 or not all(math.isfinite(float(x)) for x in self.target):
            raise ValueError(f"{self.kind}: target must be 6 finite numbers")
        if not (self.r >= 0.0 and math.isfinite(self.r)):
            raise ValueError(f"{self.kind}: blend radius must be >= 0, got {self.r}")
        if self.kind == "movep" and self.t > 0.0:
            raise ValueError("movep: has no t argument")


@dataclass(slots=True)
class _Piece:
    """One planned segment placed on the sequence's time line."""

    kind: str
    motion: JointMotion | LinearMotion
    t0: float
    q_start: Vec
    q_end: Vec
    p_end: Vec  # TCP transform at the waypoint (4x4)
    ramps: tuple[float, float] | None = None  # _ramps, once computed (a piece is planned once)
    within: tuple[float, float] | None = None  # (r, _time_within for r), once computed

    @property
    def end(self) -> float:
        return self.t0 + self.motion.duration

    @property
    def linear(self) -> bool:
        return self.kind in LINEAR_KINDS


def _tcp_matrix_at(
    model: RobotModel, piece: _Piece, tau: float, tcp: FloatVec
) -> NDArray[np.float64]:
    m = piece.motion
    if isinstance(m, LinearMotion):
        return m.tcp_pose_at(tau)
    return fk_flange(model, m.sample(tau)[0]) @ pose_to_matrix(tcp)


def _path_speed(piece: _Piece, tau: float) -> float:
    m = piece.motion
    if isinstance(m, LinearMotion):
        return float(np.linalg.norm(m.tcp_twist_at(tau)[:3])) + float(
            np.linalg.norm(m.tcp_twist_at(tau)[3:])
        )
    return float(np.max(np.abs(m.sample(tau)[1])))


def _ramps(piece: _Piece) -> tuple[float, float]:
    """(acceleration time, deceleration time) of a segment's speed profile."""
    if piece.ramps is None:
        piece.ramps = _find_ramps(piece)
    return piece.ramps


def _find_ramps(piece: _Piece) -> tuple[float, float]:
    d = piece.motion.duration
    if d <= 0.0:
        return 0.0, 0.0
    ts = np.linspace(0.0, d, _SPEED_SAMPLES + 1)
    m = piece.motion
    rates = m.path_rates(ts.tolist()) if type(m) in (JointMotion, LinearMotion) else None
    if rates is not None:
        # a line in joint space or a straight tool path: its speed (joints' largest, or the
        # TCP's linear plus angular) is the path speed |ds/dt| times a constant of the move,
        # so the ramps are those of the profile: 1.5 us a sample instead of 60 (two twists and
        # their norms), which made a blended move's append cost 24 ms in its tick
        speeds = np.abs(rates)
    else:
        speeds = np.array([_path_speed(piece, float(t)) for t in ts])
    peak = float(np.max(speeds))
    if peak <= 0.0:
        return 0.0, 0.0
    at_peak = np.nonzero(speeds >= _PEAK_FRACTION * peak)[0]
    return float(ts[at_peak[0]]), float(d - ts[at_peak[-1]])


def _time_within(model: RobotModel, piece: _Piece, r: float, tcp: FloatVec) -> float:
    """Time left on a segment once its TCP comes within ``r`` of the segment's end point."""
    if piece.within is None or piece.within[0] != r:
        piece.within = (r, _find_time_within(model, piece, r, tcp))
    return piece.within[1]


def _find_time_within(model: RobotModel, piece: _Piece, r: float, tcp: FloatVec) -> float:
    d = piece.motion.duration
    goal = piece.p_end[:3, 3]

    def dist(tau: float) -> float:
        return float(np.linalg.norm(_tcp_matrix_at(model, piece, tau, tcp)[:3, 3] - goal))

    if dist(0.0) <= r:
        return d
    lo, hi = 0.0, d  # dist(lo) > r >= dist(hi)
    for _ in range(40):
        checkpoint()  # beside the tick: give way to it (physics/pacing.py)
        mid = 0.5 * (lo + hi)
        if dist(mid) > r:
            lo = mid
        else:
            hi = mid
    return d - hi


class SequenceMotion:
    """A blended sequence in progress; implements :class:`~rtde_emu.physics.trajectory.Motion`."""

    def __init__(
        self,
        *,
        model: RobotModel,
        q_start: Vec,
        pieces: list[_Piece],
        tool_blend: list[bool],
        tcp: FloatVec,
        warnings: list[str],
        warning_codes: list[tuple[int, int]],
        zones: dict[int, _Zone] | None = None,
    ) -> None:
        self._model = model
        self._tcp = tuple(float(x) for x in tcp)
        self._tcp_m = pose_to_matrix(self._tcp)
        self._pieces = pieces
        self._tool_blend = tool_blend  # per corner between piece i and i+1
        self._zones = zones or {}  # a tool-space blend's knots, by the index of its later piece
        self.warnings = warnings
        self.warning_codes = warning_codes
        self._t = 0.0
        self._q = q_start.copy()
        self._qd = np.zeros(6)
        self._duration = pieces[-1].end if pieces else 0.0
        self._stop: Motion | None = None
        self._qd_max = np.asarray(model.qd_max)
        self.speed_scale = 1.0
        # online blending (URScript runs one move at a time): blend radius of the last move
        self.last_r = 0.0
        # a next segment is being planned (off the tick): the sequence is not done at its end
        # but holds there, at rest, until the segment is attached or the wait is given up
        self.pending = False

    def blend_entry_time(self, index: int, r: float) -> float:
        """Sequence time at which segment ``index`` enters the blend zone of radius ``r``."""
        piece = self._pieces[index]
        if r <= 0.0:
            return piece.end
        return piece.end - _time_within(self._model, piece, r, self._tcp)

    def append(self, spec: MoveSpec) -> int | None:
        """Add a move while the sequence runs, blending into the last one with ``last_r``.

        This is how URScript's one-move-at-a-time blends are served: a move with ``r > 0``
        returns once the arm enters its blend zone, and the next move is appended here. A move
        whose blend would overlap the previous one is skipped with UR's warning (returns None),
        as ``plan_sequence`` does; the check against the move after it cannot be made online.
        Returns the new segment's index. Raises MotionError when the move cannot be planned.

        The same in three steps, for a controller that plans off its tick: :meth:`admit` (in
        the tick: the skip check), :meth:`plan_next` (anywhere: the planning, which reads only
        what the last segment's planning fixed), :meth:`attach` (in the tick, once planned).
        """
        if not self.admit(spec):
            return None
        return self.attach(self.plan_next(spec))

    def admit(self, spec: MoveSpec) -> bool:
        """Whether ``spec`` will be appended: False when its blend overlaps the last one's
        (skipped, UR's warning added to ``warnings``). Raises MotionError on a stopping
        sequence."""
        if self._stop is not None or not self._pieces:
            raise MotionError(f"{spec.kind}: cannot blend into a stopping motion")
        last = self._pieces[-1]
        target = (
            np.asarray(spec.target[:3], dtype=np.float64)
            if spec.is_pose
            else (fk_flange(self._model, spec.target) @ self._tcp_m)[:3, 3]
        )
        if spec.r > 0.0 and self.last_r + spec.r > float(
            np.linalg.norm(target - last.p_end[:3, 3])
        ):
            code, arg, text = BLEND_SKIPPED[spec.kind]
            self.warnings.append(text)
            self.warning_codes.append((code, arg))
            return False
        return True

    def plan_next(self, spec: MoveSpec) -> tuple[_Piece, float, float]:
        """Plan ``spec`` as the segment after the last one: ``(piece, overlap, r)``, for
        :meth:`attach`. Reads the last segment's goal, duration, ramps and blend zone (fixed
        once it was planned) and nothing the tick changes, so it may run on another thread
        while the sequence is stepped; the piece's own ramps and its zone for ``spec.r`` are
        computed here too, so that attaching it and its handle cost the tick nothing."""
        last = self._pieces[-1]
        r_last = self.last_r
        piece = _plan_piece(self._model, last.q_end, spec, self._tcp)
        overlap = _overlap(self._model, last, piece, r_last, self._tcp)
        if spec.r > 0.0 and piece.motion.duration > 0.0:
            _time_within(self._model, piece, spec.r, self._tcp)
        return piece, overlap, spec.r

    def attach(self, planned: tuple[_Piece, float, float]) -> int:
        """Append a segment :meth:`plan_next` planned; returns its index. It starts now, or
        where its blend starts if that is later."""
        piece, overlap, r = planned
        last = self._pieces[-1]
        piece.t0 = max(self._t, last.end - overlap)
        self._tool_blend.append(last.linear and piece.linear)
        self._pieces.append(piece)
        self._duration = piece.end
        self.last_r = r
        self.pending = False
        return len(self._pieces) - 1

    def zone_plan(self, index: int) -> Callable[[], _Zone | None] | None:
        """The making of the knots of the tool-space blend into attached segment ``index``
        (module docstring), for :meth:`add_zone`; None when that corner is not a tool-space
        blend. It reads only what the two segments' planning and the attach fixed, so it may
        run on another thread while the sequence is stepped."""
        if index < 1 or not self._tool_blend[index - 1]:
            return None
        last, nxt = self._pieces[index - 1], self._pieces[index]
        model, tcp, t0 = self._model, self._tcp, nxt.t0
        return lambda: _zone_knots(model, last, nxt, t0, tcp)

    def add_zone(self, index: int, zone: _Zone | None) -> None:
        """The blend into segment ``index`` takes its setpoints from ``zone`` from now on
        (:meth:`zone_plan`; ticks already past its spans solve as before)."""
        if zone is not None:
            self._zones[index] = zone

    @property
    def duration(self) -> float:
        if self._stop is not None:
            return self._t + max(0.0, self._stop.duration - self._stop.elapsed)
        return self._duration

    @property
    def elapsed(self) -> float:
        return self._t

    @property
    def done(self) -> bool:
        if self._stop is not None:
            return self._stop.done
        return self._t >= self._duration and not self.pending

    @property
    def stopping(self) -> bool:
        """A stop (stopj/stopl, a protective stop) took over: nothing can be appended."""
        return self._stop is not None

    @property
    def segments(self) -> tuple[JointMotion | LinearMotion, ...]:
        """The planned segments (kept moves) in order."""
        return tuple(p.motion for p in self._pieces)

    @property
    def segment_start_times(self) -> tuple[float, ...]:
        """When each segment starts on the sequence's time line [s] (speed_scale 1)."""
        return tuple(p.t0 for p in self._pieces)

    @property
    def q_target(self) -> Vec:
        return self._pieces[-1].q_end.copy() if self._pieces else self._q.copy()

    def step(self, dt: float = TICK) -> Setpoint:
        """Advance by ``dt * speed_scale``; raise MotionError on IK failure or a joint jump."""
        if self._stop is not None:
            self._stop.speed_scale = 1.0
            q, qd, qdd = self._stop.step(dt)
            self._q, self._qd = q, qd
            self._t += dt
            return q, qd, qdd
        scale = self.speed_scale
        t_new = min(self._t + dt * scale, self._duration)
        active = [
            i
            for i, p in enumerate(self._pieces)
            if p.t0 < t_new + 1e-12 and p.motion.elapsed < p.motion.duration
        ]
        tool = len(active) == 2 and self._tool_blend[active[0]]
        outs: dict[int, Setpoint] = {}
        if not tool:
            for i in active:
                p = self._pieces[i]
                m = p.motion
                tau = min(t_new - p.t0, m.duration)
                m.speed_scale = 1.0
                outs[i] = m.step(tau - m.elapsed) if tau > m.elapsed else m.sample(m.elapsed)
        if not active:
            q = self._pieces[-1].q_end.copy() if self._pieces else self._q.copy()
            qd = np.zeros(6)
        elif len(active) == 1:
            q, qd, _ = outs[active[0]]
        elif tool:
            # one IK for the summed pose, or the zone's knots (module docstring); both
            # segments follow it (no IK of their own)
            i, k = active
            zone = self._zones.get(k)
            knot = zone.setpoint(t_new) if zone is not None else None
            if knot is not None and jumping_joint(self._q, knot[0], self._qd_max, dt) is None:
                q, qd = knot
            else:
                if knot is not None:  # the curve would jump: this zone solves tick by tick
                    del self._zones[k]
                q, qd = self._tool_sum(i, k, t_new, dt)
            for n in (i, k):
                p = self._pieces[n]
                m = p.motion
                assert isinstance(m, LinearMotion)
                m.follow(t_new - p.t0, q, qd)
        else:
            i, k = active
            qi, qdi, _ = outs[i]
            qk, qdk, _ = outs[k]
            q = qi + (qk - self._pieces[k].q_start)
            qd = qdi + qdk
        q = np.asarray(q, dtype=np.float64)
        qd = np.asarray(qd, dtype=np.float64) * scale
        if t_new >= self._duration:
            q = self._pieces[-1].q_end.copy() if self._pieces else q
            qd = np.zeros(6)
        qdd = (qd - self._qd) / dt if dt > 0.0 else np.zeros(6)
        self._q, self._qd = q, qd
        self._t = t_new
        return q.copy(), qd, qdd

    def _tool_sum(self, i: int, k: int, t: float, dt: float) -> tuple[Vec, Vec]:
        pi, pk = self._pieces[i], self._pieces[k]
        pose, twist = _summed(pi, pk, pk.t0, t)
        q = ik_nearest(self._model, pose, self._q, self._tcp)
        if q is None:
            raise MotionError(
                f"{pk.kind}: Inverse kinematics failed in the blend, the pose is not reachable"
            )
        j = jumping_joint(self._q, q, self._qd_max, dt)
        if j is not None:
            jump = float(abs(q[j] - self._q[j]))
            raise jump_error(self._model, pk.kind, j, jump, q, "in the blend")
        try:
            qd = cast(Vec, np.linalg.solve(jacobian(self._model, q, self._tcp), twist))
        except np.linalg.LinAlgError:
            qd = (q - self._q) / dt if dt > 0.0 else np.zeros(6)
        return q, qd

    def stop(self, a: float) -> None:
        """stopj/stopl(a): decelerate from the current setpoint along its direction at ``a``."""
        if self.done or self._stop is not None:
            if self._stop is not None:
                self._stop.stop(a)
            return
        current = next(
            (p for p in self._pieces if p.t0 <= self._t < p.end),
            self._pieces[-1] if self._pieces else None,
        )
        if current is not None and current.linear:
            self._stop = plan_stopl(self._model, self._q, self._qd, a, self._tcp)
        else:
            self._stop = plan_stop(self._q, self._qd, a)


class _Zone:
    """A tool-space blend's knots (module docstring): contiguous spans of the sequence's time
    from where its later segment starts."""

    __slots__ = ("at", "spans")

    def __init__(self, spans: list[HermiteSpan]) -> None:
        self.spans, self.at = spans, 0

    def setpoint(self, t: float) -> tuple[Vec, Vec] | None:
        """Joints and joint speeds at sequence time ``t`` from the span around it, or None
        (beyond the spans made)."""
        spans, i = self.spans, self.at
        while i < len(spans) and spans[i].s_b < t:
            i += 1  # the ticks go forward: the spans passed are not looked at again
        self.at = i
        if i == len(spans) or t < spans[i].s_a:
            return None
        return spans[i].at(t)


def _summed(last: _Piece, nxt: _Piece, t0: float, t: float) -> tuple[NDArray[np.float64], Vec]:
    """A tool-space blend's TCP pose and twist (unscaled) at sequence time ``t``, ``nxt``
    starting at ``t0`` (module docstring): ``last``'s own, with the way ``nxt`` has gone."""
    mi, mk = last.motion, nxt.motion
    assert isinstance(mi, LinearMotion) and isinstance(mk, LinearMotion)
    ti, tk = min(t - last.t0, mi.duration), min(t - t0, mk.duration)
    a = mi.tcp_pose_at(ti)
    b = mk.tcp_pose_at(tk)
    w = last.p_end  # the waypoint between them
    rel = b[:3, :3] @ w[:3, :3].T
    pose = np.eye(4)
    pose[:3, :3] = rel @ a[:3, :3]
    pose[:3, 3] = a[:3, 3] + b[:3, 3] - w[:3, 3]
    ta, tb = mi.tcp_twist_at(ti), mk.tcp_twist_at(tk)
    return pose, np.concatenate([ta[:3] + tb[:3], rel @ ta[3:] + tb[3:]])


def _zone_knots(
    model: RobotModel, last: _Piece, nxt: _Piece, t0: float, tcp: FloatVec
) -> _Zone | None:
    """The knots of the tool-space blend from ``last`` into ``nxt``, which starts at sequence
    time ``t0`` (module docstring), or None: no zone, or not even its first span could be
    made (the ticks solve it)."""
    if not (ZONE_KNOTS and last.linear and nxt.linear) or t0 >= last.end:
        return None
    # the zone ends where ``last`` does, and its tick after that still sums the two (``last``
    # holding its end): a last span covers that tick, from the zone's end (where the sum's
    # acceleration jumps) on
    t_end, t_tail = last.end, last.end + 2.0 * TICK

    def knot(t: float, near: Vec) -> tuple[Vec, Vec] | None:
        checkpoint()  # beside the tick: give way to it (physics/pacing.py)
        pose, twist = _summed(last, nxt, t0, t)
        q = ik_nearest(model, pose, near, tcp)
        if q is None:
            return None
        try:
            return q, cast(Vec, np.linalg.solve(jacobian(model, q, tcp), twist))
        except np.linalg.LinAlgError:
            return None

    first = knot(t0, last.q_end)  # near the waypoint: the branch the last segment ends on
    if first is None:
        return None
    t_a, (q_a, qd_a) = t0, first
    spans: list[HermiteSpan] = []
    width = ZONE_SPAN_S
    while t_a < t_tail - 1e-12:
        made, worst = None, math.inf
        stop = t_end if t_a < t_end - 1e-12 else t_tail
        for _ in range(SPAN_HALVINGS + 1):
            t_b = min(t_a + width, stop)
            end = knot(t_b, q_a)
            if end is not None:
                span = HermiteSpan(t_a, t_b, q_a, qd_a, *end)
                worst = span.miss(knot(0.5 * (t_a + t_b), q_a), ZONE_QD_TOLERANCE)
                if worst <= 1.0:
                    made = span
                    break
            width *= 0.5
        if made is None:
            break  # the ticks solve the rest of the zone
        spans.append(made)
        width = next_width(width, worst, ZONE_MAX_SPAN_S)
        t_a, q_a, qd_a = made.s_b, made.q_b, made.dq_b
    return _Zone(spans) if spans else None


def _plan_piece(model: RobotModel, q: Vec, spec: MoveSpec, tcp_t: tuple[float, ...]) -> _Piece:
    """Plan one move of a sequence rest-to-rest from ``q`` (t0 is set by the caller)."""
    tcp_m = pose_to_matrix(tcp_t)
    if spec.kind == "movej":
        if spec.is_pose:
            goal = ik_nearest(model, spec.target, q, tcp_t)
            if goal is None:
                raise MotionError(
                    "movej: Inverse kinematics failed, the target pose is not reachable"
                )
        else:
            goal = np.asarray(spec.target, dtype=np.float64)
        motion: JointMotion | LinearMotion = plan_movej(
            q, goal, spec.a, spec.v, spec.t, model=model
        )
        q_end = np.asarray(goal, dtype=np.float64)
    else:
        pose = spec.target if spec.is_pose else fk_tcp(model, spec.target, tcp_t)
        motion = plan_movel(model, q, pose, spec.a, spec.v, spec.t, tcp_t, what=spec.kind)
        q_end = motion.q_target
    p_end = fk_flange(model, q_end) @ tcp_m
    return _Piece(spec.kind, motion, 0.0, q.copy(), q_end, p_end)


def _overlap(model: RobotModel, piece: _Piece, nxt: _Piece, r: float, tcp: FloatVec) -> float:
    """How long segment ``nxt`` runs alongside the end of ``piece`` for a blend of radius r."""
    if r <= 0.0 or piece.motion.duration <= 0.0 or nxt.motion.duration <= 0.0:
        return 0.0
    left = _time_within(model, piece, r, tcp)
    _, decel = _ramps(piece)
    accel, _ = _ramps(nxt)
    return max(0.0, min(left, decel, accel))


def plan_sequence(
    model: RobotModel,
    q_start: FloatVec,
    moves: Sequence[MoveSpec],
    tcp: FloatVec = (0, 0, 0, 0, 0, 0),
) -> SequenceMotion:
    """Plan moves to run in order, blending at each target whose radius ``r`` is > 0.

    Returns one Motion; overlapping blends drop their waypoint and are listed in
    ``motion.warnings`` (UR's controller text) and ``motion.warning_codes`` ((code, argument)).
    Raises MotionError (nothing has moved) when any segment cannot be planned, and ValueError
    for invalid arguments.
    """
    q0 = np.asarray(q_start, dtype=np.float64).copy()
    tcp_t = tuple(float(x) for x in tcp)
    tcp_m = pose_to_matrix(tcp_t)
    specs = list(moves)
    if not specs:
        raise ValueError("plan_sequence: no moves")

    def target_point(spec: MoveSpec) -> Vec:
        if spec.is_pose:
            return np.asarray(spec.target[:3], dtype=np.float64)
        return (fk_flange(model, spec.target) @ tcp_m)[:3, 3]

    points = [target_point(s) for s in specs]
    warnings: list[str] = []
    codes: list[tuple[int, int]] = []
    kept: list[int] = []
    p_prev = (fk_flange(model, q0) @ tcp_m)[:3, 3]
    r_prev = 0.0
    last = len(specs) - 1
    for k, spec in enumerate(specs):
        r = spec.r if k < last else 0.0
        if r > 0.0:
            overlaps_prev = r_prev + r > float(np.linalg.norm(points[k] - p_prev))
            overlaps_next = r > float(np.linalg.norm(points[k + 1] - points[k]))
            if overlaps_prev or overlaps_next:
                code, arg, text = BLEND_SKIPPED[spec.kind]
                warnings.append(text)
                codes.append((code, arg))
                continue
        kept.append(k)
        p_prev, r_prev = points[k], r

    pieces: list[_Piece] = []
    q = q0
    for k in kept:
        piece = _plan_piece(model, q, specs[k], tcp_t)
        pieces.append(piece)
        q = piece.q_end

    tool_blend: list[bool] = []
    zones: dict[int, _Zone] = {}
    t0 = 0.0
    for n, piece in enumerate(pieces):
        piece.t0 = t0
        if n + 1 < len(pieces):
            nxt = pieces[n + 1]
            overlap = _overlap(model, piece, nxt, specs[kept[n]].r, tcp_t)
            tool_blend.append(piece.linear and nxt.linear)
            t0 = piece.end - overlap
            zone = _zone_knots(model, piece, nxt, t0, tcp_t)
            if zone is not None:
                zones[n + 1] = zone
    return SequenceMotion(
        model=model, q_start=q0, pieces=pieces, tool_blend=tool_blend, tcp=tcp_t,
        warnings=warnings, warning_codes=codes, zones=zones,
    )  # fmt: skip


__all__ = [
    "BLEND_SKIPPED",
    "MoveSpec",
    "SequenceMotion",
    "plan_sequence",
]
