"""Faults a real emulator must survive, one by one, over real sockets (tests/fuzz/harness.py).

Scripts that arrive whole are run or refused with a word even when the client resets or closes
at once; ports hold their connection limits (cleanly) and the process its file descriptors; a
flood on one connection does not keep others waiting; non-finite RTDE inputs are refused;
pathological programs get the controller's error with line and column; Ctrl-C and the
dashboard's ``shutdown`` end the process promptly whatever its clients are doing. Timing here
is sanity-bounded only: the figures come from ``bench/`` (fuzz.py, storm.py, soak.py).
"""

from __future__ import annotations

import contextlib
import signal
import socket
import struct
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.protocol import primary
from rtde_emu.script.evaluator import SLICE_INSTRUCTIONS
from rtde_emu.server.limits import PORT_LIMITS
from rtde_emu.state import RuntimeState
from tests.fuzz.harness import Emulator, read_rtde
from tests.fuzz.inputs import _wait_delivered
from tests.support.primary import PrimaryListener
from tests.support.rtde import RtdeClient, packet, request

ARGS = ["--physics", "kinematic", "--no-camera", "--quiet"]


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Emulator]:
    emu = Emulator(ARGS, log_dir=tmp_path_factory.mktemp("faults"))
    try:
        yield emu
    finally:
        if emu.alive():
            emu.stop()


def _register0(host: str) -> int:
    return int(read_rtde(host, {"output_int_register_0": "INT32"})["output_int_register_0"])  # type: ignore[call-overload]


