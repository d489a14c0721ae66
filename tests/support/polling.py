"""Waiting for something a robot does, with a bound and no claim on how long it takes."""

from __future__ import annotations

import time
from collections.abc import Callable


def until(check: Callable[[], object], timeout: float = 10.0, interval: float = 0.02) -> bool:
    """Call ``check`` every ``interval`` seconds until it is true (True) or ``timeout`` seconds
    pass (False). Assert on the result, with what was awaited as the message::

        assert until(lambda: r.getSafetyMode() == 3, 5.0), "protective stop on RTDE"
    """
    deadline = time.monotonic() + timeout
    while True:
        if check():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval)
