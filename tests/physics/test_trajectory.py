"""movej / movel / stopj / stopl profiles as a client would observe them, tick by tick."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtde_emu.physics.kinematics import (
    fk_flange,
    fk_tcp,
    matrix_to_pose,
    matrix_to_rotvec,
    pose_to_matrix,
)
from rtde_emu.physics.robots import UR3E
from rtde_emu.physics.trajectory import (
    ROTATION_SPEED_RATIO,
    JointMotion,
    LinearMotion,
    Motion,
    MotionError,
    plan_movej,
    plan_movel,
    plan_movep,
    plan_stop,
    plan_stopl,
)

DT = 0.002
HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])


def ur_trapezoid(d: float, a: float, v: float) -> float:
    """UR's movej/movel duration for distance d (written independently of the planner)."""
    return d / v + v / a if d > v * v / a else 2.0 * math.sqrt(d / a)


def run(motion: Motion, limit: float = 30.0) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    out = []
    while not motion.done:
        out.append(motion.step(DT))
        assert len(out) * DT < limit
    return out


@pytest.mark.parametrize(
    ("dq", "a", "v", "t"),
    [
        ((1.0, 0.5, -0.3, 0.2, 0.1, -0.4), 1.4, 1.05, 0.0),  # long: trapezoid
        ((0.05, 0.0, 0.02, 0.0, 0.0, 0.0), 1.4, 1.05, 0.0),  # short: triangle
        ((0.0, -0.3, 0.0, 0.0, 0.0, 0.0), 0.5, 0.5, 0.0),  # triangle, python-urx a/v
        ((0.0, 0.0, 0.0, -2.5, 1.0, 0.0), 3.0, 2.0, 0.0),  # trapezoid led by a wrist joint
        ((1.0, 0.5, -0.3, 0.2, 0.1, -0.4), 1.4, 1.05, 3.0),  # long with t override
        ((0.05, 0.0, 0.02, 0.0, 0.0, 0.0), 1.4, 1.05, 2.0),  # short with t (cruise at low v)
        ((0.6, 0.0, 0.0, 0.0, 0.0, 0.0), 1.4, 1.05, 0.5),  # t shorter than a allows: triangle
    ],
)
def test_movej_duration_matches_ur_formula(
    dq: tuple[float, ...], a: float, v: float, t: float
) -> None:
    goal = HOME + np.array(dq)
    motion = plan_movej(HOME, goal, a, v, t)
    samples = run(motion)
    expected = t if t > 0 else ur_trapezoid(max(abs(x) for x in dq), a, v)
    assert len(samples) * DT == pytest.approx(expected, rel=0.02, abs=DT)
    q, qd, _ = samples[-1]
    assert np.max(np.abs(q - goal)) < 1e-12 and np.max(np.abs(qd)) == 0.0
    lead_speed = max(float(np.max(np.abs(s[1]))) for s in samples)
    if t == 0.0:
        assert lead_speed <= v + 1e-9


def test_movej_joint_speed_limit_caps_v() -> None:
    # Base joint asked for 10 rad/s: the UR3e base joint runs at most 180 deg/s.
    motion = plan_movej(HOME, HOME + np.array([5.0, 0, 0, 0, 0, 0]), a=3.0, v=10.0)
    samples = run(motion)
    assert max(abs(s[1][0]) for s in samples) == pytest.approx(math.pi, rel=1e-6)
    assert len(samples) * DT == pytest.approx(ur_trapezoid(5.0, 3.0, math.pi), rel=0.02)


def test_movej_joints_start_and_stop_together() -> None:
    dq = np.array([1.0, 0.5, -0.3, 0.2, 0.1, -0.4])
    motion = plan_movej(HOME, HOME + dq, 1.4, 1.05)
    progress = []
    for q, _, _ in run(motion):
        ratios = (q - HOME) / dq
        assert np.max(ratios) - np.min(ratios) < 1e-6
        progress.append(ratios[0])
    assert progress[0] > 0.0 and progress[-1] == pytest.approx(1.0)
    assert all(b >= a for a, b in zip(progress, progress[1:], strict=False))


