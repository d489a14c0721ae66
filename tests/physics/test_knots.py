"""A linear move between its knots (physics/trajectory/planned.py): every tick's setpoint is
the exact IK of the path to within the stated tolerance, in the acceleration ramp and at
cruise speed, for every arm, and the exact IK runs only at the knots."""

from __future__ import annotations

import numpy as np
import pytest

from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.robots import MODELS
from rtde_emu.physics.trajectory import plan_movel, planned
from tests.support.counting import count_calls

ARMS = ["ur3e", "ur5e", "ur10", "ur16e", "ur20"]
HOME = np.array([0.3, -1.4, 1.6, -1.8, -1.57, 0.2])
TCP = (0.01, 0.02, 0.15, 0.0, 0.0, 0.3)


def goal_from(arm: str, dp: tuple[float, float, float], dw: float) -> list[float]:
    start = kin.fk_tcp(MODELS[arm], HOME, TCP)
    goal = kin.pose_to_matrix(start)
    goal[:3, 3] += dp
    goal[:3, :3] = kin.rotvec_to_matrix((dw, 0.0, 0.0)) @ goal[:3, :3]
    return list(kin.matrix_to_pose(goal))


def exact(motion: planned.LinearMotion, arm: str, q_near: np.ndarray) -> np.ndarray:
    """The tick-by-tick solve's setpoint at the motion's clock: the IK nearest the last one."""
    s = motion.segment.at(motion.elapsed)[0]
    q = kin.ik_nearest(MODELS[arm], motion.pose_matrix(s), q_near, TCP)
    assert q is not None
    return q


