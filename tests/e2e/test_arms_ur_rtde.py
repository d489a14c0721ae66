"""Bigger arms end to end: ur_rtde 1.6.5 moves a UR5e, a UR10e and a UR20 and picks the cube
of the default scene with the Hand-E, unmodified, as on the real arm."""

from __future__ import annotations

import json
import math
import socket
import time
import urllib.request
from collections.abc import Callable

import pytest

from rtde_emu.physics.robots import robot_model
from tests.e2e.conftest import Robot
from tests.support import dashboard
from tests.support.polling import until

pytestmark = pytest.mark.e2e


def _world(host: str) -> dict:  # type: ignore[type-arg]
    with urllib.request.urlopen(f"http://{host}:4242/world", timeout=10) as r:
        return json.load(r)  # type: ignore[no-any-return]


def _line(sock: socket.socket, command: str) -> str:
    sock.sendall(command.encode() + b"\n")
    return sock.recv(1024).decode().strip()


def _gripper(host: str, *commands: str) -> list[str]:
    """The Robotiq URCap socket on 63352: one reply line per command."""
    with socket.create_connection((host, 63352), timeout=5) as s:
        return [_line(s, c) for c in commands]


def _wait_gripper(host: str, timeout: float = 5.0) -> int:
    deadline = time.monotonic() + timeout
    obj = 0
    while time.monotonic() < deadline:
        obj = int(_gripper(host, "GET OBJ")[0].split()[1])
        if obj in (2, 3):
            return obj
        time.sleep(0.05)
    return obj


@pytest.mark.parametrize("model", ["ur5e", "ur10e", "ur20"])
def test_ur_rtde_moves_and_picks_with_a_bigger_arm(
    emulator: Callable[..., Robot], model: str
) -> None:
    import rtde_control
    import rtde_receive

    arm = robot_model(model)
    robot = emulator("--robot", model, "--gripper-activated")
    assert dashboard.ask(robot.host, "get robot model", "get serial number") == [
        arm.dashboard_model,
        arm.serial_number,
    ]
    ctrl = rtde_control.RTDEControlInterface(robot.host)
    recv = rtde_receive.RTDEReceiveInterface(robot.host)
    try:
        # a move whose speed the arm's own base limit decides (120 deg/s on UR10e and UR20)
        q0 = recv.getActualQ()
        q1 = [q0[0] + 1.0, *q0[1:]]
        t0 = time.monotonic()
        assert ctrl.moveJ(q1, 3.0, 8.0)
        took = time.monotonic() - t0
        # the receive interface's copy is the last package its thread read: on a loaded
        # machine that can be a few cycles old when moveJ returns
        at_q1 = until(lambda: recv.getActualQ() == pytest.approx(q1, abs=1e-3), 2.0)
        assert at_q1, recv.getActualQ()
        v = min(3.0, arm.qd_max[0])
        assert took > 1.0 / v  # no faster than the arm's limit allows (no upper timing bound)

        cube = _world(robot.host)["objects"]["cube"]["position"]
        assert math.hypot(cube[0], cube[1]) < arm.reach_m  # the scene put it within reach
        down = [0.0, math.pi, 0.0]  # tool z pointing down
        above = [cube[0], cube[1], 0.15, *down]
        at = [cube[0], cube[1], 0.012, *down]  # the TCP between the fingertips, at the cube
        ctrl.setTcp([0.0, 0.0, 0.15, 0.0, 0.0, 0.0])
        assert ctrl.moveJ_IK(above, 1.5, 1.5)
        assert ctrl.moveL(at, 0.25, 1.0)
        assert recv.getActualTCPPose()[:3] == pytest.approx(at[:3], abs=1e-3)
        assert _gripper(robot.host, "SET POS 255", "SET GTO 1") == ["ack", "ack"]
        assert _wait_gripper(robot.host) == 2  # stopped on the cube: object detected
        assert ctrl.moveL(above, 0.25, 1.0)
        lifted = _world(robot.host)["objects"]["cube"]["position"]
        assert lifted[2] == pytest.approx(0.15 - 0.012 + 0.015, abs=0.01)  # came along
        assert recv.getSafetyMode() == 1  # NORMAL throughout
    finally:
        recv.disconnect()
        ctrl.disconnect()
