"""RTDE input watchdogs (URScript ``rtde_set_watchdog``).

A watchdog watches one RTDE input field: when no client has updated it for longer than one
period of its minimum frequency, its action runs. "stop" stops the program with a runtime
exception, "pause" pauses it like the dashboard's pause (play resumes it; the watchdog then
waits for fresh input), "ignore" does nothing. Watchdogs end with the program, as on the
robot. Cost: nothing while none is set; one comparison per watchdog and tick while some are.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from rtde_emu.controller.parts import RobotCore
from rtde_emu.protocol.rtde_fields import INPUT_FIELDS
from rtde_emu.script import RobotApiError
from rtde_emu.state import MessageKind

WATCHDOG_ACTIONS = ("ignore", "pause", "stop")


@dataclass(slots=True)
class _Watchdog:
    period_s: float
    action: str
    last_update: float


class RtdeWatchdogs:
    """The watchdogs of the running program, and when each input field was last updated."""

    def __init__(self, core: RobotCore) -> None:
        self._c = core
        self._watchdogs: dict[str, _Watchdog] = {}
        self._updated: dict[str, float] = {}

    def reset(self) -> None:
        self._watchdogs.clear()
        self._updated.clear()

    def note_inputs(self, names: Iterable[str]) -> None:
        """RTDE input fields updated in this cycle."""
        now = self._c.time_s
        for n in names:
            self._updated[n] = now

    def set(self, field: str, min_frequency: float, action: str) -> None:
        action = action.strip().lower()  # the controller takes "PAUSE" as "pause"
        if action not in WATCHDOG_ACTIONS:
            raise RobotApiError(f"rtde_set_watchdog: unknown action {action!r}")
        if field not in INPUT_FIELDS:
            raise RobotApiError(f"rtde_set_watchdog: {field} is not an RTDE input field")
        if min_frequency <= 0:
            self._watchdogs.pop(field, None)
            return
        self._watchdogs[field] = _Watchdog(1.0 / min_frequency, action, self._c.time_s)

    def tick(self) -> None:
        """Before the program step: run the action of a watchdog that has expired."""
        if not self._watchdogs:
            return
        c = self._c
        if c.slot.interp is None:
            self._watchdogs.clear()
            return
        now = c.time_s
        for name, wd in list(self._watchdogs.items()):
            last = max(wd.last_update, self._updated.get(name, -math.inf))
            if now - last <= wd.period_s + 1e-9:
                continue
            if wd.action == "ignore":
                wd.last_update = now
                continue
            text = (
                f"RTDE input watchdog: {name} was not updated for {now - last:.3f} s "
                f"(minimum frequency {1.0 / wd.period_s:g} Hz)"
            )
            if wd.action == "pause":
                # the program pauses (play resumes it); the watchdog waits for fresh input
                wd.last_update = now
                c.publish(MessageKind.TEXT, text, level=2)
                c.pause_now()
                return
            self._watchdogs.clear()
            c.publish(MessageKind.RUNTIME_EXCEPTION, text, level=3)
            c.end_program("watchdog")
            return
