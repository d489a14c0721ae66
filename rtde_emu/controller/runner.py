"""The real-time loop: ticks the controller on absolute 2 ms deadlines in its own thread.

Theory of operation
-------------------
This is the only code that maps robot time to wall time. Tick ``n`` is due at
``start + n * period``; after each tick the loop sleeps until the next deadline, so lateness
never accumulates (no drift). If the process falls behind (a stall longer than
``MAX_CATCH_UP_S``), the loop counts an overrun and re-bases its deadlines instead of
replaying a burst of ticks, the way a real controller skips cycles it could not serve.

After each tick the new snapshot goes to ``on_tick`` (in the tick thread): the streams
(RTDE, realtime) encode and send it there and then, everything else is handed to the asyncio
loop (server/base.py). Nothing the servers do can delay a tick except the GIL, whose switch
interval the app lowers.

*Punctuality.* The tick thread asks the OS to run it first (:func:`tune_tick_thread`): the
lowest real-time priority (``SCHED_FIFO`` 1) where the process may have it, else a higher
nice value than the rest of the process, else nothing; and a 1 us timer slack, so its sleep
ends at the deadline rather than up to 50 us later. A real-time tick thread takes a core for
the few hundred microseconds a tick costs and then sleeps; the camera worker and the servers
stay at normal or lower priority. Where the OS refuses, the robot runs as before (the figure
in ``RunnerStats.priority`` says what was granted).
"""

from __future__ import annotations

import ctypes
import logging
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass

from rtde_emu.controller.cell import Cell
from rtde_emu.controller.clock import Clock, MonotonicClock
from rtde_emu.controller.controller import Controller
from rtde_emu.controller.planning import TICK_GATE
from rtde_emu.state import RobotState

log = logging.getLogger(__name__)

MAX_CATCH_UP_S = 0.05


@dataclass(slots=True)
class RunnerStats:
    ticks: int = 0
    overruns: int = 0  # times the loop re-based after falling behind
    late_ticks: int = 0  # ticks that started more than one period late
    max_late_s: float = 0.0
    busy_s: float = 0.0  # time spent inside tick() and on_tick
    priority: str = "default"  # what tune_tick_thread obtained


class Runner:
    """Runs ``controller.tick()`` at ``1/period_s`` Hz in a daemon thread."""

    def __init__(
        self,
        controller: Controller | None = None,
        *,
        period_s: float = 0.002,
        clock: Clock | None = None,
        on_tick: Callable[[RobotState], None] | None = None,
        realtime_priority: bool = False,
        cell: Cell | None = None,
    ) -> None:
        if (controller is None) == (cell is None):
            raise ValueError("a runner drives one controller or one cell")
        self.controller = controller
        self.cell = cell
        self.period_s = period_s
        self.clock = clock or MonotonicClock()
        self.on_tick = on_tick
        self.realtime_priority = realtime_priority
        self.stats = RunnerStats()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="rtde-emu-tick", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 1.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        clock, period, stats = self.clock, self.period_s, self.stats
        if self.realtime_priority:
            stats.priority = tune_tick_thread()
        base = clock.now()
        n = 0
        try:
            while not self._stop.is_set():
                start = clock.now()
                late = start - (base + n * period)
                if late > MAX_CATCH_UP_S:
                    stats.overruns += 1
                    base = start - n * period
                    late = 0.0
                if late > period:
                    stats.late_ticks += 1
                stats.max_late_s = max(stats.max_late_s, late)
                with TICK_GATE:  # planning waits meanwhile (controller/planning.py)
                    if self.cell is not None:
                        self.cell.tick()  # every arm of the world, one physics step (cell.py)
                    else:
                        c = self.controller
                        assert c is not None
                        snap = c.tick(settle=False)
                        if self.on_tick is not None:
                            self.on_tick(snap)  # the streams first ...
                        c.settle()  # ... then wake whoever waits for a command
                stats.ticks += 1
                n += 1
                stats.busy_s += clock.now() - start
                clock.sleep_until(base + n * period)
        except BaseException as exc:  # noqa: BLE001 - reported by the app, never silent
            self.error = exc
            log.exception("control loop stopped")


_PR_SET_TIMERSLACK = 29  # linux/prctl.h
_NICE_BOOST = -5


def tune_tick_thread() -> str:
    """Ask the OS to run the calling thread punctually (see the module docstring).

    Returns what was granted: ``"SCHED_FIFO 1"``, ``"nice -5"`` or ``"default"``; the timer
    slack is set to 1 us where prctl exists. Never raises.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_TIMERSLACK, 1000, 0, 0, 0)  # nanoseconds
    except (OSError, AttributeError):
        pass
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))  # 0: the calling thread
        return "SCHED_FIFO 1"
    except (AttributeError, OSError):
        pass
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + _NICE_BOOST)
        return f"nice {_NICE_BOOST}"
    except (AttributeError, OSError):
        return "default"
