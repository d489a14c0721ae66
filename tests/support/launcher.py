"""Starting robots: the pytest plugin's launcher (:mod:`rtde_emu.testing`), for tests and
benchmarks alike.

* :func:`launch` (``host, *args``): ``python -m rtde_emu --host HOST ARGS``, returned once its
  dashboard greets; raises :class:`RobotDidNotStart` with the emulator's output otherwise.
* :func:`spawn` and :func:`wait_serving`: its two halves, for what :func:`launch` does not
  start (``rtde-emu cell FILE``: two banners, two dashboards; PolyScope X: no dashboard).
* :func:`start_robot`: a robot on a claimed address as a :class:`URRobot` handle (the
  ``ur_robot`` fixtures' start).
* :func:`claim_host`, :func:`try_claim`, :func:`claimed_block`: loopback addresses held with
  the plugin's lock files, so that parallel runs never share one.
* :func:`stop_process`: SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from rtde_emu.testing import (
    BOOT_TIMEOUT_S,
    GREETING,
    PORTS,
    READY_LINE,
    Claim,
    RobotDidNotStart,
    RobotOptions,
    URRobot,
    claim_host,
    greets,
    launch,
    ports_free,
    spawn,
    start_robot,
    stop_process,
    try_claim,
    wait_serving,
)

__all__ = [
    "BOOT_TIMEOUT_S",
    "GREETING",
    "PORTS",
    "READY_LINE",
    "Claim",
    "RobotDidNotStart",
    "RobotOptions",
    "URRobot",
    "claim_host",
    "claimed_block",
    "greets",
    "launch",
    "ports_free",
    "spawn",
    "start_robot",
    "stop_process",
    "try_claim",
    "wait_serving",
]


@contextlib.contextmanager
def claimed_block(count: int) -> Iterator[list[str]]:
    """``count`` consecutive free addresses on 127.0.1.x, locked as :func:`claim_host` locks
    127.0.0.N (which hands out single addresses; a fleet needs a block)."""
    for start in range(10, 250 - count, count + 1):
        claims = [try_claim(f"127.0.1.{start + i}") for i in range(count)]
        try:
            if None not in claims:
                yield [c.host for c in claims if c is not None]
                return
        finally:
            for c in claims:
                if c is not None:
                    c.release()
    raise RuntimeError("no free block of loopback addresses")
