"""Blended sequences: no stop at blended corners, corners cut within r, overlapping blends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtde_emu.physics import blend
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.blend import BLEND_SKIPPED, MoveSpec, plan_sequence
from rtde_emu.physics.kinematics import fk_flange, fk_tcp
from rtde_emu.physics.robots import MODELS, UR3E
from rtde_emu.physics.trajectory import Motion, MotionError, planned
from tests.support.counting import count_calls

DT = 0.002
HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
START = np.array(fk_tcp(UR3E, HOME))


def run(motion: Motion) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    out = []
    while not motion.done:
        out.append(motion.step(DT))
        assert len(out) * DT < 20.0
    return out


def tcp_points(samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> np.ndarray:
    return np.array([fk_flange(UR3E, q)[:3, 3] for q, _, _ in samples])


def square(
    r: float, kind: str = "movel", v: float = 0.25
) -> tuple[list[MoveSpec], list[np.ndarray]]:
    corners = [
        START + np.array([0.10, 0.0, 0.0, 0, 0, 0]),
        START + np.array([0.10, 0.10, 0.0, 0, 0, 0]),
        START + np.array([0.0, 0.10, 0.0, 0, 0, 0]),
    ]
    moves = [MoveSpec(kind=kind, target=tuple(c), is_pose=True, a=1.2, v=v, r=r) for c in corners]
    return moves, [c[:3] for c in corners]


def ur_trapezoid(d: float, a: float, v: float) -> float:
    return d / v + v / a if d > v * v / a else 2.0 * math.sqrt(d / a)


@pytest.mark.parametrize("kind", ["movel", "movep"])
def test_linear_sequence_never_stops_at_blended_corners_and_stays_within_r(kind: str) -> None:
    r = 0.03
    moves, corners = square(r, kind)
    motion = plan_sequence(UR3E, HOME, moves)
    assert motion.warnings == []
    points = tcp_points(run(motion))
    speeds = np.linalg.norm(np.diff(points, axis=0), axis=1) / DT
    for corner in corners[:2]:  # the blended ones
        dist = np.linalg.norm(points - corner, axis=1)
        near = dist < r
        assert near.any()
        assert float(np.min(speeds[near[1:]])) > 0.3 * 0.25  # never below 30 % of v
        assert float(np.min(dist)) > 1e-3  # the corner itself is cut
    assert points[-1] == pytest.approx(corners[-1], abs=1e-9)
    # ...and the blends save time against stopping at each corner
    stop_time = 3 * ur_trapezoid(0.10, 1.2, 0.25)
    assert motion.duration < stop_time - 0.2


def test_linear_blend_path_leaves_the_legs_only_inside_the_blend_sphere() -> None:
    r = 0.02
    moves, corners = square(r)
    points = tcp_points(run(plan_sequence(UR3E, HOME, moves)))
    legs = [(START[:3], corners[0]), (corners[0], corners[1]), (corners[1], corners[2])]

    def off_legs(p: np.ndarray) -> float:
        out = []
        for a, b in legs:
            d = (b - a) / np.linalg.norm(b - a)
            u = min(max(float((p - a) @ d), 0.0), float(np.linalg.norm(b - a)))
            out.append(float(np.linalg.norm(p - (a + u * d))))
        return min(out)

    for p in points:
        if off_legs(p) > 1e-6:
            assert min(np.linalg.norm(p - c) for c in corners[:2]) <= r + 1e-9


def test_unblended_sequence_stops_at_each_corner() -> None:
    moves, corners = square(0.0)
    motion = plan_sequence(UR3E, HOME, moves)
    points = tcp_points(run(motion))
    speeds = np.linalg.norm(np.diff(points, axis=0), axis=1) / DT
    for corner in corners:
        dist = np.linalg.norm(points - corner, axis=1)
        i = int(np.argmin(dist))
        assert dist[i] < 1e-6  # the corner is reached (between two ticks at most)
        assert float(np.min(speeds[max(0, i - 2) : i + 2])) < 1e-3  # and the arm stops there
    assert motion.duration == pytest.approx(3 * ur_trapezoid(0.10, 1.2, 0.25), rel=1e-3)


def test_joint_sequence_blends_without_stopping() -> None:
    q1 = HOME + np.array([0.6, 0.0, 0.0, 0.0, 0.0, 0.0])
    q2 = q1 + np.array([0.0, -0.4, 0.4, 0.0, 0.0, 0.0])
    moves = [
        MoveSpec(kind="movej", target=tuple(q1), is_pose=False, a=1.4, v=1.05, r=0.05),
        MoveSpec(kind="movej", target=tuple(q2), is_pose=False, a=1.4, v=1.05),
    ]
    motion = plan_sequence(UR3E, HOME, moves)
    samples = run(motion)
    q = np.array([s[0] for s in samples])
    lead = np.array([np.max(np.abs(s[1])) for s in samples])
    i = int(np.argmin(np.linalg.norm(q - q1, axis=1)))
    assert lead[i] > 0.3 * 1.05
    assert float(np.min(np.linalg.norm(q - q1, axis=1))) > 1e-3  # q1 itself is not visited
    assert samples[-1][0] == pytest.approx(q2, abs=1e-12)
    # the joint path is a parabola between the legs: speeds stay within each joint's limit
    assert np.all(np.abs(np.array([s[1] for s in samples])) <= np.array(UR3E.qd_max) + 1e-9)
    assert motion.duration < ur_trapezoid(0.6, 1.4, 1.05) + ur_trapezoid(0.4, 1.4, 1.05) - 0.2


def test_mixed_movej_movel_blend_runs_through() -> None:
    q1 = HOME + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    p1 = np.array(fk_tcp(UR3E, q1))
    moves = [
        MoveSpec(kind="movej", target=tuple(q1), is_pose=False, a=1.4, v=1.05, r=0.02),
        MoveSpec(
            kind="movel", target=tuple(p1 + [0, 0, 0.08, 0, 0, 0]), is_pose=True, a=1.2, v=0.25
        ),
    ]
    samples = run(plan_sequence(UR3E, HOME, moves))
    lead = [float(np.max(np.abs(s[1]))) for s in samples]
    mid = len(lead) // 3, 2 * len(lead) // 3
    assert min(lead[mid[0] : mid[1]]) > 0.0
    assert fk_flange(UR3E, samples[-1][0])[:3, 3] == pytest.approx(p1[:3] + [0, 0, 0.08], abs=1e-9)


def test_overlapping_blend_skips_its_waypoint_with_urs_warning() -> None:
    # Legs of 0.10 m with r = 0.06 at every corner: the second corner's blend overlaps the first.
    moves, corners = square(0.06)
    motion = plan_sequence(UR3E, HOME, moves)
    assert motion.warnings == ["Overlapping Blends in a MoveL, a Waypoint was skipped"]
    assert motion.warning_codes == [(171, 11)]
    points = tcp_points(run(motion))
    # the skipped waypoint (second corner) is not approached: the path cuts across
    assert float(np.min(np.linalg.norm(points - corners[1], axis=1))) > 0.02
    assert points[-1] == pytest.approx(corners[2], abs=1e-9)


def test_blend_larger_than_the_next_leg_is_skipped_for_movej_and_movep() -> None:
    q1 = HOME + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    q2 = q1 + np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    moves = [
        MoveSpec(kind="movej", target=tuple(q1), is_pose=False, a=1.4, v=1.05, r=0.5),
        MoveSpec(kind="movej", target=tuple(q2), is_pose=False, a=1.4, v=1.05),
    ]
    assert plan_sequence(UR3E, HOME, moves).warnings == [BLEND_SKIPPED["movej"][2]]
    pm, _ = square(0.2, "movep")
    assert (
        plan_sequence(UR3E, HOME, pm).warnings[0] == "A MoveP-Waypoint were skipped due to a blend."
    )


def test_stop_during_a_blended_sequence_comes_to_rest() -> None:
    moves, _ = square(0.03)
    motion = plan_sequence(UR3E, HOME, moves)
    for _ in range(300):
        motion.step(DT)
    motion.stop(1.0)
    samples = run(motion)
    assert len(samples) * DT < 0.4
    assert np.max(np.abs(samples[-1][1])) == 0.0


def test_speed_scale_stretches_a_sequence() -> None:
    moves, _ = square(0.03)
    full = len(run(plan_sequence(UR3E, HOME, moves)))
    slow = plan_sequence(UR3E, HOME, moves)
    slow.speed_scale = 0.5
    assert len(run(slow)) == pytest.approx(2 * full, abs=2)


def test_unreachable_move_in_a_sequence_is_refused_before_moving() -> None:
    moves, _ = square(0.03)
    moves.append(
        MoveSpec(
            kind="movel", target=tuple(START + [0.8, 0, 0, 0, 0, 0]), is_pose=True, a=1.2, v=0.25
        )
    )
    with pytest.raises(MotionError, match="not reachable"):
        plan_sequence(UR3E, HOME, moves)


def test_invalid_specs_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown move kind"):
        MoveSpec(kind="movex", target=(0.0,) * 6, is_pose=False, a=1.0, v=1.0)
    with pytest.raises(ValueError, match="blend radius"):
        MoveSpec(kind="movel", target=(0.0,) * 6, is_pose=True, a=1.0, v=1.0, r=-0.1)
    with pytest.raises(ValueError):
        plan_sequence(UR3E, HOME, [])


def test_a_blends_overlap_uses_the_ramps_of_each_moves_own_joint_and_tool_speeds() -> None:
    # the overlap of a blend lasts at most segment k's deceleration and segment k+1's
    # acceleration; those ramps are read from the speed profile. Against the moves' own
    # speeds sampled the long way (largest joint speed of a movej, TCP linear plus angular
    # speed of a movel/movep) they are the same numbers, bit for bit
    from rtde_emu.physics.blend import _PEAK_FRACTION, _SPEED_SAMPLES, _plan_piece, _ramps
    from rtde_emu.physics.robots import robot_model
    from rtde_emu.physics.trajectory.planned import LinearMotion

    def sampled(motion: Motion) -> tuple[float, float]:
        d = motion.duration
        ts = np.linspace(0.0, d, _SPEED_SAMPLES + 1)
        if isinstance(motion, LinearMotion):
            tw = [motion.tcp_twist_at(float(t)) for t in ts]
            speeds = np.array([np.linalg.norm(w[:3]) + np.linalg.norm(w[3:]) for w in tw])
        else:
            speeds = np.array([np.max(np.abs(motion.sample(float(t))[1])) for t in ts])
        hit = np.nonzero(speeds >= _PEAK_FRACTION * np.max(speeds))[0]
        return float(ts[hit[0]]), float(d - ts[hit[-1]])

    rng = np.random.default_rng(3)
    tcp = (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
    checked = 0
    for key in ("ur3e", "ur10", "ur20"):
        model = robot_model(key)
        q0 = np.array([0.1, -1.4, 1.5, -1.6, -1.57, 0.2])
        p0 = np.array(fk_tcp(model, q0, tcp))
        for i in range(9):
            kind = ("movej", "movel", "movep")[i % 3]
            t = 2.5 if i in (3, 4) else 0.0  # a move given a duration: a slower trapezoid
            a, v = float(rng.uniform(0.3, 2.0)), float(rng.uniform(0.05, 0.5))
            if kind == "movej":
                target, is_pose = tuple(q0 + rng.uniform(-0.5, 0.5, 6)), False
            else:
                target = tuple(p0 + np.r_[rng.uniform(-0.08, 0.08, 3), rng.uniform(-0.2, 0.2, 3)])
                is_pose = True
            spec = MoveSpec(
                kind=kind,
                target=target,
                is_pose=is_pose,
                a=a,
                v=v,
                t=t if kind != "movep" else 0.0,
                r=0.01,
            )
            try:
                piece = _plan_piece(model, q0, spec, tcp)
            except MotionError:
                continue  # out of reach from q0: nothing to compare
            assert _ramps(piece) == sampled(piece.motion), (key, spec)
            checked += 1
    assert checked >= 20


# --- a tool-space blend between its knots (physics/blend.py, "Knots in time") ---------------

KNOT_HOME = np.array([0.3, -1.4, 1.6, -1.8, -1.57, 0.2])
KNOT_TCP = (0.01, 0.02, 0.15, 0.0, 0.0, 0.3)


def _corners(arm: str, kind: str) -> list[MoveSpec]:
    """Two blended moves turning a corner (r = 2 cm, turning the tool too), then a stop."""
    model = MODELS[arm]
    start = kin.pose_to_matrix(kin.fk_tcp(model, KNOT_HOME, KNOT_TCP))
    out = []
    for dp, dw in (((0.06, 0.0, 0.02), 0.1), ((0.06, 0.06, 0.02), 0.2), ((0.0, 0.06, 0.0), 0.0)):
        goal = start.copy()
        goal[:3, 3] += dp
        goal[:3, :3] = kin.rotvec_to_matrix((dw, 0.0, 0.0)) @ goal[:3, :3]
        out.append(
            MoveSpec(
                kind=kind,
                target=tuple(kin.matrix_to_pose(goal)),
                is_pose=True,
                a=1.2,
                v=0.25,
                r=0.02 if len(out) < 2 else 0.0,
            )  # fmt: skip
        )
    return out


@pytest.mark.parametrize("arm", ["ur3e", "ur10", "ur20"])
@pytest.mark.parametrize("kind", ["movel", "movep"])
def test_a_tool_space_blend_takes_its_setpoints_from_knots_within_the_exact_ik(
    arm: str, kind: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    model, moves = MODELS[arm], _corners(arm, kind)
    with monkeypatch.context() as m:
        m.setattr(blend, "ZONE_KNOTS", False)
        m.setattr(planned, "KNOTS", False)
        reference = plan_sequence(model, KNOT_HOME, moves, tcp=KNOT_TCP)
        solved = count_calls(m, blend, "ik_nearest")
        exact = run(reference)  # every tick: the exact IK (of the summed pose in a zone)
    assert solved[0] > 100  # two zones of about 60 ticks each
    seq = plan_sequence(model, KNOT_HOME, moves, tcp=KNOT_TCP)  # the zones' knots made here
    starts, segments = seq.segment_start_times, seq.segments
    ends = [t0 + m.duration for t0, m in zip(starts, segments, strict=True)]
    solved = count_calls(monkeypatch, blend, "ik_nearest")
    # the blend's own IK solves (a zone's exact solve, the making of its knots) and the
    # segments' own
    own = count_calls(monkeypatch, planned, "ik_nearest")
    got, after_zone = [], []
    while not seq.done:
        before = own[0]
        got.append(seq.step(DT))
        if any(e + DT < seq.elapsed <= e + 2 * DT for e in ends[:-1]):  # past the zone's tail
            after_zone.append(own[0] - before)
    assert solved[0] == 0  # no tick of a zone solved an IK
    # the segment after a zone goes on along the spans its plan made (no exact solve)
    assert after_zone == [0, 0]
    assert len(got) == len(exact)
    dq = max(float(np.max(np.abs(a[0] - b[0]))) for a, b in zip(got, exact, strict=True))
    dqd = max(float(np.max(np.abs(a[1] - b[1]))) for a, b in zip(got, exact, strict=True))
    assert dq < 2e-8  # rad: a few nanometres at the tool
    assert dqd < 1e-5  # rad/s
    assert np.array_equal(got[-1][0], exact[-1][0])  # the same goal


@pytest.mark.parametrize("late", [0.0, 0.02], ids=["on time", "late"])
def test_an_appended_segment_takes_the_knots_made_once_it_is_attached(
    late: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # as the controller appends a blended move: attached on time (its blend starts where
    # planned) or late (10 ticks into the zone: the blend starts then, on another path); the
    # ticks solve the zone until its knots are there, then take them, for the actual start
    moves = _corners("ur3e", "movel")

    def appended() -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], list[int]]:
        seq = plan_sequence(UR3E, KNOT_HOME, moves[:1], tcp=KNOT_TCP)
        seq.last_r = moves[0].r
        planned = seq.plan_next(moves[1])
        out = []
        while seq.elapsed < seq.blend_entry_time(0, moves[0].r) - 0.02 + late:
            out.append(seq.step(DT))
        index = seq.attach(planned)
        solved = count_calls(monkeypatch, blend, "ik_nearest")
        t0 = seq.segment_start_times[index]  # where its blend starts
        while seq.elapsed < t0 + 5 * DT - 1e-9:  # 5 ticks into it: its knots being made
            out.append(seq.step(DT))
        before = solved[0]
        make = seq.zone_plan(index)
        zone = make() if make is not None else None
        after = solved[0]
        seq.add_zone(index, zone)
        out += run(seq)
        return out, [before, after - before, solved[0] - after]

    with monkeypatch.context() as m:
        m.setattr(blend, "ZONE_KNOTS", False)
        exact, _ = appended()
    got, (before, making, after) = appended()
    assert 5 <= before <= 6  # the zone's ticks before the knots: the exact solve
    assert making > 20  # the knots of the zone's ~90 ticks
    assert after == 0  # then none
    assert len(got) == len(exact)
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(got[:5], exact[:5], strict=True))
    dq = max(float(np.max(np.abs(a[0] - b[0]))) for a, b in zip(got, exact, strict=True))
    assert dq < 2e-8
