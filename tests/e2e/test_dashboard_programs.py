"""Dashboard load/play/pause/stop against a real process with ``--programs DIR``, seen on 30001."""

from __future__ import annotations

import gzip
import socket
from collections.abc import Callable
from pathlib import Path

import pytest

from rtde_emu.protocol import primary as p
from tests.e2e.conftest import Robot
from tests.support.dashboard import Dashboard
from tests.support.primary import PrimaryListener

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(120)]


def test_load_play_pause_stop_from_the_programs_folder(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    progs = tmp_path / "programs"
    progs.mkdir()
    (progs / "wave.script").write_text(
        'def wave():\n  textmsg("waving")\n'
        "  movej([0.6, -1.5708, 1.5708, -1.5708, -1.5708, 0], a=1.0, v=0.3)\nend\n"
    )
    robot = emulator("--programs", str(progs))
    db = Dashboard(robot.host)
    prim = PrimaryListener(robot.host)
    try:
        assert db.ask("load wave.urp") == "Loading program: wave.urp"
        assert db.ask("programState") == "STOPPED wave.urp"
        assert db.ask("play") == "Starting program"
        assert db.ask("programState") == "PLAYING wave.urp"
        assert db.ask("pause") == "Pausing program"
        db.wait_for("programState", "PAUSED wave.urp")
        assert db.ask("play") == "Starting program"
        assert db.ask("stop") == "Stopped"
        assert db.ask("programState") == "STOPPED wave.urp"
        assert prim.wait_for(
            lambda m: isinstance(m, p.KeyMessage) and m.title == "PROGRAM_XXX_STOPPED", 10
        ), "no PROGRAM_XXX_STOPPED on 30001"
        robot_msgs = [
            (type(m).__name__, getattr(m, "title", ""), m.text)  # type: ignore[union-attr]
            for m in prim.messages
            if isinstance(m, p.KeyMessage | p.TextMessage)
        ]
        assert robot_msgs == [
            ("KeyMessage", "PROGRAM_XXX_STARTED", "wave"),
            ("TextMessage", "", "waving"),
            ("KeyMessage", "PROGRAM_XXX_PAUSED", "wave"),
            ("KeyMessage", "PROGRAM_XXX_STOPPED", "wave"),
        ]
    finally:
        prim.close()
        db.close()


EXTERNAL_CONTROL_URP = (
    '<URProgram name="external_control" installation="default" directory="/ursim/programs">'
    "<children><InitVariablesNode/>"
    '<MainProgram runOnlyOnce="true" InitVariablesNode="true"><children>'
    '<Contributed strategyClass="com.fzi.externalcontrol.ExternalControlNode" '
    'strategyProgramNodeType="External Control"><dataModel/></Contributed>'
    "</children></MainProgram></children></URProgram>"
)


def test_a_gzip_urp_with_the_external_control_node_runs_the_drivers_script(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    progs = tmp_path / "programs"
    progs.mkdir()
    (progs / "external_control.urp").write_bytes(gzip.compress(EXTERNAL_CONTROL_URP.encode()))
    driver = socket.create_server(("127.0.0.1", 0))  # the driver's script sender
    port = driver.getsockname()[1]
    robot = emulator("--programs", str(progs), "--external-control", f"127.0.0.1:{port}")
    db = Dashboard(robot.host)
    prim = PrimaryListener(robot.host)
    try:
        assert db.ask("load /ursim/programs/external_control.urp") == (
            "Loading program: /ursim/programs/external_control.urp"
        )
        db.sock.sendall(b"play\n")
        driver.settimeout(10)
        conn, _ = driver.accept()
        with conn:
            assert conn.recv(100) == b"request_program\n"
            conn.sendall(b'textmsg("driver script running")\nsleep(0.2)\n')
            assert db.file.readline() == b"Starting program\n"
            assert prim.wait_for(
                lambda m: isinstance(m, p.TextMessage) and m.text == "driver script running", 10
            ), "the driver's script said nothing on 30001"
        assert db.ask("programState") in (
            "PLAYING external_control.urp",
            "STOPPED external_control.urp",
        )
    finally:
        driver.close()
        prim.close()
        db.close()


def test_an_unknown_node_fails_the_load_with_its_position(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    progs = tmp_path / "programs"
    progs.mkdir()
    (progs / "odd.urp").write_text(
        '<URProgram name="odd"><children>\n<MainProgram runOnlyOnce="true"><children>\n'
        "  <Teleport/>\n</children></MainProgram></children></URProgram>\n"
    )
    robot = emulator("--programs", str(progs))
    db = Dashboard(robot.host)
    try:
        assert db.ask("load odd.urp") == (
            "Error while loading program: odd.urp: unknown node: node 'Teleport' at line 3, column 3"
        )
        assert db.ask("load ../odd.urp") == "File not found: ../odd.urp"
        assert db.ask("get loaded program") == "No program loaded"
    finally:
        db.close()
