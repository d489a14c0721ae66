"""In-process controller tests: load a program, tick it, read what the robot said.

Robot time only: these tick the controller by hand and never sleep or read a clock.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.state import MessageKind, RobotState, RuntimeState


def kinematic(**kw: Any) -> Controller:
    """A controller on the kinematic plant (no contact, fast); ``kw`` goes to Controller."""
    return Controller(KinematicPlant(), **kw)


def do(c: Controller, fut: Future[Any]) -> object:
    """Run the tick that carries out a submitted request; its result."""
    c.tick()
    return fut.result(timeout=0)


def start(c: Controller, text: str) -> Controller:
    """Load ``text`` and run the program's first tick (what it does before its first wait);
    the program must compile."""
    loaded = c.load_script(text)
    c.tick()
    assert loaded.result(timeout=0) is None
    return c


def run_until(
    c: Controller,
    cond: Callable[[RobotState], bool],
    timeout_s: float = 30.0,
    what: str = "condition",
) -> float:
    """Tick until ``cond(snapshot)`` holds; the robot time it took. Fails after ``timeout_s``
    seconds of robot time."""
    t0 = c.time_s
    while not cond(c.snapshot()):
        c.tick()
        assert c.time_s - t0 < timeout_s, f"{what} not reached in {timeout_s:g} s of robot time"
    return c.time_s - t0


def program_time(c: Controller, text: str, limit_s: float = 20.0) -> float:
    """Robot time from the tick the program starts to the tick it is STOPPED (a program that
    stops on its first tick, refused, takes 0)."""
    start(c, text)
    return run_until(
        c, lambda s: s.runtime_state is RuntimeState.STOPPED, limit_s, "the program's end"
    )


def run_to_end(c: Controller, text: str, ticks: int = 3000) -> list[str]:
    """Start ``text``, tick until it stops (at most ``ticks``) and once more; its runtime
    exceptions."""
    start(c, text)
    for _ in range(ticks):
        if c.snapshot().runtime_state is RuntimeState.STOPPED:
            break
        c.tick()
    c.tick()
    return errors(c)


def messages(c: Controller, kind: MessageKind = MessageKind.TEXT, seq: int = 0) -> list[str]:
    """The texts of the robot messages of ``kind`` after message ``seq``."""
    return [m.text for m in c.drain_messages(seq) if m.kind is kind]


def errors(c: Controller, seq: int = 0) -> list[str]:
    """The runtime exceptions' texts (a program's errors) after message ``seq``."""
    return messages(c, MessageKind.RUNTIME_EXCEPTION, seq)
