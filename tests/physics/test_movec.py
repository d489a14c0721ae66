"""movec: the TCP path is the circle through start, via and end point, with UR's two modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtde_emu.physics.circular import circle_through, plan_movec
from rtde_emu.physics.kinematics import fk_flange, fk_tcp, matrix_to_pose, pose_to_matrix
from rtde_emu.physics.robots import UR3E
from rtde_emu.physics.trajectory import Motion, MotionError

DT = 0.002
HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
START = np.array(fk_tcp(UR3E, HOME))


def run(motion: Motion) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    out = []
    while not motion.done:
        out.append(motion.step(DT))
        assert len(out) * DT < 10.0
    return out


def offset(dp: tuple[float, float, float]) -> np.ndarray:
    return START + np.array([*dp, 0.0, 0.0, 0.0])


def test_circle_through_three_points_is_exact() -> None:
    p0, p1, p2 = np.array([0.0, 0, 0]), np.array([1.0, 1, 0]), np.array([2.0, 0, 0])
    center, rho, n, _e1, _e2, phi1, phi2 = circle_through(p0, p1, p2)
    assert center == pytest.approx([1.0, 0.0, 0.0]) and rho == pytest.approx(1.0)
    assert n == pytest.approx([0.0, 0.0, -1.0])  # p0 -> p1 -> p2 turns clockwise seen from +z
    assert phi1 == pytest.approx(math.pi / 2) and phi2 == pytest.approx(math.pi)


@pytest.mark.parametrize(
    ("via", "to"),
    [
        ((0.05, 0.05, 0.0), (0.10, 0.0, 0.0)),  # half circle in the horizontal plane
        ((0.03, 0.0, 0.03), (0.06, 0.0, 0.0)),  # vertical half circle
        ((0.02, 0.06, 0.01), (-0.04, 0.08, 0.0)),  # more than half a turn
    ],
    ids=["half_horizontal", "half_vertical", "large_arc"],
)
def test_movec_stays_on_its_circle_passes_the_via_point_and_ends_at_the_target(
    via: tuple[float, float, float], to: tuple[float, float, float]
) -> None:
    motion = plan_movec(UR3E, HOME, offset(via), offset(to), 1.2, 0.25)
    samples = run(motion)
    points = np.array([fk_flange(UR3E, q)[:3, 3] for q, _, _ in samples])
    radial = np.abs(np.linalg.norm(points - motion.center, axis=1) - motion.radius)
    assert float(np.max(radial)) < 1e-4  # on the circle within 0.1 mm
    normal = np.cross(offset(via)[:3] - START[:3], offset(to)[:3] - START[:3])
    normal /= np.linalg.norm(normal)
    assert float(np.max(np.abs((points - START[:3]) @ normal))) < 1e-9  # in its plane
    assert float(np.min(np.linalg.norm(points - offset(via)[:3], axis=1))) < 0.25 * DT * 1.01
    assert points[-1] == pytest.approx(offset(to)[:3], abs=1e-9)
    # trapezoid along the arc length at the TCP speed v
    arc = motion.radius * motion.arc_angle
    expected = arc / 0.25 + 0.25 / 1.2 if arc > 0.25**2 / 1.2 else 2 * math.sqrt(arc / 1.2)
    assert len(samples) * DT == pytest.approx(expected, rel=0.02, abs=DT)
    speeds = np.linalg.norm(np.diff(points, axis=0), axis=1) / DT
    assert float(np.max(speeds)) <= 0.25 * 1.001
    assert np.max(np.abs(samples[-1][1])) == 0.0


def test_movec_mode_0_turns_the_orientation_to_the_end_pose() -> None:
    goal = fk_flange(UR3E, HOME)
    goal[:3, 3] += (0.10, 0.0, 0.0)
    goal[:3, :3] = pose_to_matrix((0, 0, 0, 0, 0, 0.4))[:3, :3] @ goal[:3, :3]
    samples = run(
        plan_movec(UR3E, HOME, offset((0.05, 0.05, 0.0)), matrix_to_pose(goal), 1.2, 0.25)
    )
    final = fk_flange(UR3E, samples[-1][0])
    assert np.max(np.abs(final - goal)) < 1e-9


def test_movec_mode_1_keeps_the_orientation_relative_to_the_tangent() -> None:
    # The start orientation is kept relative to the arc: the tool turns about the circle normal
    # by the swept angle, whatever orientation pose_to asks for.
    to = offset((0.10, 0.0, 0.0))
    to[3:] = (0.0, 0.0, 0.0)  # ignored in fixed mode
    motion = plan_movec(UR3E, HOME, offset((0.05, 0.05, 0.0)), to, 1.2, 0.25, mode=1)
    r0 = fk_flange(UR3E, HOME)[:3, :3]
    e1 = (START[:3] - motion.center) / motion.radius
    for q, _, _ in run(motion)[::25]:
        t = fk_flange(UR3E, q)
        radial = (t[:3, 3] - motion.center) / motion.radius
        # the tool's attitude seen from the rotating radial frame is constant
        swept = math.atan2(float(np.cross(e1, radial)[2]), float(e1 @ radial))
        rz = pose_to_matrix((0, 0, 0, 0, 0, swept))[:3, :3]
        # within the knots' tolerance (planned.SPAN_Q_TOLERANCE, 1e-8 rad per joint): the
        # ticks between knots follow the exact IK to that, not to the last bit
        assert t[:3, :3] == pytest.approx(rz @ r0, abs=1e-8)


def test_collinear_points_are_refused() -> None:
    with pytest.raises(MotionError, match="collinear"):
        plan_movec(UR3E, HOME, offset((0.05, 0.0, 0.0)), offset((0.10, 0.0, 0.0)), 1.2, 0.25)
    with pytest.raises(MotionError, match="distinct"):
        plan_movec(UR3E, HOME, START, offset((0.10, 0.0, 0.0)), 1.2, 0.25)


def test_unreachable_arc_is_refused_before_moving() -> None:
    with pytest.raises(MotionError, match="not reachable"):
        plan_movec(UR3E, HOME, offset((0.0, 0.0, 0.5)), offset((0.1, 0.0, 0.0)), 1.2, 0.25)


def test_stopl_on_a_movec_stops_on_the_circle() -> None:
    motion = plan_movec(UR3E, HOME, offset((0.05, 0.05, 0.0)), offset((0.10, 0.0, 0.0)), 1.2, 0.25)
    for _ in range(150):
        motion.step(DT)
    motion.stop(2.0)
    samples = run(motion)
    assert len(samples) * DT == pytest.approx(0.25 / 2.0, abs=2 * DT)
    end = fk_flange(UR3E, samples[-1][0])[:3, 3]
    assert abs(float(np.linalg.norm(end - motion.center)) - motion.radius) < 1e-6


def test_an_arc_too_fast_for_the_joints_is_slowed_on_its_circle() -> None:
    from rtde_emu.physics.trajectory import safety_speed_limits

    # a tight arc at 3 m/s: the wrist would need far more than its speed limit
    via, to = offset((0.03, 0.03, 0.0)), offset((0.06, 0.0, 0.0))
    fast = plan_movec(UR3E, HOME, via, to, 30.0, 3.0)
    samples = run(fast)
    qd = np.array([s[1] for s in samples])
    assert np.max(np.abs(qd) / safety_speed_limits(UR3E)) <= 1.0 + 1e-2
    assert len(samples) * DT > math.pi * 0.03 / 3.0 * 2  # slower than asked
    end = fk_flange(UR3E, samples[-1][0])
    assert np.allclose(end, pose_to_matrix(to), atol=1e-6)  # the same goal
