"""The rtde-emu command: banner, clean shutdown, taken ports, bind address."""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable

import pytest

from tests.e2e.conftest import ROOT, Robot, next_host
from tests.support.dashboard import Dashboard

pytestmark = pytest.mark.e2e


def test_banner_names_address_ports_robot_and_state(robot: Robot) -> None:
    text = robot.log()
    assert f"address  {robot.host}" in text
    for port in ("30004", "30003", "29999", "63352"):
        assert port in text
    assert "UR3e" in text and "RUNNING" in text and "NORMAL" in text
    # the live view's address, which a browser on this machine opens
    match = re.search(r"live +(http://\S+)", text)
    assert match is not None, text
    with urllib.request.urlopen(match.group(1), timeout=10) as reply:
        assert reply.status == 200 and b"<html" in reply.read(4096).lower()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_shuts_down_cleanly_in_under_a_second(
    emulator: Callable[..., Robot], sig: signal.Signals
) -> None:
    robot = emulator()
    # a connected streaming client must not hold the shutdown up
    client = socket.create_connection((robot.host, 30003), timeout=2)
    try:
        t0 = time.monotonic()
        robot.process.send_signal(sig)
        code = robot.process.wait(timeout=5)
        elapsed = time.monotonic() - t0
    finally:
        client.close()
    assert code == 0
    assert elapsed < 1.0
    assert "Traceback" not in robot.log()


def test_taken_port_gives_one_line_error_and_nonzero_exit() -> None:
    host = next_host()
    blocker = socket.socket()
    blocker.bind((host, 29999))
    blocker.listen()
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "rtde_emu", "--host", host],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=30,
        )
    finally:
        blocker.close()
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "29999" in lines[0] and "in use" in lines[0]


def test_cold_boot_starts_powered_off(cold_robot: Robot) -> None:
    with Dashboard(cold_robot.host) as db:
        assert db.raw("robotmode") == b"Robotmode: POWER_OFF\n"


def test_default_address_is_loopback() -> None:
    from rtde_emu.__main__ import parse_args

    assert parse_args([]).host == "127.0.0.1"


def test_modbus_port_and_realtime_priority_options_reach_the_robot() -> None:
    from rtde_emu.__main__ import parse_args
    from rtde_emu.app import build_controller
    from rtde_emu.physics.kinematic_plant import KinematicPlant

    config = parse_args(["--modbus-port", "1502", "--no-realtime-priority"])
    assert build_controller(config, KinematicPlant()).modbus_port == 1502
    assert not config.realtime_priority and parse_args([]).realtime_priority
    assert build_controller(parse_args([]), KinematicPlant()).modbus_port == 502


def test_script_errors_are_logged_with_line_and_column(robot: Robot) -> None:
    with socket.create_connection((robot.host, 30003), timeout=2) as s:
        s.sendall(b"def broken():\n  x = 1\n  undefined_call(x)\nend\n")
        deadline = time.monotonic() + 5
        while "undefined_call" not in robot.log() and time.monotonic() < deadline:
            time.sleep(0.05)
    line = next(ln for ln in robot.log().splitlines() if "undefined_call" in ln)
    assert "line 3" in line and "column 3" in line