def count_ik_solves(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count the motions' own IK solves (``planned.ik_nearest``) from now on, in the list's
    one item (``exact`` above solves through the kinematics module: not counted)."""
    return count_calls(monkeypatch, planned, "ik_nearest")


@pytest.mark.parametrize("arm", ARMS)
def test_every_tick_follows_the_exact_ik_in_the_ramp_and_at_cruise(arm: str) -> None:
    model = MODELS[arm]
    motion = plan_movel(model, HOME, goal_from(arm, (0.12, -0.05, 0.06), 0.15), 1.2, 0.25, 0, TCP)
    q_exact = HOME.copy()
    worst = {"ramp": 0.0, "cruise": 0.0}
    worst_qd = {"ramp": 0.0, "cruise": 0.0}
    while not motion.done:
        q, qd, _ = motion.step()
        s, sd, sdd = motion.segment.at(motion.elapsed)
        if motion.done:
            break
        q_exact = exact(motion, arm, q_exact)
        twist = motion.unit_twist(s) * sd
        qd_exact = np.linalg.solve(kin.jacobian(model, q_exact, TCP), twist)
        phase = "ramp" if sdd != 0.0 else "cruise"
        worst[phase] = max(worst[phase], float(np.max(np.abs(q - q_exact))))
        worst_qd[phase] = max(worst_qd[phase], float(np.max(np.abs(qd - qd_exact))))
    for phase in ("ramp", "cruise"):
        # the stated tolerance, with room for where the curve's error peaks off its middle
        assert worst[phase] < 2 * planned.SPAN_Q_TOLERANCE, (phase, worst)
        assert worst_qd[phase] < 1e-5, (phase, worst_qd)  # rad/s
    assert worst["ramp"] > 0.0 or worst["cruise"] > 0.0, "no tick came from the knots"


@pytest.mark.parametrize("arm", ["ur3e", "ur20"])
def test_the_exact_ik_runs_at_the_knots_only(arm: str, monkeypatch: pytest.MonkeyPatch) -> None:
    model = MODELS[arm]
    motion = plan_movel(model, HOME, goal_from(arm, (0.12, -0.05, 0.06), 0.15), 1.2, 0.25, 0, TCP)
    solves = count_ik_solves(monkeypatch)
    ticks = 0
    while not motion.done:
        motion.step()
        ticks += 1
    assert ticks > 300
    assert solves[0] < ticks / 3, f"{solves[0]} IK solves in {ticks} ticks"


@pytest.mark.parametrize("arm", ["ur3e", "ur10"])
def test_a_planned_move_runs_on_the_spans_its_plan_made_without_an_ik_of_its_own(
    arm: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the plan (off the tick, with the emulator's planner) made the spans along the path: no
    # tick solves an IK, and every setpoint is on the exact IK within the tolerance
    monkeypatch.setattr(planned, "PRIME_SPANS", 64)  # the whole path
    model = MODELS[arm]
    motion = plan_movel(model, HOME, goal_from(arm, (0.12, -0.05, 0.06), 0.15), 1.2, 0.25, 0, TCP)
    solves = count_ik_solves(monkeypatch)
    q_exact = HOME.copy()
    ticks = 0
    while not motion.done:
        q, _qd, _ = motion.step()
        ticks += 1
        if not motion.done:
            q_exact = exact(motion, arm, q_exact)
            assert np.max(np.abs(q - q_exact)) < 2 * planned.SPAN_Q_TOLERANCE
    assert ticks > 300
    assert solves[0] == 0, f"{solves[0]} IK solves in {ticks} ticks"


def test_the_acceleration_ramp_of_a_movel_runs_on_the_spans_of_its_plan(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    model = MODELS["ur3e"]
    motion = plan_movel(model, HOME, goal_from("ur3e", (0.1, 0.0, 0.05), 0.0), 1.2, 0.25, 0, TCP)
    solves = count_ik_solves(monkeypatch)
    for _ in range(100):  # 0.2 s at 1.2 m/s^2: 24 mm, still accelerating
        motion.step()
    assert motion.segment.at(motion.elapsed)[2] > 0.0
    assert solves[0] == 0


def test_a_path_longer_than_the_planned_spans_goes_on_with_spans_made_by_the_ticks(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(planned, "PRIME_SPANS", 2)
    model = MODELS["ur5e"]
    motion = plan_movel(model, HOME, goal_from("ur5e", (0.3, -0.1, 0.1), 0.2), 1.2, 0.25, 0, TCP)
    q_exact = HOME.copy()
    from_spans = 0
    while not motion.done:
        q, _qd, _ = motion.step()
        if motion.done:
            break
        q_exact = exact(motion, "ur5e", q_exact)
        err = float(np.max(np.abs(q - q_exact)))
        assert err < 2 * planned.SPAN_Q_TOLERANCE
        from_spans += err > 0.0
    assert from_spans > 400  # most ticks came from spans, far beyond the two the plan made


def test_a_stop_on_the_way_stays_on_the_path_and_ends_still() -> None:
    model = MODELS["ur5e"]
    motion = plan_movel(model, HOME, goal_from("ur5e", (0.2, 0.0, 0.0), 0.0), 1.2, 0.5, 0, TCP)
    for _ in range(150):
        motion.step()
    motion.stop(2.0)  # stopl: the rest of the profile decelerates along the same line
    q_exact = motion.q
    while not motion.done:
        q, qd, _ = motion.step()
        if not motion.done:
            q_exact = exact(motion, "ur5e", q_exact)
            assert np.max(np.abs(q - q_exact)) < 2 * planned.SPAN_Q_TOLERANCE
    assert np.all(qd == 0.0)


def test_the_speed_slider_keeps_the_ticks_on_the_path() -> None:
    model = MODELS["ur10"]
    motion = plan_movel(model, HOME, goal_from("ur10", (0.0, 0.15, -0.05), 0.1), 1.2, 0.25, 0, TCP)
    q_exact = HOME.copy()
    n = 0
    while not motion.done:
        motion.speed_scale = 0.3 if (n // 40) % 2 else 1.0
        q, _, _ = motion.step()
        n += 1
        if not motion.done:
            q_exact = exact(motion, "ur10", q_exact)
            assert np.max(np.abs(q - q_exact)) < 2 * planned.SPAN_Q_TOLERANCE
