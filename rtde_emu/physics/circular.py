"""movec: a circular TCP arc from the current pose through a via point to an end point.

Theory of operation
-------------------
The three TCP positions (start = FK of the current joints, ``pose_via``, ``pose_to``) fix a
circle: its centre is the circumcentre of the triangle, its normal ``n`` the direction of
``(via - start) x (to - start)``, so that turning about ``n`` from the start meets the via point
before the end point. The arc runs from the start to the end point through the via point; its
angle ``phi`` may exceed pi. Three (nearly) collinear or coincident points have no circle and
raise :class:`MotionError` before anything moves.

Orientation, after UR's script manual (``mode`` argument):

* ``mode = 0`` (unconstrained): the orientation turns from the start orientation to the
  orientation of ``pose_to`` about one fixed base-frame axis, progressing with the arc exactly
  as movel does along its line; the via point's orientation is ignored.
* ``mode = 1`` (fixed): the orientation keeps its relation to the arc tangent: it turns about
  the circle normal ``n`` by the swept angle, so a tool that starts tangent to the arc stays
  tangent. Only the position of ``pose_to`` is used.

Timing: "accelerates to and moves at constant tool speed v" -- a trapezoid (``a``, ``v``) in
the arc length, like movel. In mode 0, as for movel, the rotation has its own limits
(``ROTATION_SPEED_RATIO`` times ``v`` and ``a``) and the slower of the two sets the profile; in
mode 1 the rotation is tied to the arc, and the arc length alone sets the profile so the TCP
runs at exactly ``v``.

Execution reuses :class:`~rtde_emu.physics.trajectory.LinearMotion` (IK every tick nearest the
previous setpoint, joint speeds from the Jacobian, jump detection, stopl along the path, speed
slider); only the pose along the path and its twist differ. Before the move starts, IK is solved
along the arc (reachability, joint speed limits, singularities), exactly as for movel.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import (
    fk_flange,
    matrix_to_rotvec,
    pose_to_matrix,
    rotvec_to_matrix,
)
from rtde_emu.physics.robots import RobotModel
from rtde_emu.physics.trajectory.motion import JointSpeedError, MotionError, Vec, check_positive
from rtde_emu.physics.trajectory.planned import LinearMotion
from rtde_emu.physics.trajectory.planners import SLOWING_ROUNDS, linear_limits
from rtde_emu.physics.trajectory.profiles import move_segment

# Below this (sine of the angle at the start between the chords) the points count as collinear.
_MIN_SINE = 1e-6
# Points closer than this [m] count as coincident.
_MIN_CHORD = 1e-6
MOVEC_MODES = (0, 1)


class ArcMotion(LinearMotion):
    """A movec in progress; implements :class:`~rtde_emu.physics.trajectory.Motion`.

    Position at path parameter s: ``c + rho (cos(phi lam) e1 + sin(phi lam) e2)`` with
    ``lam = s / length``; orientation: ``exp([w] lam) R0`` where ``w`` is the start-to-goal
    rotation (mode 0) or ``phi * n`` (mode 1).
    """

    def __init__(
        self,
        *,
        center: Vec,
        rho: float,
        e1: Vec,
        e2: Vec,
        phi: float,
        w: Vec,
        **kwargs: object,
    ) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]
        self.center = center
        self.radius = rho
        self._e1 = e1
        self._e2 = e2
        self._phi = phi
        self._w = w
        self.what = "movec"

    @property
    def arc_angle(self) -> float:
        """Angle swept from the start to the end point [rad]."""
        return self._phi

    def pose_matrix(self, s: float) -> NDArray[np.float64]:
        length = self.length
        lam = s / length if length > 0.0 else 0.0
        ang = self._phi * lam
        t = np.eye(4)
        t[:3, :3] = rotvec_to_matrix(self._w * lam) @ self.start_rotation
        t[:3, 3] = self.center + self.radius * (math.cos(ang) * self._e1 + math.sin(ang) * self._e2)
        return t

    def unit_twist(self, s: float) -> Vec:
        length = self.length
        if length <= 0.0:
            return np.zeros(6)
        lam = s / length
        ang = self._phi * lam
        k = self._phi / length
        v = self.radius * k * (-math.sin(ang) * self._e1 + math.cos(ang) * self._e2)
        return np.concatenate([v, self._w / length])


def circle_through(p0: Vec, p1: Vec, p2: Vec) -> tuple[Vec, float, Vec, Vec, Vec, float, float]:
    """Circle through three points, travelled p0 -> p1 -> p2.

    Returns (centre, radius, normal, e1, e2, angle of p1, angle of p2): ``e1`` points from the
    centre to ``p0``, ``e2 = n x e1``; angles are measured about ``n`` from ``e1`` in [0, 2 pi).
    Raises MotionError for coincident or collinear points.
    """
    a = p1 - p0
    b = p2 - p0
    la, lb, lc = float(np.linalg.norm(a)), float(np.linalg.norm(b)), float(np.linalg.norm(p2 - p1))
    if min(la, lb, lc) < _MIN_CHORD:
        raise MotionError("movec: the start, via and end points must be distinct")
    axb = np.cross(a, b)
    sin_start = float(np.linalg.norm(axb)) / (la * lb)
    if sin_start < _MIN_SINE:
        raise MotionError("movec: the start, via and end points are collinear: no circle")
    n = axb / float(np.linalg.norm(axb))
    # circumcentre relative to p0
    rel = (np.cross(axb, a) * (lb * lb) + np.cross(b, axb) * (la * la)) / (2.0 * float(axb @ axb))
    center = p0 + rel
    rho = float(np.linalg.norm(rel))
    e1 = (p0 - center) / rho
    e2 = np.cross(n, e1)

    def angle(p: Vec) -> float:
        d = p - center
        return math.atan2(float(d @ e2), float(d @ e1)) % (2.0 * math.pi)

    return center, rho, n, e1, e2, angle(p1), angle(p2)


def plan_movec(
    model: RobotModel,
    q_start: FloatVec,
    pose_via: FloatVec,
    pose_to: FloatVec,
    a: float,
    v: float,
    r: float = 0.0,
    mode: int = 0,
    tcp: FloatVec = (0, 0, 0, 0, 0, 0),
) -> ArcMotion:
    """movec(pose_via, pose_to, a, v, r, mode): circular arc; see the module docstring.

    ``a`` [m/s^2] and ``v`` [m/s] shape the trapezoid along the arc; ``r`` (blend radius) has no
    effect on a lone move, which ends at rest. ``mode`` 0 interpolates the orientation to that
    of ``pose_to``, 1 keeps it fixed relative to the arc tangent. Raises MotionError (nothing
    has moved) for collinear points, an unreachable arc or a singularity; an arc too fast for
    the joints is slowed until they can make it.
    """
    del r
    check_positive("movec", a=a, v=v)
    if mode not in MOVEC_MODES:
        raise ValueError(f"movec: mode must be 0 (unconstrained) or 1 (fixed), got {mode}")
    q0 = np.asarray(q_start, dtype=np.float64).copy()
    tcp_m = pose_to_matrix(tcp)
    t0 = fk_flange(model, q0) @ tcp_m
    p0 = t0[:3, 3].copy()
    p1 = np.asarray(pose_via[:3], dtype=np.float64)
    t2 = pose_to_matrix(pose_to)
    p2 = t2[:3, 3].copy()
    center, rho, n, e1, e2, _phi1, phi2 = circle_through(p0, p1, p2)
    arc = rho * phi2
    if mode == 0:
        w = np.array(matrix_to_rotvec(t2[:3, :3] @ t0[:3, :3].T))
        length, v_p, a_p, unit = linear_limits(arc, float(np.linalg.norm(w)), a, v)
    else:
        w = n * phi2
        length, v_p, a_p, unit = arc, v, a, 1.0
    nsamp = int(min(96, max(12, math.ceil(arc / 0.01 + phi2 / 0.1))))
    # an arc too fast for the joints is slowed along its path until they can make it, as for
    # movel (the controller's trajectory limiter; trajectory.limits' module docstring)
    for _ in range(SLOWING_ROUNDS):
        seg = move_segment(0.0, 0.0, 0.0, length, v_p, a_p, 0.0, "movec")
        motion = ArcMotion(
            center=center, rho=rho, e1=e1, e2=e2, phi=phi2, w=w,
            model=model, q_start=q0, t_start=t0, dp=np.zeros(3), dw=np.zeros(3), length=length,
            segment=seg, tcp=tcp, unit_accel=unit, q_end=None,
        )  # fmt: skip
        try:
            motion.check_path(nsamp, v_p, a_p)
            return motion
        except JointSpeedError as exc:
            k = exc.ratio * 1.02
            v_p, a_p = v_p / k, a_p / (k * k)
    raise MotionError("movec: the path cannot be timed within the joint speed limits")


__all__ = ["ArcMotion", "circle_through", "plan_movec"]