def test_movej_with_sideways_start_velocity_ends_at_goal_at_rest() -> None:
    goal = HOME + np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.0])
    motion = plan_movej(HOME, goal, 1.4, 1.05, qd_start=[0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    samples = run(motion)
    assert samples[0][1][2] > 0.25  # starts with the given velocity
    q, qd, _ = samples[-1]
    assert np.max(np.abs(q - goal)) < 1e-9 and np.max(np.abs(qd)) == 0.0


def test_speed_scale_stretches_time_and_scales_speed() -> None:
    dq = np.array([0.8, 0, 0, 0, 0, 0])
    full = run(plan_movej(HOME, HOME + dq, 1.4, 1.05))
    slow_motion = plan_movej(HOME, HOME + dq, 1.4, 1.05)
    slow_motion.speed_scale = 0.5
    slow = run(slow_motion)
    assert len(slow) == pytest.approx(2 * len(full), abs=2)
    assert max(s[1][0] for s in slow) == pytest.approx(0.5 * max(s[1][0] for s in full), rel=1e-3)


def _decel_from_speeds(speeds: list[float]) -> list[float]:
    return [(a - b) / DT for a, b in zip(speeds, speeds[1:], strict=False)]


def test_stopj_decelerates_at_a_and_ends_at_rest() -> None:
    dq = np.array([2.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    motion = plan_movej(HOME, HOME + dq, 1.4, 1.05)
    for _ in range(int(1.0 / DT)):  # cruising at 1.05 rad/s after 0.75 s
        q_before, qd_before, _ = motion.step(DT)
    motion.stop(2.0)
    samples = run(motion)
    assert qd_before[0] == pytest.approx(1.05)
    positions = [q_before] + [s[0] for s in samples]
    lead = [abs(p1[0] - p0[0]) / DT for p0, p1 in zip(positions, positions[1:], strict=False)]
    decel = _decel_from_speeds(lead)
    assert decel[1:-1] == pytest.approx([2.0] * (len(decel) - 2), rel=0.01)
    assert len(samples) * DT == pytest.approx(1.05 / 2.0, abs=2 * DT)
    assert np.max(np.abs(samples[-1][1])) == 0.0 and lead[-1] < 0.01
    # Along the current direction: the displacement stays parallel to dq.
    disp = samples[-1][0] - q_before
    assert float(np.max(np.abs(disp - dq * (disp @ dq) / (dq @ dq)))) < 1e-9


def test_stopj_near_the_end_does_not_overshoot_the_target() -> None:
    goal = HOME + np.array([0.6, 0, 0, 0, 0, 0])
    motion = plan_movej(HOME, goal, 1.4, 1.05)
    while motion.elapsed < motion.duration - 0.1:
        motion.step(DT)
    motion.stop(0.1)  # too gentle to stop before the target
    samples = run(motion)
    assert max(s[0][0] for s in samples) <= goal[0] + 1e-12


def test_plan_stop_from_a_bare_joint_state() -> None:
    qd = np.array([0.5, -0.25, 0.0, 0.0, 1.0, 0.0])
    motion = plan_stop(HOME, qd, 4.0)
    samples = run(motion)
    assert isinstance(motion, JointMotion)
    assert len(samples) * DT == pytest.approx(1.0 / 4.0, abs=DT)
    # Each joint travels v^2 / (2 a) scaled by its share of the leading speed.
    travel = samples[-1][0] - HOME
    assert travel == pytest.approx(qd * 1.0 / (2 * 4.0), abs=1e-9)
    assert plan_stop(HOME, np.zeros(6), 1.0).done


def _line_deviation(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = (b - a) / np.linalg.norm(b - a)
    r = p - a
    return float(np.linalg.norm(r - d * (r @ d)))


@pytest.mark.parametrize(
    ("offset", "rot", "a", "v"),
    [
        ((0.10, 0.05, -0.05), (0.0, 0.0, 0.0), 1.2, 0.25),  # trapezoid
        ((-0.02, 0.01, 0.0), (0.0, 0.0, 0.0), 1.2, 0.25),  # triangle
        ((0.0, 0.15, 0.05), (0.0, 0.0, 0.3), 0.5, 0.1),  # with a small rotation
    ],
)
def test_movel_is_straight_and_follows_the_trapezoid(
    offset: tuple[float, float, float], rot: tuple[float, float, float], a: float, v: float
) -> None:
    start = np.array(fk_tcp(UR3E, HOME))
    goal_m = pose_to_matrix(start)
    goal_m[:3, 3] += offset
    goal_m[:3, :3] = pose_to_matrix((0, 0, 0, *rot))[:3, :3] @ goal_m[:3, :3]
    goal = np.array(matrix_to_pose(goal_m))
    motion = plan_movel(UR3E, HOME, goal, a, v)
    samples = run(motion)
    p0, p1 = start[:3], goal[:3]
    dist = float(np.linalg.norm(p1 - p0))
    for q, _, _ in samples:
        t = fk_flange(UR3E, q)
        assert _line_deviation(t[:3, 3], p0, p1) < 1e-4
    assert len(samples) * DT == pytest.approx(ur_trapezoid(dist, a, v), rel=0.02, abs=DT)
    final = fk_flange(UR3E, samples[-1][0])
    assert np.max(np.abs(final - goal_m)) < 1e-9
    # TCP speed peaks at v (trapezoid) or below (triangle); reported qd is consistent with it.
    tcp_speeds = [
        float(np.linalg.norm(fk_flange(UR3E, b[0])[:3, 3] - fk_flange(UR3E, a_[0])[:3, 3])) / DT
        for a_, b in zip(samples, samples[1:], strict=False)
    ]
    assert max(tcp_speeds) <= v * 1.001


def test_movel_rotation_progresses_with_translation() -> None:
    start_m = fk_flange(UR3E, HOME)
    goal_m = start_m.copy()
    goal_m[:3, 3] += (0.0, 0.1, 0.0)
    goal_m[:3, :3] = pose_to_matrix((0, 0, 0, 0.0, 0.0, 0.2))[:3, :3] @ start_m[:3, :3]
    motion = plan_movel(UR3E, HOME, matrix_to_pose(goal_m), 1.2, 0.25)
    for q, _, _ in run(motion):
        t = fk_flange(UR3E, q)
        frac = (t[1, 3] - start_m[1, 3]) / 0.1
        rel = t[:3, :3] @ start_m[:3, :3].T
        angle = math.atan2(rel[1, 0] - rel[0, 1], rel[0, 0] + rel[1, 1])
        assert angle == pytest.approx(0.2 * frac, abs=1e-9)


def test_movel_pure_rotation_uses_the_rotation_limits() -> None:
    start_m = fk_flange(UR3E, HOME)
    goal_m = start_m.copy()
    goal_m[:3, :3] = pose_to_matrix((0, 0, 0, 0.0, 0.0, 0.8))[:3, :3] @ start_m[:3, :3]
    motion = plan_movel(UR3E, HOME, matrix_to_pose(goal_m), 1.2, 0.25)
    samples = run(motion)
    k = ROTATION_SPEED_RATIO
    assert len(samples) * DT == pytest.approx(ur_trapezoid(0.8, k * 1.2, k * 0.25), rel=0.02)
    for q, _, _ in samples:
        assert np.max(np.abs(fk_flange(UR3E, q)[:3, 3] - start_m[:3, 3])) < 1e-9


def test_movel_with_t_lasts_t() -> None:
    start = np.array(fk_tcp(UR3E, HOME))
    goal = start + np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    samples = run(plan_movel(UR3E, HOME, goal, 1.2, 0.25, t=1.5))
    assert len(samples) * DT == pytest.approx(1.5, abs=1.5 * DT)


def test_stopl_decelerates_along_the_line_at_a() -> None:
    start = np.array(fk_tcp(UR3E, HOME))
    goal = start + np.array([0.15, 0.1, 0.0, 0.0, 0.0, 0.0])
    motion = plan_movel(UR3E, HOME, goal, 1.2, 0.25)
    for _ in range(int(0.4 / DT)):
        q_before, _, _ = motion.step(DT)
    motion.stop(0.5)
    samples = run(motion)
    points = [fk_flange(UR3E, q_before)[:3, 3]] + [fk_flange(UR3E, s[0])[:3, 3] for s in samples]
    speeds = [float(np.linalg.norm(b - a)) / DT for a, b in zip(points, points[1:], strict=False)]
    decel = _decel_from_speeds(speeds)
    assert speeds[0] == pytest.approx(0.25, rel=0.01)
    assert decel[1:-1] == pytest.approx([0.5] * (len(decel) - 2), rel=0.01)
    assert len(samples) * DT == pytest.approx(0.25 / 0.5, abs=2 * DT)
    assert np.max(np.abs(samples[-1][1])) == 0.0
    for p in points:
        assert _line_deviation(p, start[:3], goal[:3]) < 1e-4
    assert float(np.linalg.norm(points[-1] - start[:3])) < float(
        np.linalg.norm(goal[:3] - start[:3])
    )


def test_plan_stopl_from_a_bare_joint_state() -> None:
    # Joint speeds that move the TCP at 0.2 m/s along +y: take them from a movel.
    start = np.array(fk_tcp(UR3E, HOME))
    mv = plan_movel(UR3E, HOME, start + np.array([0, 0.2, 0, 0, 0, 0]), 1.2, 0.2)
    for _ in range(int(0.5 / DT)):
        q, qd, _ = mv.step(DT)
    motion = plan_stopl(UR3E, q, qd, 1.0)
    assert isinstance(motion, LinearMotion)
    samples = run(motion)
    assert len(samples) * DT == pytest.approx(0.2 / 1.0, abs=2 * DT)
    p_start = fk_flange(UR3E, q)[:3, 3]
    p_end = fk_flange(UR3E, samples[-1][0])[:3, 3]
    assert p_end - p_start == pytest.approx([0.0, 0.2 * 0.2 / 2.0, 0.0], abs=1e-6)


def test_unreachable_movel_raises_before_any_step() -> None:
    start = np.array(fk_tcp(UR3E, HOME))
    with pytest.raises(MotionError, match="not reachable"):
        plan_movel(UR3E, HOME, start + np.array([1.0, 0, 0, 0, 0, 0]), 1.2, 0.25)


def test_movel_through_the_base_axis_is_refused() -> None:
    # Goal mirrored through the base z axis: reachable, but the line crosses the shoulder
    # cylinder where no IK solution exists.
    start = np.array(fk_tcp(UR3E, HOME))
    goal = start.copy()
    goal[0], goal[1] = -start[0], -start[1]
    with pytest.raises(MotionError, match="path is not reachable"):
        plan_movel(UR3E, HOME, goal, 1.2, 0.25)


def test_movel_through_a_wrist_singularity_is_refused_with_urs_text() -> None:
    # Wrist 2 passes through 0 on the way: wrists 1 and 3 would have to spin without bound.
    qa = np.array([0.2, -1.3, 1.4, -1.2, 0.15, 0.3])
    qb = qa + np.array([0.0, 0.05, 0.0, 0.0, -0.3, 0.0])
    with pytest.raises(MotionError, match="wrist singularity") as err:
        plan_movel(UR3E, qa, fk_tcp(UR3E, qb), 1.2, 0.25)
    assert "C204A7" in str(err.value) and "Robot approaching singularity" in str(err.value)


def test_movel_jump_while_moving_raises_and_keeps_the_last_good_setpoint() -> None:
    # A plan whose path check is bypassed (as if the path changed under it): the step that
    # would flip the wrist raises instead of handing out the jump, and no NaN ever comes out.
    qa = np.array([0.2, -1.3, 1.4, -1.2, 0.15, 0.3])
    qb = qa + np.array([0.0, 0.05, 0.0, 0.0, -0.3, 0.0])
    safe = plan_movel(UR3E, qa, fk_tcp(UR3E, qa + np.array([0.0, 0.05, 0, 0, 0, 0])), 1.2, 0.25)
    t_goal = pose_to_matrix(fk_tcp(UR3E, qb))
    t_start = fk_flange(UR3E, qa)
    motion = LinearMotion(
        model=UR3E, q_start=qa, t_start=t_start, dp=t_goal[:3, 3] - t_start[:3, 3],
        dw=np.array(matrix_to_rotvec(t_goal[:3, :3] @ t_start[:3, :3].T)),
        length=float(np.linalg.norm(t_goal[:3, 3] - t_start[:3, 3])),
        segment=safe.segment, tcp=(0, 0, 0, 0, 0, 0), unit_accel=1.0, q_end=None,
    )  # fmt: skip
    last = qa
    with pytest.raises(MotionError, match="C204A7|C150"):
        while not motion.done:
            q, qd, _ = motion.step(DT)
            assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd))
            assert np.max(np.abs(q - last)) < 2 * math.pi * DT * 1.5
            last = q
    assert np.max(np.abs(motion.q - last)) == 0.0


def test_movel_that_needs_a_joint_beyond_its_speed_limit_is_slowed_on_its_path() -> None:
    from rtde_emu.physics.trajectory import safety_speed_limits

    # A fast turn about the tool axis: wrist 3 would exceed its limit at v = 2 (8 rad/s).
    goal = fk_flange(UR3E, HOME)
    goal[:3, :3] = goal[:3, :3] @ pose_to_matrix((0, 0, 0, 0, 0, 1.5))[:3, :3]
    fast = plan_movel(UR3E, HOME, matrix_to_pose(goal), 30.0, 2.0)
    qd = np.array([fast.sample(t)[1] for t in np.arange(0.0, fast.duration, DT)])
    assert np.max(np.abs(qd[:, 5])) <= safety_speed_limits(UR3E)[5] * (1.0 + 1e-3)
    # slower than asked (1.5 rad at 8 rad/s would take ~0.19 s) ...
    assert fast.duration > 1.5 / (4.0 * 2.0) * 1.1
    # ... and on the same path, to the same goal
    end = fk_flange(UR3E, fast.sample(fast.duration)[0])
    assert np.allclose(end, goal, atol=1e-6)


def test_movel_that_leaves_the_joint_limits_is_refused() -> None:
    q = HOME.copy()
    q[3] = 6.1  # wrist 1 close to +2 pi; the move turns it on past the limit
    with pytest.raises(MotionError, match="Wrist 1 would leave its position limits.*C150"):
        plan_movel(UR3E, q, fk_tcp(UR3E, q + np.array([0, 0, 0, 0.4, 0, 0])), 1.2, 0.25)


def test_movej_beyond_the_joint_limits_is_refused() -> None:
    with pytest.raises(MotionError, match="Base target 7.0000 rad is outside its limits"):
        plan_movej(HOME, HOME + np.array([7.0, 0, 0, 0, 0, 0]), 1.4, 1.05)
    # wrist 3 is unlimited on the UR3e
    far = HOME + np.array([0, 0, 0, 0, 0, 8.0])
    samples = run(plan_movej(HOME, far, 3.0, 6.0))
    assert samples[-1][0][5] == pytest.approx(8.0)


def test_lone_movep_runs_like_movel() -> None:
    start = np.array(fk_tcp(UR3E, HOME))
    goal = start + np.array([0.08, -0.04, 0.02, 0.0, 0.0, 0.0])
    samples = run(plan_movep(UR3E, HOME, goal, 1.2, 0.25, r=0.01))
    assert len(samples) * DT == pytest.approx(
        ur_trapezoid(float(np.linalg.norm(goal[:3] - start[:3])), 1.2, 0.25), rel=0.02, abs=DT
    )
    for q, _, _ in samples:
        assert _line_deviation(fk_flange(UR3E, q)[:3, 3], start[:3], goal[:3]) < 1e-4


def test_zero_length_moves_are_done_immediately() -> None:
    assert plan_movej(HOME, HOME, 1.4, 1.05).done
    assert plan_movel(UR3E, HOME, fk_tcp(UR3E, HOME), 1.2, 0.25).done


def test_invalid_arguments_are_rejected() -> None:
    with pytest.raises(ValueError):
        plan_movej(HOME, HOME + 0.1, a=0.0, v=1.0)
    with pytest.raises(ValueError):
        plan_movel(UR3E, HOME, fk_tcp(UR3E, HOME), a=1.2, v=-0.1)


def test_a_linear_move_too_fast_for_the_joints_is_slowed_timed_or_not() -> None:
    from rtde_emu.physics import kinematics as kin
    from rtde_emu.physics.trajectory import safety_speed_limits

    q0 = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    pose = list(kin.fk_tcp(UR3E, q0))
    goal = [pose[0] + 0.25, pose[1] - 0.1, pose[2], *pose[3:]]
    limits = safety_speed_limits(UR3E)
    for motion in (
        plan_movel(UR3E, q0, goal, 20.0, 3.0),  # slowed to fit
        plan_movel(UR3E, q0, goal, 20.0, 3.0, t=0.05),  # an unfeasible time: stretched
    ):
        qd = np.array([motion.sample(t)[1] for t in np.arange(0.0, motion.duration, 0.002)])
        assert np.max(np.abs(qd) / limits) <= 1.0 + 1e-3
        assert motion.sample(motion.duration)[0] == pytest.approx(
            kin.ik_nearest(UR3E, goal, q0), abs=1e-6
        )


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(-7.0, 7.0), min_size=6, max_size=6),
    st.lists(st.floats(-0.05, 0.05), min_size=6, max_size=6),
    st.sampled_from([0.002, 0.008]),
)
def test_a_joint_jumps_when_its_step_beats_the_speed_limit(
    q_prev: list[float], step: list[float], dt: float
) -> None:
    """The per-tick jump check: a joint whose step in one tick exceeds JOINT_JUMP_FACTOR times
    its speed limit jumps; of several, the one furthest beyond its limit is named."""
    from rtde_emu.physics.trajectory.limits import JOINT_JUMP_FACTOR, jumping_joint

    qd_max = np.asarray(UR3E.qd_max)
    a = np.asarray(q_prev)
    b = a + np.asarray(step)
    jump = np.abs(b - a)
    over = jump > JOINT_JUMP_FACTOR * qd_max * dt + 1e-9
    want = int(np.argmax(jump / qd_max)) if over.any() else None
    assert jumping_joint(a, b, qd_max, dt) == want


@pytest.mark.parametrize("bad", [[0.1] * 5, [0.1] * 5 + [math.nan], [0.1] * 5 + [-math.inf]])
def test_a_streamed_target_needs_six_finite_values(bad: list[object]) -> None:
    from rtde_emu.physics.servo import ServoJointMotion, SpeedJointMotion

    with pytest.raises(ValueError, match="needs 6 finite values"):
        ServoJointMotion(np.zeros(6), np.zeros(6)).command(bad, 0.002, 0.1, 300)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="needs 6 finite values"):
        SpeedJointMotion(np.zeros(6), np.zeros(6)).command(bad, 1.0)  # type: ignore[arg-type]
    # six finite values, nested as a 2 x 3 table, are six values
    ServoJointMotion(np.zeros(6), np.zeros(6)).command([[0.1] * 3] * 2, 0.002, 0.1, 300)  # type: ignore[arg-type]


