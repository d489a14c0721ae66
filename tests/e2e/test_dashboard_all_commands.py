"""Every command of the e-series dashboard table against a running emulator, reply byte for byte.

The walk is checked for completeness against ``protocol.dashboard.COMMANDS``: a command added
to the table without a check here fails the test.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from rtde_emu.physics.robots import UR3E
from rtde_emu.protocol import primary as p
from rtde_emu.protocol.dashboard import COMMANDS
from rtde_emu.state import SOFTWARE_BUILD_DATE, SOFTWARE_VERSION, SafetyMode, SafetyStatusBit
from tests.e2e.conftest import Robot
from tests.support.dashboard import Dashboard
from tests.support.polling import until
from tests.support.primary import PrimaryListener

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]

CANNOT_UNLOCK = (
    b"Cannot unlock protective stop until 5s after occurrence. "
    b"Always inspect cause of protective stop before unlocking\n"
)
NOT_REMOTE = (
    b"Command is not allowed due to safety reasons, please switch robot to "
    b"Remote Control mode and reconnect to port 29999\n"
)


class TableWalk:
    """The walk's dashboard connection: replies byte for byte, and every command of the table
    it asked noted (``name``: the command, where the line carries an argument)."""

    def __init__(self, host: str, asked: set[str] | None = None) -> None:
        self.dashboard = Dashboard(host)
        self.file = self.dashboard.file
        self.asked: set[str] = asked if asked is not None else set()

    def raw(self, line: str) -> bytes:
        return self.dashboard.raw(line)

    def ask(self, line: str, name: str | None = None) -> bytes:
        self.asked.add(name or line)
        return self.raw(line)

    def wait_for(self, line: str, want: str, timeout: float = 10.0) -> None:
        self.dashboard.wait_for(line, want, timeout)

    def close(self) -> None:
        self.dashboard.close()


def test_every_dashboard_command_replies_as_on_the_real_controller(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    progs = tmp_path / "programs"
    progs.mkdir()
    (progs / "slow.script").write_text(
        "def slow():\n  movej([0.8, -1.5708, 1.5708, -1.5708, -1.5708, 0], a=0.5, v=0.2)\n"
        "  sleep(30)\nend\n"
    )
    (progs / "broken.script").write_text("def broken():\n  movej(\nend\n")
    (progs / "cell.installation").write_text("installation\n")
    (progs / "support").mkdir()
    robot = emulator("--programs", str(progs))
    db = TableWalk(robot.host)
    try:
        maj, mnr, bug, build = SOFTWARE_VERSION
        # information
        assert db.ask("PolyscopeVersion") == (
            f"URSoftware {maj}.{mnr}.{bug}.{build} ({SOFTWARE_BUILD_DATE})\n".encode()
        )
        assert db.ask("version") == f"{maj}.{mnr}.{bug}.{build}\n".encode()
        assert db.ask("get robot model") == b"UR3\n"
        assert db.ask("get serial number") == f"{UR3E.serial_number}\n".encode()
        assert db.ask("is in remote control") == b"true\n"
        assert db.ask("robotmode") == b"Robotmode: RUNNING\n"
        assert db.ask("safetymode") == b"Safetymode: NORMAL\n"
        assert db.ask("safetystatus") == b"Safetystatus: NORMAL\n"
        # programs: failures first
        assert db.ask("get loaded program") == b"No program loaded\n"
        assert db.ask("programState") == b"STOPPED <unnamed>\n"
        assert db.ask("isProgramSaved") == b"true <unnamed>\n"
        assert db.ask("running") == b"Program running: false\n"
        assert db.ask("play") == b"Failed to execute: play\n"
        assert db.ask("pause") == b"Failed to execute: pause\n"
        assert db.ask("stop") == b"Failed to execute: stop\n"
        assert db.ask("load missing.urp", "load") == b"File not found: missing.urp\n"
        assert db.ask("load broken.urp") == (
            b"Error while loading program: broken.urp: syntax_error_on_line:3:end: "
            b"(line 3, column 1)\n"
        )
        assert db.ask("load slow.urp") == b"Loading program: slow.urp\n"
        loaded = f"Loaded program: {progs.resolve()}/slow.urp\n".encode()
        assert db.ask("get loaded program") == loaded
        assert db.ask("programState") == b"STOPPED slow.urp\n"
        assert db.ask("isProgramSaved") == b"true slow.urp\n"
        assert db.ask("play") == b"Starting program\n"
        assert db.ask("running") == b"Program running: true\n"
        assert db.ask("programState") == b"PLAYING slow.urp\n"
        assert db.ask("pause") == b"Pausing program\n"
        db.wait_for("programState", "PAUSED slow.urp")
        assert db.raw("running") == b"Program running: true\n"  # paused is still running
        assert db.ask("play") == b"Starting program\n"
        assert db.ask("programState") == b"PLAYING slow.urp\n"
        assert db.ask("stop") == b"Stopped\n"
        assert db.ask("programState") == b"STOPPED slow.urp\n"
        assert db.ask("running") == b"Program running: false\n"
        # installation
        assert db.ask("load installation nope.installation", "load installation") == (
            b"File not found: nope.installation\n"
        )
        assert db.ask("load installation cell.installation") == (
            b"Loading installation: cell.installation\n"
        )
        # popups and log
        assert db.ask("popup Hello operator", "popup") == b"showing popup\n"
        assert db.ask("close popup") == b"closing popup\n"
        assert db.ask("addToLog") == b"No log message to add\n"
        assert db.ask("addToLog all-commands walk") == b"Added log message\n"
        assert db.ask("saveLog") == b"Log saved to disk\n"
        assert db.ask("close safety popup") == b"closing safety popup\n"
        # operational mode
        assert db.ask("get operational mode") == b"NONE\n"
        assert db.ask("set operational mode bogus", "set operational mode") == (
            b"Failed setting operational mode: bogus\n"
        )
        assert db.ask("set operational mode manual") == b"Operational mode manual is set\n"
        assert db.ask("get operational mode") == b"MANUAL\n"
        assert db.ask("clear operational mode") == (
            b"No longer controlling the operational mode. Current operational mode: 'NONE'.\n"
        )
        assert db.raw("get operational mode") == b"NONE\n"
        # support
        assert db.ask("generate flight report") == b"Flight Report generated with id: 1\n"
        reply = db.ask("generate support file support", "generate support file")
        assert reply.startswith(b"Completed successfully: ur_" + UR3E.serial_number.encode())
        assert (progs / "support" / reply.decode().split(": ")[1].strip()).is_file()
        # power and safety
        assert db.ask("unlock protective stop") == b"Protective stop releasing\n"  # none active
        assert db.raw("emu protective stop") == b"Protective stop triggered\n"
        assert db.raw("safetystatus") == b"Safetystatus: PROTECTIVE_STOP\n"
        assert db.ask("unlock protective stop") == CANNOT_UNLOCK
        db.wait_for("unlock protective stop", "Protective stop releasing", 20)
        assert db.raw("safetystatus") == b"Safetystatus: NORMAL\n"
        assert db.ask("power off") == b"Powering off\n"
        assert db.raw("robotmode") == b"Robotmode: POWER_OFF\n"
        assert db.ask("power on") == b"Powering on\n"
        db.wait_for("robotmode", "Robotmode: IDLE")
        assert db.ask("brake release") == b"Brake releasing\n"
        db.wait_for("robotmode", "Robotmode: RUNNING")
        assert db.ask("restart safety") == b"Restarting safety\n"
        db.wait_for("robotmode", "Robotmode: POWER_OFF")
        # unknown commands, then the session commands
        assert db.raw("setUserRole OPERATOR") == b"could not understand: 'setUserRole OPERATOR'\n"
        assert db.ask("quit") == b"Disconnected\n"
        assert db.file.readline() == b""  # the server closed the connection
        db.close()
        db = TableWalk(robot.host, db.asked)
        assert db.ask("shutdown") == b"Shutting down\n"
        robot.process.wait(timeout=20)
        on_e_series = {n for n, spec in COMMANDS.items() if spec.since is not None}
        assert sorted(on_e_series - db.asked) == []  # CB3-only commands: unknown here
    finally:
        db.close()


def test_remote_only_commands_are_refused_in_local_control(
    emulator: Callable[..., Robot],
) -> None:
    robot = emulator("--local-control")
    db = Dashboard(robot.host)
    try:
        assert db.raw("is in remote control") == b"false\n"
        refused = []
        for name, spec in COMMANDS.items():
            if name in ("quit", "shutdown"):
                continue  # they end the session; neither is remote-only
            line = f"{name} x.urp" if spec.arg.name == "REQUIRED" else name
            got = db.raw(line)
            assert (got == NOT_REMOTE) is spec.remote_only, (name, got)
            refused += [name] if got == NOT_REMOTE else []
        assert "power off" in refused and "play" in refused and "load" in refused
        assert db.raw("robotmode") == b"Robotmode: RUNNING\n"  # "power off" was refused
        assert db.raw("emu protective stop") == b"Protective stop triggered\n"  # not remote-only
        assert db.raw("quit") == b"Disconnected\n"
    finally:
        db.close()


def _fault_cli(host: str, *args: str) -> tuple[int, str]:
    proc = subprocess.run(
        [sys.executable, "-m", "rtde_emu", "fault", "--host", host, *args],
        capture_output=True,
        timeout=60,
        check=False,
    )
    return proc.returncode, proc.stdout.decode().strip()


def _longest_freeze(seen: list[tuple[float, float]]) -> tuple[float, float]:
    """Of ``(wall time, RTDE timestamp)`` samples: the longest wall time one timestamp lasted
    and, once it ended, how much newer the next timestamp was (0 while it lasts)."""
    best, jump = 0.0, 0.0
    start = 0
    for i in range(1, len(seen)):
        if seen[i][1] != seen[start][1]:
            if seen[i - 1][0] - seen[start][0] > best:
                best = seen[i - 1][0] - seen[start][0]
                jump = seen[i][1] - seen[start][1]
            start = i
    return best, jump


def _mode_data(m: p.PrimaryMessage) -> dict[str, object]:
    if not isinstance(m, p.RobotStateMessage):
        return {}
    pkg = m.package(p.PackageType.ROBOT_MODE_DATA)
    return pkg.as_dict() if pkg is not None else {}


def test_injected_faults_reach_rtde_primary_and_dashboard_and_drop_connections(
    robot: Robot,
) -> None:
    import rtde_receive

    r = rtde_receive.RTDEReceiveInterface(robot.host)
    prim = PrimaryListener(robot.host, states=True)  # the states carry isEmergencyStopped
    db = Dashboard(robot.host)
    try:
        estop = int(SafetyMode.ROBOT_EMERGENCY_STOP)
        assert _fault_cli(robot.host, "emergency-stop") == (0, "Emergency stop triggered")
        assert until(lambda: r.getSafetyMode() == estop), "RTDE safety_mode"
        assert r.getSafetyStatusBits() & SafetyStatusBit.ROBOT_EMERGENCY_STOPPED
        assert db.raw("safetystatus") == b"Safetystatus: ROBOT_EMERGENCY_STOP\n"
        assert db.raw("robotmode") == b"Robotmode: POWER_OFF\n"
        assert prim.next(lambda m: isinstance(m, p.SafetyModeMessage) and m.safety_mode == estop), (
            "e-stop safety mode on 30001"
        )
        assert prim.next(lambda m: _mode_data(m).get("isEmergencyStopped") is True), (
            "isEmergencyStopped on 30001"
        )
        assert db.raw("power on") == b"Powering on\n"
        assert db.raw("robotmode") == b"Robotmode: POWER_OFF\n"  # refused while e-stopped
        assert _fault_cli(robot.host, "emergency-release") == (0, "Emergency stop released")
        assert _fault_cli(robot.host, "emergency-release") == (
            1,
            "Failed to execute: emu emergency release",
        )
        assert db.raw("safetystatus") == b"Safetystatus: NORMAL\n"
        assert prim.next(lambda m: isinstance(m, p.SafetyModeMessage) and m.safety_mode == 1), (
            "normal safety mode on 30001 after the release"
        )
        # safeguard stop: the arm stays powered
        assert db.raw("power on") == b"Powering on\n"
        assert db.raw("brake release") == b"Brake releasing\n"
        db.wait_for("robotmode", "Robotmode: RUNNING")
        assert db.raw("emu safeguard stop door open") == b"Safeguard stop triggered\n"
        assert until(lambda: r.getSafetyMode() == int(SafetyMode.SAFEGUARD_STOP)), (
            "safeguard on RTDE"
        )
        assert r.getSafetyStatusBits() & SafetyStatusBit.SAFEGUARD_STOPPED
        assert r.getRobotMode() == 7  # RUNNING
        assert db.raw("emu safeguard reset") == b"Safeguard stop reset\n"
        assert until(lambda: r.getSafetyMode() == int(SafetyMode.NORMAL)), "safeguard reset on RTDE"
        # dropped connection: the RTDE client notices and can reconnect
        assert _fault_cli(robot.host, "drop-connections", "rtde") == (0, "Dropped 1 connections")
        assert until(lambda: not r.isConnected()), "ur_rtde noticed the drop"
        assert db.raw("emu drop connections nonsense") == (
            b"Failed to execute: emu drop connections nonsense\n"
        )
        assert db.raw("robotmode") == b"Robotmode: RUNNING\n"  # the asking dashboard stays
        assert r.reconnect()
        assert until(lambda: r.getSafetyMode() == int(SafetyMode.NORMAL)), "data after reconnect"
        # delayed RTDE stream: packages stop for the stall, then resume with fresh data (a
        # stall longer than 0.8 s ends ur_rtde's receive connection). Judged from timestamps
        # read every 5 ms from before the CLI starts to after the stall ends, so however long
        # the CLI takes to start and exit on a loaded machine: some 0.5 s of wall time with
        # the same timestamp, then one that is over 0.5 s newer (the robot's clock went on)
        seen: list[tuple[float, float]] = []
        stop = threading.Event()

        def watch() -> None:
            while not stop.is_set():
                seen.append((time.monotonic(), r.getTimestamp()))
                time.sleep(0.005)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        try:
            assert _fault_cli(robot.host, "delay-rtde", "0.8") == (
                0,
                "Delaying RTDE stream for 0.8 s",
            )
            assert until(lambda: _longest_freeze(seen)[0] >= 0.5 and seen[-1][1] > seen[0][1]), (
                "the RTDE stream stalled and came back"
            )
        finally:
            stop.set()
            watcher.join(5.0)
        frozen_s, jump_s = _longest_freeze(seen)
        assert frozen_s >= 0.5, "nothing arrives during the stall"
        assert jump_s > 0.5, "RTDE resumed after the stall with the robot's time gone on"
        assert db.raw("emu delay rtde 0") == b"Failed to execute: emu delay rtde 0\n"
    finally:
        r.disconnect()
        prim.close()
        db.close()
