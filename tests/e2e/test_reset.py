"""``emu reset`` against a real rtde-emu process, seen by ur_rtde 1.6.5, unmodified.

A receive interface connected before the reset stays connected through it and sees the start
pose again after a move; the robot's clock goes on. A robot booted with ``--start-q`` and an
``.installation`` shows them on RTDE at once and returns to them on reset. Waits poll the
robot's state with generous bounds; nothing asserts how long anything took.
"""

from __future__ import annotations

import gzip
import socket
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from rtde_emu.controller.controller import HOME_Q
from tests.e2e.conftest import Robot, next_host
from tests.support.polling import until

pytestmark = pytest.mark.e2e

FAR = [0.6, -1.3, 1.2, -1.4, -1.5, 0.4]
START_Q = [0.4, -1.4, 1.3, -1.5, -1.6, 0.2]
INSTALLATION = b"""<Installation directory="/programs" fileName="cell" toolOutputVoltage="24">
  <com.ur.view.tcp.domain.TCPSettingsImpl activePose="Gripper" toolPayload="0.8">
    <availablePoses>
      <tcp id="b" name="Gripper" offset="0.0, 0.0, 0.15, 0.0, 0.0, 0.0"/>
    </availablePoses>
  </com.ur.view.tcp.domain.TCPSettingsImpl>
</Installation>
"""


def _close(a: list[float], b: list[float], tol: float) -> bool:
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) < tol


def _movej(host: str, q: list[float]) -> None:
    with socket.create_connection((host, 30002), timeout=5) as s:
        s.sendall(f"movej({q}, a=3.0, v=2.0)\n".encode())
        time.sleep(0.2)  # the port reads what a client sent before it closes; leave it a moment


def test_ur_rtde_stays_connected_across_a_reset_and_sees_home_again(robot: Robot) -> None:
    import rtde_receive

    r = rtde_receive.RTDEReceiveInterface(robot.host)
    try:
        assert until(lambda: _close(r.getActualQ(), list(HOME_Q), 1e-3))
        _movej(robot.host, FAR)
        assert until(lambda: _close(r.getActualQ(), FAR, 1e-3))
        before = r.getTimestamp()
        assert robot.dashboard("emu reset") == "Robot reset to its start state"
        assert until(lambda: _close(r.getActualQ(), list(HOME_Q), 1e-3))
        assert r.isConnected()
        assert r.getTimestamp() > before  # the clock did not jump back
        assert r.getRuntimeState() == 1  # STOPPED
        assert r.getRobotMode() == 7 and r.getSafetyMode() == 1  # RUNNING, NORMAL
        assert robot.reset() == "Robot reset to its start state"  # the plugin's handle
        assert r.isConnected()
    finally:
        r.disconnect()


def test_the_boot_pose_and_installation_show_on_rtde_and_a_reset_returns_to_them(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    import rtde_receive

    inst = tmp_path / "cell.installation"
    inst.write_bytes(gzip.compress(INSTALLATION))
    robot = emulator("--start-q", *map(str, START_Q), "--installation", str(inst))
    r = rtde_receive.RTDEReceiveInterface(robot.host)
    try:
        assert until(lambda: _close(r.getActualQ(), START_Q, 1e-3))
        assert r.getPayload() == pytest.approx(0.8)
        assert "installation cell.installation" in robot.log()
        _movej(robot.host, FAR)
        assert until(lambda: _close(r.getActualQ(), FAR, 1e-3))
        assert robot.dashboard("emu reset") == "Robot reset to its start state"
        assert until(lambda: _close(r.getActualQ(), START_Q, 1e-3))
        assert r.getPayload() == pytest.approx(0.8)
    finally:
        r.disconnect()


def test_a_start_pose_out_of_reach_is_refused_at_start() -> None:
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "rtde_emu", "--physics", "kinematic", "--host", next_host(),
         "--start-pose", "3", "0", "0.2", "0", "3.14", "0"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode != 0
    assert "not reachable by the UR3e" in out.stderr


def test_rtde_emu_fault_reset_from_the_command_line(
    robot: Robot, capsys: pytest.CaptureFixture[str]
) -> None:
    from rtde_emu.__main__ import fault_main

    robot.fault("protective-stop")
    assert fault_main(["--host", robot.host, "reset"]) == 0
    assert capsys.readouterr().out.strip() == "Robot reset to its start state"
    assert robot.wait_for(lambda s: s["robot"]["safety_mode"] == "NORMAL")


# ur_robot_clean: the session's robot, left moved and stopped by the first test (file order),
# is clean for the second
def test_session_robot_left_dirty(ur_robot_session: Robot) -> None:
    _movej(ur_robot_session.host, FAR)
    ur_robot_session.wait_for(lambda s: _close(s["robot"]["actual_q"], FAR, 1e-3))
    ur_robot_session.fault("protective-stop")


def test_ur_robot_clean_starts_clean(ur_robot_clean: Robot) -> None:
    s = ur_robot_clean.state()["robot"]
    assert _close(s["actual_q"], list(HOME_Q), 1e-6)
    assert (s["robot_mode"], s["safety_mode"], s["runtime_state"]) == (
        "RUNNING",
        "NORMAL",
        "STOPPED",
    )
