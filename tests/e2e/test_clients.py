"""Real PyPI clients against a real rtde-emu process."""

from __future__ import annotations

import math
import socket
import time

import pytest

from tests.e2e.conftest import Robot

pytestmark = pytest.mark.e2e


def _send_script(host: str, text: str) -> None:
    with socket.create_connection((host, 30003), timeout=2) as s:
        s.sendall(text.encode())


def test_ur_rtde_receive_follows_actual_q_during_movej(robot: Robot) -> None:
    import rtde_receive

    r = rtde_receive.RTDEReceiveInterface(robot.host)
    try:
        assert r.isConnected()
        q0 = r.getActualQ()
        assert len(q0) == 6 and r.getRobotMode() == 7 and r.getSafetyMode() == 1
        goal = [q0[0] + 0.6, *q0[1:]]
        _send_script(robot.host, f"def m():\n  movej({goal}, a=1.4, v=1.05)\nend\n")
        samples: list[tuple[float, float]] = []
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            samples.append((r.getTimestamp(), r.getActualQ()[0]))
            if (
                abs(samples[-1][1] - goal[0]) < 1e-4
                and r.getRuntimeState() == 1
                and len(samples) > 50
            ):
                break
            time.sleep(0.01)
        base = [q for _, q in samples]
        # the base joint moved monotonically from start to goal, through intermediate values
        assert abs(base[-1] - goal[0]) < 1e-4
        assert all(b >= a - 1e-9 for a, b in zip(base, base[1:], strict=False))
        assert sum(q0[0] + 0.05 < b < goal[0] - 0.05 for b in base) >= 10
        stamps = [t for t, _ in samples]
        assert stamps[-1] > stamps[0]
        # ur_rtde reads at 500 Hz: its timestamps sit on the controller's 2 ms grid
        assert all(abs(t * 500 - round(t * 500)) < 1e-6 for t in stamps)
        d = 0.6
        expected = d / 1.05 + 1.05 / 1.4
        # The move's duration in robot time, bracketed so that a test thread that was not
        # scheduled for a while (a loaded machine) cannot fail it: the samples seen moving span
        # at most the move; the last one still at the start and the first one at the goal
        # span at least the move.
        moving = [t for t, b in samples if q0[0] + 1e-4 < b < goal[0] - 1e-4]
        before = max(t for t, b in samples if b <= q0[0] + 1e-4)
        arrived = min(t for t, b in samples if b >= goal[0] - 1e-4)
        assert moving[-1] - moving[0] <= expected + 0.15
        assert arrived - before >= expected - 0.15
    finally:
        r.disconnect()


def test_ur_rtde_receive_default_recipe_fields_are_plausible(robot: Robot) -> None:
    import rtde_receive

    r = rtde_receive.RTDEReceiveInterface(robot.host)
    try:
        pose = r.getActualTCPPose()
        assert 0.1 < math.dist(pose[:3], (0, 0, 0)) < 0.6  # UR3e reach
        assert r.getActualRobotVoltage() == pytest.approx(48.0, abs=2)
        assert r.getSpeedScaling() == pytest.approx(1.0)
        assert r.getRobotStatus() & 1  # powered on
        assert r.getSafetyStatusBits() & 1  # normal mode
        assert len(r.getJointTemperatures()) == 6
        assert all(20 < t < 60 for t in r.getJointTemperatures())
    finally:
        r.disconnect()


def test_pyrobotiqur_activates_closes_and_opens_the_hand_e(robot: Robot) -> None:
    from pyrobotiqur import RobotiqGripper

    g = RobotiqGripper(robot.host)
    g.connect()
    try:
        t0 = time.monotonic()
        g.activate()
        assert 0.5 < time.monotonic() - t0 < 5.0  # activation takes a realistic time
        assert g.get_var("STA") == 3 and g.get_var("ACT") == 1
        g.move(255, 255, 100)  # close on nothing
        assert g.get_var("OBJ") == 3
        closed = g.get_position()
        assert closed >= 240
        g.move(0, 255, 100)
        assert g.get_var("OBJ") == 3
        assert g.get_position() <= 15
        assert g.get_var("FLT") == 0
    finally:
        g.disconnect()


def test_two_rtde_clients_cannot_claim_the_same_input(robot: Robot) -> None:
    import rtde_io

    a = rtde_io.RTDEIOInterface(robot.host)
    try:
        with pytest.raises(RuntimeError, match="in use"):
            rtde_io.RTDEIOInterface(robot.host)
        assert a.setSpeedSlider(0.5)
    finally:
        a.disconnect()
    b = rtde_io.RTDEIOInterface(robot.host)  # released when the first one closed
    b.disconnect()
