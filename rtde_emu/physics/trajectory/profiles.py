"""One-dimensional time profiles ``s(t)`` of a path parameter, computed by Ruckig.

Every move is a geometric path plus such a profile. Ruckig runs with unlimited jerk
(``max_jerk = inf``; Ruckig 0.19 then plans second-order, i.e. trapezoidal / triangular
velocity profiles, exactly UR's movej/movel shape).

* **Moves** (:func:`move_segment`): rest to rest over the path, time-optimal within a speed and
  an acceleration limit, or at least ``t_min`` long. With ``t > 0`` UR ignores ``v``: the
  emulator keeps ``a`` as the ramp acceleration and lowers the cruise speed so the trapezoid
  lasts exactly ``t`` (:func:`trapezoid_for_duration`); if ``t`` is too short for ``a``
  (``a t^2 < 4 d``) the profile becomes a triangle with ``a = 4 d / t^2``.
* **Stops** (:func:`stop_along`, stopj / stopl): the remaining profile is replaced by a Ruckig
  velocity-interface profile that brings the path speed to zero at ``a``, along the same path,
  so the arm keeps its current direction. The deceleration is raised just enough never to run
  past the move's target (the target is the last point known to be reachable).

Profiles are released at interpreter exit (:class:`Profile`).
"""

from __future__ import annotations

import atexit
import math
import weakref
from dataclasses import dataclass

import ruckig

from rtde_emu.physics.trajectory.motion import MotionError

_INF = math.inf


@dataclass(frozen=True, slots=True)
class Segment:
    """Profile ``s(t)`` of the path parameter, valid from motion time ``t0``."""

    t0: float
    traj: Profile | None  # None: at rest at s_rest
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

    def rates(self, ts: list[float]) -> list[float]:
        """``ds/dt`` at each motion time of ``ts`` (as :meth:`at` gives it), in one loop."""
        traj = self.traj
        if traj is None:
            return [0.0] * len(ts)
        t0, duration, at_time = self.t0, traj.duration, traj.at_time
        return [0.0 if t - t0 >= duration else at_time(max(0.0, t - t0))[1][0] for t in ts]


REST = Segment(0.0, None, 0.0)
"""The profile of a motion that does not move: at rest at ``s = 0``."""


class Profile:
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


_LIVE_PROFILES: weakref.WeakSet[Profile] = weakref.WeakSet()


@atexit.register
def _release_all() -> None:
    """Drop every Ruckig trajectory still alive before the interpreter frees its modules."""
    for profile in list(_LIVE_PROFILES):
        profile.release()


def run_ruckig(inp: ruckig.InputParameter, dofs: int, what: str) -> Profile:
    """Solve a Ruckig problem of ``dofs`` degrees of freedom; MotionError naming ``what``."""
    traj = ruckig.Trajectory(dofs)
    try:
        result = ruckig.Ruckig(dofs).calculate(inp, traj)
    except RuntimeError as exc:  # ruckig.RuckigError derives from RuntimeError
        raise MotionError(f"{what}: trajectory generation failed ({exc})") from exc
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise MotionError(f"{what}: trajectory generation failed ({result.name})")
    return Profile(traj)


def move_segment(
    t0: float, s0: float, sd0: float, s_goal: float, v: float, a: float, t_min: float, what: str
) -> Segment:
    """Time-optimal (or at least ``t_min`` long) rest-to-rest profile in the path parameter."""
    if abs(s_goal - s0) < 1e-15 and abs(sd0) < 1e-15:
        return Segment(t0, None, s_goal)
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
    return Segment(t0, run_ruckig(inp, 1, what), s_goal)


def stop_segment(t0: float, s0: float, sd0: float, a: float, what: str) -> Segment:
    """Decelerate the path speed ``sd0`` to zero at ``a`` (Ruckig velocity interface)."""
    if abs(sd0) < 1e-15:
        return Segment(t0, None, s0)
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
    return Segment(t0, run_ruckig(inp, 1, what), s0)


def stop_along(
    t0: float, s: float, sd: float, a: float, scale: float, s_end: float, what: str
) -> tuple[Segment, bool] | None:
    """The stop of a plan at path position ``s``, path speed ``sd``, at motion time ``t0``.

    ``a`` is the requested deceleration (wall clock; ``scale`` is the speed slider) in the
    path's unit; it is raised just enough not to pass ``s_end``. Returns the stopping profile
    and whether it comes to rest short of ``s_end`` (the plan's goal joints no longer apply);
    None when the plan is at its end already (keep it).
    """
    a_m = a / (scale * scale) if scale > 1e-6 else a
    remaining = s_end - s
    if math.isfinite(remaining) and sd > 0.0:
        if remaining <= 1e-12:
            return None
        a_m = max(a_m, sd * sd / (2.0 * remaining))
    return stop_segment(t0, s, sd, a_m, what), s + 0.5 * sd * sd / a_m < s_end - 1e-12


def trapezoid_for_duration(d: float, t: float, a: float) -> tuple[float, float]:
    """Cruise speed and acceleration of the trapezoid covering ``d`` in exactly ``t``.

    Keeps ``a`` when ``a t^2 >= 4 d`` (cruise ``v = (a t - sqrt(a^2 t^2 - 4 a d)) / 2``),
    otherwise the triangle with ``a = 4 d / t^2``, ``v = 2 d / t``.
    """
    if a > 0.0 and a * t * t >= 4.0 * d:
        v = 0.5 * (a * t - math.sqrt(max(0.0, a * a * t * t - 4.0 * a * d)))
        return v, a
    return 2.0 * d / t, 4.0 * d / (t * t)


def trapezoid_duration(d: float, v: float, a: float) -> float:
    """Duration of UR's rest-to-rest trapezoid (``v``, ``a``) over ``d`` (0 for no distance)."""
    if d <= 0.0:
        return 0.0
    return d / v + v / a if d > v * v / a else 2.0 * math.sqrt(d / a)


def profile_speed(s: float, length: float, v: float, a: float) -> float:
    """Path speed of the rest-to-rest trapezoid (v, a) over ``length`` at path position ``s``."""
    ramp_in = math.sqrt(2.0 * a * max(s, 0.0))
    ramp_out = math.sqrt(2.0 * a * max(length - s, 0.0))
    return max(0.0, min(v, ramp_in, ramp_out))


__all__ = [
    "REST",
    "Profile",
    "Segment",
    "move_segment",
    "profile_speed",
    "run_ruckig",
    "stop_along",
    "stop_segment",
    "trapezoid_duration",
    "trapezoid_for_duration",
]