# wrist 2 near zero: the condition number grows as 1 / wrist 2 (1.2e-7: 8.8e7, within the limit
# while the cheap bound is not, so the singular values decide)
@pytest.mark.parametrize("wrist2", [0.0, 1e-12, 1e-9, 1e-8, 1e-7, 1.2e-7, 1e-6, 1e-3, 0.3])
def test_speedl_refuses_exactly_where_the_jacobians_condition_number_passes_1e8(
    wrist2: float,
) -> None:
    # speedl's singularity test is the condition number s_max / s_min against 1e8; a cheaper
    # bound decides most ticks, and the ones it cannot decide must come out the same
    from rtde_emu.physics.kinematics import jacobian
    from rtde_emu.physics.servo import SpeedLinearMotion

    q = np.array([0.2, -1.3, 1.5, -1.6, wrist2, 0.4])
    tcp = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    sv = np.linalg.svd(jacobian(UR3E, q, tcp), compute_uv=False)
    singular = not sv[0] <= 1e8 * sv[-1]
    motion = SpeedLinearMotion(q, np.zeros(6), tcp=tcp, model=UR3E)
    motion.command([0.0, 0.0, 0.05, 0.0, 0.0, 0.0], 0.5)
    if singular:
        with pytest.raises(MotionError, match="speedl: the robot is at a singularity"):
            motion.step()
    else:
        _q, qd, _qdd = motion.step()
        twist = jacobian(UR3E, q, tcp) @ qd
        assert twist[2] > 0.0 and np.allclose(twist, [0, 0, twist[2], 0, 0, 0], atol=1e-9)
