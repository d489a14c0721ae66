"""Moves planned off the tick (controller/planning.py): the arm holds until the plan is ready,
then moves exactly as a move planned in the call; a failed plan is answered as the call would
answer it; a plan overtaken by a stop is dropped."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

import numpy as np
import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.mujoco_plant import MujocoPlant
from rtde_emu.state import MessageKind, RuntimeState

MOVEL = (
    "def m():\n  p0 = get_actual_tcp_pose()\n"
    '  movel(pose_trans(p0, p[0.05, 0, 0.03, 0, 0, 0]), a=1.2, v=0.25)\n  textmsg("there")\nend\n'
)
MOVEC = (
    "def m():\n  p0 = get_actual_tcp_pose()\n"
    "  movec(pose_trans(p0, p[0.03, 0.03, 0, 0, 0, 0]), pose_trans(p0, p[0.06, 0, 0, 0, 0, 0]),"
    " a=1.2, v=0.25)\nend\n"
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


def _first_moving(setpoints: list[tuple[float, ...]], rest: tuple[float, ...]) -> int:
    return next(i for i, q in enumerate(setpoints) if q != rest)


def test_the_arm_holds_while_the_plan_is_made_then_moves_as_if_planned_in_the_call() -> None:
    direct = _controller()
    rest = direct.snapshot().target_q
    direct.load_script(MOVEL)
    reference = _setpoints(direct, 600)

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(MOVEL)
    held = _setpoints(c, 10)  # ten ticks of planning
    assert planner.jobs, "the movel was planned in the call"
    assert all(q == held[0] for q in held) and c.snapshot().target_qd == (0.0,) * 6
    planner.run()
    moving = _setpoints(c, 600)
    # the same setpoints, one after the other, from the tick the plan was taken
    a, b = _first_moving(reference, rest), _first_moving(held + moving, rest)
    assert b > a
    n = 400
    assert np.array_equal(np.array(reference[a : a + n]), np.array((held + moving)[b : b + n]))
    assert "there" in [m.text for m in c.drain_messages(0)]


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


def test_a_movec_the_arm_cannot_make_is_a_runtime_error_at_the_movec() -> None:
    unreachable = MOVEC.replace("p[0.06, 0, 0, 0, 0, 0]", "p[0, 0, 3.0, 0, 0, 0]")

    def errors(c: Controller) -> list[tuple[str, int, int]]:
        return [
            (m.text, m.line, m.column)
            for m in c.drain_messages(0)
            if m.kind is MessageKind.RUNTIME_EXCEPTION
        ]

    direct = _controller()
    direct.load_script(unreachable)
    direct.run_for(0.1)
    expected = errors(direct)
    assert expected and expected[0][1:] == (3, 3)

    planner = HeldPlanner()
    c = _controller(planner)
    c.load_script(unreachable)
    c.run_for(0.1)
    assert not errors(c)
    planner.run()
    c.run_for(0.1)
    assert errors(c) == expected
    assert not c.snapshot().is_protective_stopped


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