def _wait_register0(host: str, value: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if _register0(host) == value:
            return True
        time.sleep(0.02)
    return False


def _rst(sock: socket.socket) -> None:
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


# ------------------------------------------------------------------------------ delivery
@pytest.mark.parametrize("port", [30001, 30002, 30003])
def test_a_script_sent_just_before_a_reset_still_runs(robot: Emulator, port: int) -> None:
    for k in range(6):
        n = port * 100 + k
        s = socket.create_connection((robot.host, port), timeout=5)
        time.sleep(0.15)  # the stream has begun: this client's close will be a reset
        s.sendall(f"def salvage_{n}():\n  write_output_integer_register(0, {n})\nend\n".encode())
        _wait_delivered(s)
        _rst(s)
        assert _wait_register0(robot.host, n), f"the script sent before a reset on {port} was lost"


@pytest.mark.parametrize("port", [30001, 30003])
def test_many_programs_then_a_close_without_reading_are_all_answered(
    robot: Emulator, port: int
) -> None:
    # 120 broken programs (~360 KB) at once, then a close with the robot's stream unread: the
    # close is a reset, and what the client's kernel had not sent yet would be gone with it.
    # Each program's bulk is one long comment: the bytes in flight are what matters here, and
    # a comment costs the compiler nothing (370 statements each took the suite 30 s a port)
    listener = PrimaryListener(robot.host)
    try:
        listener.poll(0.2)
        listener.messages.clear()
        body = "  # " + "x" * 2960 + "\n"
        programs = "".join(f"def many_{k}():\n{body}  movej(\nend\n" for k in range(120))
        with socket.create_connection((robot.host, port), timeout=10) as s:
            time.sleep(0.15)  # the stream has begun
            s.sendall(programs.encode())
        deadline = time.monotonic() + 60
        refused: list[primary.PrimaryMessage] = []
        while len(refused) < 120 and time.monotonic() < deadline:
            listener.poll(0.2)
            refused = [
                m for m in listener.messages if isinstance(m, primary.RuntimeExceptionMessage)
            ]
        assert len(refused) == 120, f"{120 - len(refused)} of 120 programs vanished without a word"
    finally:
        listener.close()


def test_connect_send_close_loses_no_script_with_the_arm_moving(robot: Emulator) -> None:
    listener = PrimaryListener(robot.host)
    streams = []
    try:
        for _ in range(3):  # RTDE clients streaming at 500 Hz meanwhile
            streams.append(RtdeClient(robot.host).subscribe(["timestamp", "actual_q"]))
        names = []
        for k in range(45):
            port = (30001, 30002, 30003)[k % 3]
            q = (
                "[0.3, -1.4, 1.4, -1.6, -1.6, 0.0]"
                if k % 2
                else "[-0.3, -1.7, 1.7, -1.6, -1.6, 0.0]"
            )
            names.append(f"csc_{k}")
            with socket.create_connection((robot.host, port), timeout=5) as s:
                s.sendall(f"def csc_{k}():\n  movej({q}, a=1.4, v=1.0)\nend\n".encode())
        deadline = time.monotonic() + 30
        started: set[str] = set()
        while time.monotonic() < deadline and len(started) < len(names):
            for m in listener.poll(0.2):
                if isinstance(m, primary.KeyMessage) and m.title == "PROGRAM_XXX_STARTED":
                    started.add(m.text)
        assert sorted(set(names) - started) == [], "connect-send-close scripts vanished"
    finally:
        listener.close()
        for stream in streams:
            stream.close()
        with socket.create_connection((robot.host, 30003), timeout=5) as s:
            s.sendall(b"stopj(2.0)\n")


# ------------------------------------------------------------------------------ limits, floods
def test_the_gripper_port_holds_its_connection_limit_and_serves_who_is_in(robot: Emulator) -> None:
    limit = PORT_LIMITS["gripper"]
    admitted = [socket.create_connection((robot.host, 63352), timeout=5) for _ in range(limit)]
    try:
        for s in admitted[:: limit // 4]:
            s.sendall(b"GET STA\n")
            assert s.recv(64).startswith(b"STA ")
        over = [socket.create_connection((robot.host, 63352), timeout=5) for _ in range(3)]
        for s in over:
            s.settimeout(5)
            assert s.recv(64) == b"", "a connection over the limit must be closed, cleanly"
            s.close()
        assert robot.dashboard("robotmode") == "Robotmode: RUNNING"  # other ports unaffected
        admitted.pop().close()
        time.sleep(0.2)
        with socket.create_connection((robot.host, 63352), timeout=5) as s:
            s.sendall(b"GET STA\n")
            assert s.recv(64).startswith(b"STA "), "a place freed is given to the next client"
        assert "gripper: connection limit (64) reached" in robot.log()
    finally:
        for s in admitted:
            s.close()


def test_a_script_sent_to_a_full_realtime_port_still_runs(robot: Emulator) -> None:
    listener = PrimaryListener(robot.host)
    full = [socket.create_connection((robot.host, 30003), timeout=5)
            for _ in range(PORT_LIMITS["realtime"] + 2)]  # fmt: skip
    try:
        time.sleep(0.3)
        listener.poll(0.2)
        with socket.create_connection((robot.host, 30003), timeout=5) as s:
            s.sendall(b'def over_the_limit():\n  textmsg("ran")\nend\n')
        m = listener.wait_for(lambda m: "over_the_limit" in getattr(m, "text", ""), 10)
        assert m is not None, "a script sent to a full port vanished"
    finally:
        listener.close()
        for s in full:
            s.close()


# Dashboard commands in the flood (~2 s of the server's work alone, ~15 s on a loaded machine)
FLOOD = 20_000


def test_a_dashboard_flood_does_not_keep_another_client_waiting(robot: Emulator) -> None:
    flood = socket.create_connection((robot.host, 29999), timeout=10)
    try:
        flood.recv(100)
        flood.sendall(b"bogus\n" * FLOOD)  # the replies (~620 KB) are not read for now
        t = time.monotonic()
        assert robot.dashboard("robotmode", timeout=10) == "Robotmode: RUNNING"
        waited = time.monotonic() - t
        assert waited < 5.0, f"another dashboard client waited {waited:.2f} s"
        # the other client was answered while the flood was still being served: at that
        # moment not every reply to the flood can have been sent (a server that served the
        # flood first, or blocked on its unread replies, fails one of these two checks)
        got = b""
        flood.setblocking(False)
        try:
            while chunk := flood.recv(1 << 20):
                got += chunk
        except BlockingIOError:
            pass
        assert got.count(b"\n") < FLOOD, "the whole flood was answered before the other client"
        flood.settimeout(30)
        while got.count(b"\n") < FLOOD:
            chunk = flood.recv(1 << 20)
            assert chunk, "the flooding client lost its connection"
            got += chunk
        assert got.count(b"could not understand: 'bogus'\n") == FLOOD
    finally:
        flood.close()


def test_non_finite_slider_values_are_refused_end_to_end(robot: Emulator) -> None:
    with socket.create_connection((robot.host, 30004), timeout=5) as s:
        buf = bytearray()
        request(s, "V", b"\x00\x02", buf=buf)
        recipe = request(s, "I", b"speed_slider_mask,speed_slider_fraction", buf=buf)[0]
        assert recipe == 1

        def send(fraction: float) -> None:
            s.sendall(packet("U", bytes([recipe]) + struct.pack(">Id", 1, fraction)))
            time.sleep(0.1)

        def fraction() -> float:
            return float(
                read_rtde(robot.host, {"target_speed_fraction": "DOUBLE"})["target_speed_fraction"]
            )  # type: ignore[arg-type]

        send(0.5)
        assert fraction() == 0.5
        for bad in (float("nan"), float("inf"), float("-inf")):
            send(bad)
            assert fraction() == 0.5, f"speed slider took {bad}"
        send(1.0)
        assert fraction() == 1.0


# ------------------------------------------------------------------------------ programs
def _refusal(listener: PrimaryListener, timeout: float = 60.0) -> primary.RuntimeExceptionMessage:
    m = listener.wait_for(lambda m: isinstance(m, primary.RuntimeExceptionMessage), timeout)
    assert m is not None, "no runtime exception: the program vanished without a word"
    listener.messages.remove(m)
    return m  # type: ignore[return-value]


def test_pathological_programs_are_refused_with_line_and_column(robot: Emulator) -> None:
    listener = PrimaryListener(robot.host)
    try:
        listener.poll(0.2)
        listener.messages.clear()
        with socket.create_connection((robot.host, 30002), timeout=10) as s:
            s.sendall(b"def huge():\n" + b"  x = 1\n" * 140_000 + b"end\n")  # over 1 MiB
        m = _refusal(listener)
        assert m.text.startswith("compile_error_program_too_large") and (m.line, m.column) == (1, 1)
        with socket.create_connection((robot.host, 30003), timeout=10) as s:
            s.sendall(b"def big():\n" + b"  x = 1  # a comment\n" * 50_000 + b"end\n")  # 1.05 MB
        assert _refusal(listener).text.startswith("compile_error_program_too_large")
        with socket.create_connection((robot.host, 30001), timeout=10) as s:
            s.sendall(b"def deep():\n" + b"  if True:\n" * 5000 + b"  end\n" * 5000 + b"end\n")
        m = _refusal(listener)
        assert "nesting_too_deep" in m.text and m.line >= 1 and m.column >= 1, m
        with socket.create_connection((robot.host, 30003), timeout=10) as s:
            s.sendall(b"def typo():\n  x = 1\n  y = (x +\n  z = 2\nend\n")
        m = _refusal(listener)
        assert m.line in (3, 4) and m.column >= 1, m
        assert robot.dashboard("programState").startswith("STOPPED")
    finally:
        listener.close()


def test_a_loop_without_sync_ends_in_runtime_too_much_behind_and_a_protective_stop(
    robot: Emulator,
) -> None:
    # changes the robot's safety state: the module's last test on this robot but the exit
    listener = PrimaryListener(robot.host)
    try:
        with socket.create_connection((robot.host, 30003), timeout=10) as s:
            s.sendall(b"def spin():\n  i = 0\n  while i < 1000000:\n    i = i + 1\n  end\nend\n")
        m = _refusal(listener, 20)
        assert m.text == "Runtime too much behind" and (m.line, m.column) == (3, 3), m
        deadline = time.monotonic() + 5
        while robot.dashboard("safetystatus") != "Safetystatus: PROTECTIVE_STOP":
            assert time.monotonic() < deadline, "no protective stop after Runtime too much behind"
            time.sleep(0.05)
        assert robot.dashboard("robotmode") == "Robotmode: RUNNING"
    finally:
        listener.close()


def test_a_loop_without_sync_never_holds_one_tick_long() -> None:
    # a program that never waits runs its slice of each tick (SLICE_INSTRUCTIONS statements)
    # and is suspended there, tick after tick, still running: no tick runs more of it. Counted
    # in the program's own iterations, not in wall time (the suite has no timing assertion;
    # bench/ measures the tick)
    c = Controller(KinematicPlant())
    c.run_for(0.02)
    c.load_script(
        "def spin():\n  i = 0\n  while True:\n    i = i + 1\n"
        "    write_output_integer_register(0, i)\n  end\nend\n"
    )
    counts = []
    for _ in range(20):
        s = c.tick()
        counts.append(c.registers.read_output_int(0))
        assert s.runtime_state is RuntimeState.PLAYING
    steps = [b - a for a, b in zip([0, *counts], counts, strict=False)]
    # three statements an iteration (the loop's test, the sum, the write)
    assert all(0 < n <= -(-SLICE_INSTRUCTIONS // 3) for n in steps), steps


# ------------------------------------------------------------------------------ shutdown
def test_ctrl_c_with_busy_clients_exits_at_once_with_status_0(robot: Emulator) -> None:
    busy: list[socket.socket] = []
    try:
        for port in (30003, 30003, 30013, 30001, 30002, 29999, 63352, 30004):
            busy.append(socket.create_connection((robot.host, port), timeout=5))  # never read
        half = socket.create_connection((robot.host, 29999), timeout=5)
        half.sendall(b"robotmode\n" * 1000)
        half.shutdown(socket.SHUT_WR)  # replies pending, never read
        busy.append(half)
        program = b"def slow_to_compile():\n" + b"  x = [1, 2, 3]\n" * 40_000 + b"end\n"
        busy[0].sendall(program)  # the script worker is compiling it when the signal comes
        time.sleep(0.5)
        code, seconds = robot.stop(signal.SIGINT)
        assert code == 0, robot.log()[-3000:]
        assert seconds < 5.0, f"Ctrl-C took {seconds:.2f} s"  # bench/ measures against 1 s
    finally:
        for s in busy:
            with contextlib.suppress(OSError):
                s.close()


def test_with_few_file_descriptors_limits_shrink_and_service_goes_on(tmp_path: Path) -> None:
    emu = Emulator(ARGS, log_dir=tmp_path, nofile=(256, 256))
    opened: list[socket.socket] = []
    try:
        assert emu.nofile_limits() == (256, 256)
        deadline = time.monotonic() + 5
        while "open-file limit is 256" not in emu.log() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "open-file limit is 256" in emu.log() and "ulimit -n" in emu.log()
        refused = 0
        for _ in range(300):
            s = socket.create_connection((emu.host, 29999), timeout=5)
            opened.append(s)
        for s in opened:
            s.settimeout(5)
            if s.recv(100) == b"":
                refused += 1
        assert refused > 0 and emu.fd_count() < 256
        assert emu.alive()
        for s in opened:
            s.close()
        opened.clear()
        time.sleep(0.3)
        reply = emu.dashboard("shutdown")
        assert reply == "Shutting down"
        code, seconds = emu.wait_exit(10)
        assert code == 0 and seconds < 5.0, (code, seconds, emu.log()[-2000:])
    finally:
        for s in opened:
            s.close()
        if emu.alive():
            emu.stop()
