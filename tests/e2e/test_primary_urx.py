"""python-urx 0.11.0 (PyPI) against the secondary interface 30002.

urx 0.11 picks its RobotModeData layout by size: with the faithful 5.x 47-byte package it
cannot tell that the robot runs, so ``wait=True`` moves fail against a real 5.x robot and here
alike; ``wait=False`` plus polling works. ``--urx-compat`` sends the 46-byte form it knows.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from tests.e2e.conftest import Robot
from tests.support.polling import until

urx = pytest.importorskip("urx")

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.timeout(120),
    # urx's monitor thread calls Condition.notifyAll() (deprecated since Python 3.10)
    pytest.mark.filterwarnings("ignore:notifyAll:DeprecationWarning"),
]

TARGET_Q = [0.4, -1.5708, 1.5708, -1.5708, -1.5708, 0.3]


def _dist(a: list[float], b: list[float]) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)))


def test_urx_reads_state_and_moves_with_wait_false_on_the_faithful_stream(robot: Robot) -> None:
    r = urx.URRobot(robot.host)
    try:
        q0 = r.getj()
        assert _dist(q0, [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]) < 1e-3
        pose = r.getl()
        assert len(pose) == 6 and 0.1 < math.hypot(pose[0], pose[1]) < 0.6
        assert not r.is_program_running()
        r.movej(TARGET_Q, acc=1.0, vel=1.0, wait=False)
        assert until(r.is_program_running, 5.0), "urx sees the program running"
        assert until(lambda: _dist(r.getj(), TARGET_Q) < 2e-3 and not r.is_program_running(), 20), (
            "the movej arrives and its program ends"
        )
        p = r.getl()
        p[2] += 0.03
        r.movel(p, acc=0.5, vel=0.1, wait=False)
        assert until(lambda: abs(r.getl()[2] - p[2]) < 1e-3 and not r.is_program_running(), 20), (
            "the movel arrives and its program ends"
        )
        data = r.secmon.get_all_data()
        assert data["RobotModeData"]["size"] == 47  # the 5.x size, which urx 0.11 cannot decode
    finally:
        r.close()


def test_urx_wait_true_moves_complete_with_urx_compat(emulator: Callable[..., Robot]) -> None:
    robot = emulator("--urx-compat")
    r = urx.URRobot(robot.host)
    try:
        assert r.is_running()
        r.movej(TARGET_Q, acc=1.0, vel=1.0, wait=True)
        assert _dist(r.getj(), TARGET_Q) < 0.01
        p = r.getl()
        p[2] += 0.03
        r.movel(p, acc=0.5, vel=0.1, wait=True)
        assert abs(r.getl()[2] - p[2]) < 0.005
        assert r.secmon.get_all_data()["RobotModeData"]["size"] == 46
    finally:
        r.close()
