"""Moves planned off the tick (controller/planning.py): the arm holds until the plan is ready,
then moves exactly as a move planned in the call; a failed plan is answered as the call would
answer it; a plan overtaken by a stop is dropped."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

import numpy as np
import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics import blend
from rtde_emu.physics.blend import MoveSpec, plan_sequence
from rtde_emu.physics.mujoco_plant import MujocoPlant
from rtde_emu.state import TICK_S, MessageKind, RuntimeState
from tests.support.controller import messages
from tests.support.counting import count_calls
from tests.support.polling import until

MOVEL = (
    "def m():\n  p0 = get_actual_tcp_pose()\n"
    '  movel(pose_trans(p0, p[0.05, 0, 0.03, 0, 0, 0]), a=1.2, v=0.25)\n  textmsg("there")\nend\n'
)
MOVEC = (
    "def m():\n  p0 = get_actual_tcp_pose()\n"
    "  movec(pose_trans(p0, p[0.03, 0.03, 0, 0, 0, 0]), pose_trans(p0, p[0.06, 0, 0, 0, 0, 0]),"
    " a=1.2, v=0.25)\nend\n"
)


MOVEJ = (
    "def m():\n  q = get_actual_joint_positions()\n  q[0] = q[0] + 0.4\n  q[2] = q[2] - 0.2\n"
    '  movej(q, a=1.4, v=1.05)\n  textmsg("there")\nend\n'
)


class HeldPlanner(Executor):
    """An executor whose jobs run when the test says so (a planner thread that takes its
    time), so that the ticks in between are known."""

    def __init__(self) -> None:
        self.jobs: list[tuple[Future[Any], Callable[[], Any]]] = []

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        fut: Future[Any] = Future()
        self.jobs.append((fut, lambda: fn(*args, **kwargs)))
        return fut

    def run(self) -> None:
        jobs, self.jobs = self.jobs, []
        for fut, job in jobs:
            try:
                fut.set_result(job())
            except Exception as exc:  # noqa: BLE001 - handed over as a real executor would
                fut.set_exception(exc)


def _controller(planner: Executor | None = None) -> Controller:
    c = Controller(MujocoPlant())
    c.planner = planner
    c.run_for(0.1)
    return c


def _setpoints(c: Controller, ticks: int) -> list[tuple[float, ...]]:
    return [c.tick().target_q for _ in range(ticks)]


def errors(c: Controller) -> list[tuple[str, int, int]]:
    """The runtime exceptions published so far: text, line, column."""
    return [
        (m.text, m.line, m.column)
        for m in c.drain_messages(0)
        if m.kind is MessageKind.RUNTIME_EXCEPTION
    ]


def _first_moving(setpoints: list[tuple[float, ...]], rest: tuple[float, ...]) -> int:
    return next(i for i, q in enumerate(setpoints) if q != rest)


@pytest.mark.parametrize("program", [MOVEL, MOVEJ], ids=["movel", "movej from rest"])
def test_the_arm_holds_while_the_plan_is_made_then_moves_as_if_planned_in_the_call(
    program: str,
) -> None:
    direct = _controller()
    rest = direct.snapshot().target_q
    direct.load_script(program)
    reference = _setpoints(direct, 600)

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(program)
    held = _setpoints(c, 10)  # ten ticks of planning
    assert planner.jobs, "the move was planned in the call"
    assert all(q == rest for q in held) and c.snapshot().target_qd == (0.0,) * 6
    planner.run()
    moving = _setpoints(c, 600)
    # the same setpoints, one after the other, from the tick the plan was taken
    a, b = _first_moving(reference, rest), _first_moving(held + moving, rest)
    assert b > a
    n = 400
    assert np.array_equal(np.array(reference[a : a + n]), np.array((held + moving)[b : b + n]))
    assert "there" in [m.text for m in c.drain_messages(0)]


def test_a_movej_that_takes_over_a_moving_arm_is_planned_in_the_call() -> None:
    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(
        "def m():\n  speedj([0.3, 0, 0, 0, 0, 0], a=1.4, t=0.2)\n"
        "  movej(get_actual_joint_positions(), a=1.4, v=1.05)\nend\n"
    )
    c.run_for(0.2)
    speeds = [c.tick().target_qd[0] for _ in range(20)]
    assert not planner.jobs  # no tick held the arm still: it brakes from its speed
    assert all(v > 0.0 for v in speeds[:5])


def test_a_movel_the_arm_cannot_make_is_a_protective_stop_once_planned() -> None:
    unreachable = MOVEL.replace("p[0.05, 0, 0.03, 0, 0, 0]", "p[0, 0, 2.0, 0, 0, 0]")
    direct = _controller()
    direct.load_script(unreachable)
    direct.run_for(0.1)
    expected = [m.text for m in direct.drain_messages(0) if m.kind is MessageKind.SAFETY]
    assert expected

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(unreachable)
    c.run_for(0.1)
    assert not c.snapshot().is_protective_stopped  # still planning
    planner.run()
    c.run_for(0.1)
    assert c.snapshot().is_protective_stopped
    assert [m.text for m in c.drain_messages(0) if m.kind is MessageKind.SAFETY] == expected
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


@pytest.mark.parametrize(
    ("program", "where"),
    [
        (MOVEC.replace("p[0.06, 0, 0, 0, 0, 0]", "p[0, 0, 3.0, 0, 0, 0]"), (3, 3)),  # unreachable
        (MOVEJ.replace("q[2] = q[2] - 0.2", "q[2] = 7.0"), (5, 3)),  # past the elbow's limit
    ],
    ids=["movec", "movej"],
)
def test_a_move_the_arm_cannot_make_is_the_same_runtime_error_once_planned(
    program: str, where: tuple[int, int]
) -> None:
    direct = _controller()
    direct.load_script(program)
    direct.run_for(0.1)
    expected = errors(direct)
    assert expected and expected[0][1:] == where

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(program)
    c.run_for(0.1)
    assert not errors(c) and planner.jobs
    planner.run()
    c.run_for(0.1)
    assert errors(c) == expected
    assert not c.snapshot().is_protective_stopped
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


@pytest.mark.parametrize("how", ["stop_program", "protective_stop"])
def test_a_plan_overtaken_by_a_stop_is_dropped(how: str) -> None:
    planner = HeldPlanner()
    c = _controller(planner)
    q0 = c.snapshot().target_q
    c.load_script(MOVEL)
    c.run_for(0.02)
    if how == "stop_program":
        c.stop_program()
    else:
        c.protective_stop("test")
    c.run_for(0.02)
    planner.run()
    c.run_for(0.5)
    assert c.snapshot().target_q == q0
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


BLENDED = (
    "def b():\n  p0 = get_actual_tcp_pose()\n"
    "  movel(pose_trans(p0, p[0.05, 0, 0, 0, 0, 0]), a=1.2, v=0.25, r=0.02)\n"
    '  textmsg("corner 1")\n'
    "  movel(pose_trans(p0, p[0.05, 0.05, 0, 0, 0, 0]), a=1.2, v=0.25, r=0.02)\n"
    '  textmsg("corner 2")\n'
    "  movel(p0, a=1.2, v=0.25)\n"
    '  textmsg("back")\nend\n'
)


def _run_planning_after(c: Controller, planner: HeldPlanner, ticks: int, total: int) -> list:
    """Tick ``total`` times; a plan asked for is made ``ticks`` ticks later. Returns the
    snapshots."""
    asked: dict[int, int] = {}
    out = []
    for n in range(total):
        if planner.jobs and id(planner.jobs[-1][0]) not in asked:
            asked[id(planner.jobs[-1][0])] = n
        if planner.jobs and n - min(asked[id(f)] for f, _ in planner.jobs) >= ticks:
            planner.run()
        out.append(c.tick())
    return out


def _corners(
    c: Controller, offsets: list[tuple[float, float]], radii: list[float], *, say: bool = False
) -> tuple[str, list[MoveSpec]]:
    """A program of movels from ``c``'s TCP at rest through the corners ``offsets`` (x, y in
    metres from it) blended with ``radii`` (with ``say``, a textmsg after each move), and the
    same moves as :class:`MoveSpec` for ``plan_sequence``."""
    x, y, z, rx, ry, rz = c.snapshot().target_TCP_pose
    text, specs = "def b():\n", []
    for (dx, dy), r in zip(offsets, radii, strict=True):
        px, py = x + dx, y + dy
        text += f"  movel(p[{px!r}, {py!r}, {z!r}, {rx!r}, {ry!r}, {rz!r}], a=1.2, v=0.25, r={r})\n"
        if say:
            text += f'  textmsg("at {px:.3f} {py:.3f}")\n'
        target = (px, py, z, rx, ry, rz)
        specs.append(MoveSpec(kind="movel", target=target, is_pose=True, a=1.2, v=0.25, t=0.0, r=r))
    return text + "end\n", specs


def _planned_at_once(
    c: Controller, rest: tuple[float, ...], specs: list[MoveSpec], n: int
) -> np.ndarray:
    """The first ``n`` setpoints of the whole sequence planned at once from ``rest``."""
    whole = plan_sequence(c.model, rest, specs, tcp=c.arm.tcp)
    return np.array([tuple(whole.step(TICK_S)[0].tolist()) for _ in range(n)])


def test_blended_moves_are_planned_off_the_tick_and_the_arm_goes_on_meanwhile() -> None:
    # each blended move is planned off the tick (the first as a lone move: the arm holds;
    # the next ones while the arm goes on along the sequence, asked for a little before the
    # blend); with plans that take two ticks the setpoints are those of the whole sequence
    # planned at once (plan_sequence: every blend where its zone begins), from the tick the
    # arm starts, and the program says the same as with the planning in the call
    c0 = _controller()
    rest = c0.snapshot().target_q
    text, specs = _corners(c0, [(0.05, 0.0), (0.05, 0.05), (0.0, 0.0)], [0.02, 0.02, 0.0], say=True)
    c0.load_script(text)
    c0.run_for(2.4)
    said = messages(c0)
    assert len(said) == 3

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(text)
    got = [s.target_q for s in _run_planning_after(c, planner, 2, 1200)]
    assert messages(c) == said
    assert c.snapshot().runtime_state is RuntimeState.STOPPED

    b = _first_moving(got, rest)
    assert b > 0  # the first move waited for its plan
    n = min(1100, 1200 - b) - 1
    assert np.array_equal(np.array(got[b : b + n]), _planned_at_once(c, rest, specs, n))


def test_on_a_machine_where_plans_take_long_the_blends_still_begin_where_planned() -> None:
    # every plan takes 15 ticks (30 ms, longer than the 20 ms a blended move returns before
    # its blend on an idle machine): the handles return earlier by twice what the plans took,
    # so each next segment is ready when its blend begins and the setpoints are still those of
    # the whole sequence planned at once; with the fixed lead the second blend began late
    planner = HeldPlanner()
    c = _controller(planner)
    rest = c.snapshot().target_q
    text, specs = _corners(
        c, [(0.05, 0.0), (0.05, 0.05), (0.0, 0.05), (0.0, 0.0)], [0.02, 0.02, 0.02, 0.0]
    )
    c.load_script(text)
    got = [s.target_q for s in _run_planning_after(c, planner, 15, 1500)]
    assert c.snapshot().runtime_state is RuntimeState.STOPPED

    b = _first_moving(got, rest)
    n = 1500 - b - 1
    assert np.array_equal(np.array(got[b : b + n]), _planned_at_once(c, rest, specs, n))


def test_a_blended_segment_planned_after_the_arm_arrived_starts_from_rest_at_its_waypoint() -> None:
    # the next segment's plan comes only after the arm reached the waypoint: the sequence
    # waits there at rest (not done, the program waits at the call), then goes on
    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(BLENDED)
    c.run_for(0.02)
    planner.run()  # the first move
    for _ in range(600):  # far longer than the first segment
        c.tick()
        if planner.jobs:
            break
    assert planner.jobs, "the second move was planned in the call"
    c.run_for(0.8)  # the arm reaches corner 1 and stays there
    still = c.snapshot()
    assert still.runtime_state is RuntimeState.PLAYING and max(map(abs, still.target_qd)) == 0.0
    assert c.tick().target_q == still.target_q
    for _ in range(4):  # the rest: planned promptly
        planner.run()
        c.run_for(0.8)
    assert messages(c) == ["corner 1", "corner 2", "back"]
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


def test_a_blended_move_the_arm_cannot_make_is_the_same_runtime_error_once_planned() -> None:
    unreachable = BLENDED.replace("p[0.05, 0.05, 0, 0, 0, 0]", "p[0.05, 0.05, 2.5, 0, 0, 0]")

    direct = _controller()
    direct.load_script(unreachable)
    direct.run_for(2.0)
    expected = errors(direct)
    assert expected and expected[0][1] == 5

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(unreachable)
    _run_planning_after(c, planner, 3, 1000)
    assert errors(c) == expected
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


def test_a_plan_gives_way_to_a_tick_in_progress_unless_that_tick_waits_for_it() -> None:
    # on the planner's thread a plan stops at its checkpoints while a tick runs (the tick
    # then has the interpreter to itself) and goes on after; a tick that waits for a plan
    # (a second thread's blended move) lets it through instead of waiting for itself
    from rtde_emu.controller.planning import TICK_GATE, PlanRefusal, submit_plan
    from rtde_emu.physics import pacing
    from rtde_emu.server.worker import DaemonWorker

    steps: list[int] = []
    started = threading.Event()

    def plan() -> str:
        started.set()
        for i in range(3):
            pacing.checkpoint()
            steps.append(i)
        return "planned"

    worker = DaemonWorker("test-planner")
    try:
        with TICK_GATE:  # a tick in progress
            planned = submit_plan(worker, plan, PlanRefusal.RUNTIME_ERROR)
            assert planned is not None and started.wait(10)
            time.sleep(0.05)
            assert steps == []  # held at its first checkpoint
        assert until(lambda: steps == [0, 1, 2], 10)
        assert planned.poll() and planned.planned == "planned"
        steps.clear()
        started.clear()
        with TICK_GATE:
            planned = submit_plan(worker, plan, PlanRefusal.RUNTIME_ERROR)
            assert planned is not None and started.wait(10)
            planned.wait()  # the tick waits for it: no deadlock, the plan ran through
            assert steps == [0, 1, 2] and planned.poll()
        pacing.checkpoint()  # on a thread that plans nothing: nothing to wait for
    finally:
        worker.shutdown(wait=True)


def test_a_blends_knots_are_made_off_the_tick_once_its_segment_is_attached(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the knots of a tool-space blend zone (physics/blend.py) are the planner's work, asked
    # for by the tick that attaches the segment; the zone's ticks solve it exactly until the
    # knots are there, then not at all, and the program runs as ever
    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(BLENDED)
    solves = count_calls(monkeypatch, blend, "ik_nearest")

    def ticks(n: int, *, plans: bool) -> int:
        """``n`` ticks, the plans asked for run at once when ``plans``; the ticks' own IK
        solves of the blend (not the plans')."""
        in_ticks = 0
        for _ in range(n):
            if plans:
                planner.run()
            before = solves[0]
            c.tick()
            in_ticks += solves[0] - before
        return in_ticks

    while not c.arm.pending_zones:  # the second move attached: its zone's knots asked for
        assert ticks(1, plans=True) == 0
    assert ticks(40, plans=False) > 15  # into its zone: solved tick by tick meanwhile
    planner.run()  # the knots come
    assert ticks(20, plans=False) == 0  # the rest of the zone takes them
    assert not c.arm.pending_zones
    for _ in range(1000):
        ticks(1, plans=True)
        if c.snapshot().runtime_state is RuntimeState.STOPPED:
            break
    assert [m.text for m in c.drain_messages(0) if m.kind is MessageKind.TEXT] == [
        "corner 1", "corner 2", "back",
    ]  # fmt: skip
