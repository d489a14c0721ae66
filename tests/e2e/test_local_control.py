"""Local control against the real server: every script entry refuses, and the arm stays put.

``--local-control`` is the pendant's Local mode with Remote Control enabled in the settings.
The same movej goes to 30001, 30002 and 30003 (each sent on a fresh connection that closes at
once, as URBasic and ur_rtde's script client do), and the dashboard is asked to ``load`` and
``play``. Each entry gets the controller's refusal (controller/policy.py): error code C210 on
the primary interface for the script ports (30002 and 30003 have no message channel of their
own), the dashboard's refusal line for ``load`` and ``play``. The joint positions, read from
the realtime stream (30013), do not change, and the log names every refusal. In remote control
the same script and the same dashboard commands move the arm, so the checks can fail.
"""

from __future__ import annotations

import re
import socket
from collections.abc import Callable
from pathlib import Path

import pytest

from rtde_emu.controller.policy import LOCAL_CONTROL_CODE, LOCAL_CONTROL_TEXT
from rtde_emu.protocol import primary as p
from rtde_emu.protocol import realtime
from tests.e2e.conftest import Robot
from tests.support.dashboard import Dashboard
from tests.support.polling import until
from tests.support.primary import PrimaryListener

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(120)]

HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
SCRIPT_PORTS = {30001: 0.3, 30002: -0.3, 30003: 0.5}  # port -> base joint target
PLAY_TARGET = -0.5  # base joint target of the program the dashboard plays
NOT_REMOTE = (
    "Command is not allowed due to safety reasons, please switch robot to "
    "Remote Control mode and reconnect to port 29999"
)
MOVED = 0.05  # rad: a base joint this far from where it was has moved
STILL = 1e-3  # rad: the largest change of any joint that counts as not moving


def _movej(base: float) -> bytes:
    q = [base, *HOME[1:]]
    return f"movej([{', '.join(f'{v:.4f}' for v in q)}], a=4.0, v=3.0)\n".encode()


def _programs(tmp_path: Path) -> Path:
    progs = tmp_path / "programs"
    progs.mkdir()
    (progs / "reach.script").write_text(f"def reach():\n  {_movej(PLAY_TARGET).decode()}end\n")
    return progs


def _q(host: str) -> tuple[float, ...]:
    """The actual joint positions of one realtime message (read-only realtime port 30013)."""
    with socket.create_connection((host, 30013), timeout=5) as s:
        data = b""
        while len(data) < realtime.MESSAGE_SIZE:
            chunk = s.recv(realtime.MESSAGE_SIZE - len(data))
            assert chunk, "realtime stream closed"
            data += chunk
    q = realtime.decode(data)["q actual"]
    assert isinstance(q, tuple)
    return q


def _send_and_close(host: str, port: int, text: bytes) -> None:
    with socket.create_connection((host, port), timeout=5) as s:
        s.sendall(text)


def _c210(listener: PrimaryListener) -> list[p.ErrorCodeMessage]:
    return [
        m for m in listener.messages
        if isinstance(m, p.ErrorCodeMessage) and m.code == LOCAL_CONTROL_CODE
    ]  # fmt: skip


def _wait_c210(listener: PrimaryListener, count: int, timeout_s: float = 10.0) -> None:
    def enough() -> bool:
        listener.poll(0.1)
        return len(_c210(listener)) >= count

    assert until(enough, timeout_s), f"{count} C210 expected, got {listener.messages}"


def test_local_control_refuses_every_script_entry_and_the_arm_stays(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    robot = emulator("--local-control", "--programs", str(_programs(tmp_path)))
    monitor = PrimaryListener(robot.host)  # a bystander: the C210s reach every 30001 client
    sender = PrimaryListener(robot.host)
    db = Dashboard(robot.host)
    try:
        assert db.ask("is in remote control") == "false"
        q0 = _q(robot.host)

        # 30001: the sender sees its own refusal, and so does every other 30001 client
        sender.send(_movej(SCRIPT_PORTS[30001]))
        _wait_c210(sender, 1)
        _wait_c210(monitor, 1)
        # 30002 and 30003: no message channel of their own; C210 goes to the 30001 clients
        _send_and_close(robot.host, 30002, _movej(SCRIPT_PORTS[30002]))
        _wait_c210(monitor, 2)
        _send_and_close(robot.host, 30003, _movej(SCRIPT_PORTS[30003]))
        _wait_c210(monitor, 3)
        # a control line is a script entry too
        _send_and_close(robot.host, 30003, b"power off\n")
        _wait_c210(monitor, 4)

        for m in _c210(monitor):
            assert m.text == LOCAL_CONTROL_TEXT
            assert m.report_level == p.ReportLevel.WARNING
        # the dashboard answers on its own channel, and publishes nothing
        assert db.ask("load reach.urp") == NOT_REMOTE
        assert db.ask("play") == NOT_REMOTE
        assert db.ask("get loaded program") == "No program loaded"

        monitor.poll(1.0)  # time enough for any of the moves to show
        q1 = _q(robot.host)
        assert max(abs(a - b) for a, b in zip(q0, q1, strict=True)) < STILL, (q0, q1)
        assert len(_c210(monitor)) == 4, monitor.messages  # none for the dashboard
        keys = [m for m in monitor.messages if isinstance(m, p.KeyMessage)]
        assert keys == [], keys  # no program started
        assert db.ask("running") == "Program running: false"
        assert db.ask("robotmode") == "Robotmode: RUNNING"  # "power off" was refused

        refusals = [
            r"primary: script \d+ bytes refused",
            r"secondary: script \d+ bytes refused",
            r"realtime: script \d+ bytes refused",
            r"realtime: control line 'power off' refused",
            r"dashboard: load reach.urp refused",
            r"dashboard: play refused",
        ]
        assert until(lambda: all(re.search(r, robot.log()) for r in refusals), 15), (
            "every refusal logged"
        )
    finally:
        db.close()
        sender.close()
        monitor.close()


def test_remote_control_runs_the_same_script_from_every_entry(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    robot = emulator("--programs", str(_programs(tmp_path)))
    monitor = PrimaryListener(robot.host)
    db = Dashboard(robot.host)
    try:
        assert db.ask("is in remote control") == "true"

        def reaches(base: float) -> Callable[[], bool]:
            return lambda: abs(_q(robot.host)[0] - base) < 0.01

        for port, base in SCRIPT_PORTS.items():
            assert abs(_q(robot.host)[0] - base) > MOVED
            _send_and_close(robot.host, port, _movej(base))
            assert until(reaches(base), 15), f"the movej sent to {port} moves the arm"
        # the last movej's program ends as the arm settles; play then starts the loaded one
        db.wait_for("running", "Program running: false", 15)
        assert db.ask("load reach.urp") == "Loading program: reach.urp"
        assert db.ask("play") == "Starting program"
        assert until(reaches(PLAY_TARGET), 15), (
            "the program played from the dashboard moves the arm"
        )
        monitor.poll(0.3)
        assert _c210(monitor) == []
    finally:
        db.close()
        monitor.close()
