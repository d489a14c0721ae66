"""URScript client sockets on a real controller: a test server on loopback, the tick stepped."""

from __future__ import annotations

import logging
import math
import socket
from collections.abc import Iterator

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.script.builtins import (
    parse_ascii_floats,
    parse_fixed,
    parse_line,
    parse_string,
    parse_var,
)
from rtde_emu.script.builtins.interfaces_sockets import SOCKET_OPEN_MIN_S
from rtde_emu.state import RuntimeState
from tests.support.controller import errors, kinematic, messages, start


@pytest.fixture
def server() -> Iterator[socket.socket]:
    with socket.create_server(("127.0.0.1", 0)) as srv:
        srv.settimeout(5.0)
        yield srv


_running: list[Controller] = []


@pytest.fixture(autouse=True)
def _stop_programs() -> Iterator[None]:
    yield
    while _running:  # a stopped program closes its sockets at the next tick
        c = _running.pop()
        c.stop_program()
        c.run_for(0.01)


def _start(text: str) -> Controller:
    c = kinematic()
    _running.append(c)  # stopped after the test, even if it does not start
    return start(c, text)


def _accept(c: Controller, srv: socket.socket) -> socket.socket:
    c.run_for(0.01)  # the program's connect completes within a few ticks on loopback
    conn, _ = srv.accept()
    conn.settimeout(5.0)
    return conn


def _recv_exactly(conn: socket.socket, n: int) -> bytes:
    out = b""
    while len(out) < n:
        chunk = conn.recv(n - len(out))
        assert chunk, "peer closed"
        out += chunk
    return out


def _port(srv: socket.socket) -> int:
    return int(srv.getsockname()[1])


def test_sends_reach_the_server_byte_for_byte(server: socket.socket) -> None:
    c = _start(
        f'def p():\n  ok = socket_open("127.0.0.1", {_port(server)}, "s")\n  textmsg(ok)\n'
        '  socket_send_string("abc", "s")\n  socket_send_line("line", "s")\n'
        '  socket_send_byte(200, "s")\n  socket_send_int(-2, "s")\n'
        '  socket_set_var("POS", 100, "s")\n  sleep(1)\nend\n'
    )
    conn = _accept(c, server)
    c.run_for(0.02)
    expected = b"abcline\n\xc8\xff\xff\xff\xfeSET POS 100\n"
    assert _recv_exactly(conn, len(expected)) == expected
    assert messages(c) == ["True"]
    conn.close()


def test_reads_parse_what_the_server_sends(server: socket.socket) -> None:
    c = _start(
        f'def p():\n  socket_open("127.0.0.1", {_port(server)})\n'
        "  textmsg(socket_read_ascii_float(3))\n"
        "  textmsg(socket_read_binary_integer(2))\n"
        "  textmsg(socket_read_byte_list(3))\n"
        "  textmsg(socket_read_line())\n"
        '  textmsg(socket_read_string(prefix="<", suffix=">"))\n'
        "  socket_close()\nend\n"
    )
    conn = _accept(c, server)
    c.run_for(0.1)
    assert c.snapshot().runtime_state is RuntimeState.PLAYING  # waiting for data, not blocked
    # arrives in pieces across ticks: the reads wait for whole items
    for piece in (b"junk(1.5, -2,", b" 3e1)", b"\x00\x00\x00\x07\xff\xff\xff\xff", b"\x01\x02\xff"):
        conn.sendall(piece)
        c.run_for(0.01)
    conn.sendall(b"hello\r\nxx<abc>tail")
    c.run_for(0.05)
    assert messages(c) == ["[3, 1.5, -2.0, 30.0]", "[2, 7, -1]", "[3, 1, 2, 255]", "hello", "abc"]
    assert c.snapshot().runtime_state is RuntimeState.STOPPED
    assert conn.recv(16) == b""  # socket_close closed the connection
    conn.close()


def test_reads_time_out_in_ticks_with_the_manual_failure_values(server: socket.socket) -> None:
    c = _start(
        f'def p():\n  socket_open("127.0.0.1", {_port(server)}, "g")\n'
        '  textmsg(socket_read_line("g", timeout=0.5))\n'
        '  textmsg(socket_read_byte_list(2, "g", timeout=0.2))\n'
        '  textmsg(socket_read_ascii_float(2, "g", 0.1))\n'
        '  textmsg(socket_get_var("POS", "g"))\nend\n'
    )
    conn = _accept(c, server)
    c.run_for(0.4)
    assert messages(c) == []
    c.run_for(0.2)
    assert messages(c) == [""]  # 0.5 s timeout: an empty string
    c.run_for(0.3)
    assert messages(c) == ["", "[0, -1, -1]", "[0, nan, nan]"]
    assert _recv_exactly(conn, 8) == b"GET POS\n"
    c.run_for(1.8)
    assert len(messages(c)) == 3  # socket_get_var waits its 2 s
    c.run_for(0.3)
    assert messages(c)[-1] == "0"  # no answer to GET within 2 s
    conn.close()


def test_get_var_skips_other_lines_and_returns_the_int(server: socket.socket) -> None:
    c = _start(
        f'def p():\n  socket_open("127.0.0.1", {_port(server)}, "1")\n'
        '  socket_set_var("POS", 100, "1")\n'
        '  write_output_integer_register(0, socket_get_var("POS", "1"))\nend\n'
    )
    conn = _accept(c, server)
    c.run_for(0.02)
    assert _recv_exactly(conn, 20) == b"SET POS 100\nGET POS\n"
    conn.sendall(b"ack\nPOS 97\n")
    c.run_for(0.05)
    assert c.snapshot().output_int_registers[0] == 97
    assert c.snapshot().runtime_state is RuntimeState.STOPPED
    conn.close()


def test_only_loopback_is_reachable(
    caplog: pytest.LogCaptureFixture, server: socket.socket
) -> None:
    caplog.set_level(logging.WARNING)
    c = _start(
        'def p():\n  textmsg(socket_open("10.1.2.3", 80))\n'
        '  textmsg(socket_open("example.com", 80))\n'
        f'  textmsg(socket_open("localhost", {_port(server)}))\n'
        '  textmsg(socket_send_line("x", "nope"))\nend\n'
    )
    c.run_for(0.05)
    assert messages(c) == ["False", "False", "True", "False"]
    assert "not a loopback address" in caplog.text
    assert "not an IP address" in caplog.text
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


def test_refused_connection_returns_false() -> None:
    with socket.create_server(("127.0.0.1", 0)) as srv:
        port = _port(srv)  # closed again: nothing listens there now
    c = _start(f'def p():\n  textmsg(socket_open("127.0.0.1", {port}))\nend\n')
    c.run_for(0.1)
    assert messages(c) == ["False"]


def test_sockets_close_when_the_program_stops(server: socket.socket) -> None:
    c = _start(
        f'def p():\n  socket_open("127.0.0.1", {_port(server)})\n'
        '  socket_send_string("hi")\n  sleep(10)\nend\n'
    )
    conn = _accept(c, server)
    c.run_for(0.02)
    assert _recv_exactly(conn, 2) == b"hi"
    c.stop_program()
    c.run_for(0.02)
    assert conn.recv(16) == b""
    conn.close()


def test_bad_arguments_stop_the_program_with_an_error() -> None:
    c = _start("def p():\n  socket_read_byte_list(31)\nend\n")
    c.run_for(0.02)
    assert any("1..30" in e for e in errors(c))


# ---- the parsers on real byte sequences: whole, byte by byte, with trailing bytes


CASES = [
    (parse_ascii_floats(2), b"(1.25, -3)", (2, 1.25, -3.0)),
    (parse_fixed(2, 4), b"\x00\x00\x01\x00\x80\x00\x00\x00", (2, 256, -(1 << 31))),
    (parse_fixed(3, 1), b"\x00\x7f\xff", (3, 0, 127, 255)),
    (parse_line, b"POS 12\r\n", "POS 12"),
    (parse_string("[", "]", True), b"[a\\nb]", "a\nb"),
    (parse_var("STA"), b"ack\nSTA 3\n", 3),
]


@pytest.mark.parametrize(("parse", "data", "value"), CASES)
def test_parsers_whole_byte_by_byte_and_with_trailing_bytes(
    parse: object, data: bytes, value: object
) -> None:
    assert callable(parse)
    assert parse(data) == (len(data), value)
    for i in range(len(data)):  # a prefix is never a whole item
        assert parse(data[:i]) is None
    assert parse(data + b"(9)\nmore") == (len(data), value)


def test_bad_ascii_floats_are_consumed_and_fail() -> None:
    used, value = parse_ascii_floats(3)(b"(1, x, 2)rest")
    assert used == 9 and value[0] == 0 and all(math.isnan(v) for v in value[1:])


@given(st.binary(max_size=64))
def test_parsers_never_raise_on_random_bytes(data: bytes) -> None:
    for parse, _, _ in CASES:
        got = parse(data)
        assert got is None or 0 < got[0] <= len(data)


def test_sockets_opened_in_a_row_reach_the_peer_10_ms_apart(server: socket.socket) -> None:
    # UR's client library opens its trajectory, command and reverse sockets in a row and uses
    # the first as soon as the last is up: each socket_open takes controller time
    with socket.create_server(("127.0.0.1", 0)) as second:
        second.settimeout(5.0)
        c = Controller(KinematicPlant())
        _running.append(c)
        c.load_script(
            f'def p():\n  socket_open("127.0.0.1", {_port(server)}, "a")\n'
            f'  socket_open("127.0.0.1", {_port(second)}, "b")\n  textmsg("both")\nend\n'
        )
        server.setblocking(False)
        second.setblocking(False)
        first_at = second_at = None
        for tick in range(20):
            c.tick()
            for srv, at in ((server, "first"), (second, "second")):
                try:
                    srv.accept()[0].close()
                except BlockingIOError:
                    continue
                if at == "first" and first_at is None:
                    first_at = tick
                if at == "second" and second_at is None:
                    second_at = tick
        assert first_at is not None and second_at is not None
        assert (second_at - first_at) * 0.002 >= SOCKET_OPEN_MIN_S
        assert "both" in messages(c)


def test_a_robot_connection_does_not_keep_a_client_from_listening_on_its_local_port(
    server: socket.socket,
) -> None:
    # the robot's connection gets an ephemeral local port; a client of the same machine that
    # later listens there (UR's client library: 50001-50004, SO_REUSEADDR) must be able to
    c = _start(f'def p():\n  socket_open("127.0.0.1", {_port(server)}, "s")\n  sleep(5)\nend\n')
    conn = _accept(c, server)
    local_port = conn.getpeername()[1]  # the robot's side of the connection
    with socket.socket() as listener:
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("0.0.0.0", local_port))
        listener.listen()
    conn.close()


def test_a_loop_whose_reads_never_have_to_wait_is_not_too_much_behind(
    server: socket.socket,
) -> None:
    # UR's External Control main loop reads in a critical section; a driver that sends faster
    # than the control cycle keeps every read from waiting. Each read still counts as waiting:
    # the loop runs on (a slice per cycle) instead of stopping with "Runtime too much behind".
    port = server.getsockname()[1]
    c = _start(
        f'socket_open("127.0.0.1", {port}, "s")\nn = 0\nwhile n < 40000:\n  enter_critical\n'
        '  b = socket_read_byte_list(1, "s", 0)\n  exit_critical\n  n = n + 1\nend\n'
        "write_output_integer_register(0, n)\n"
    )
    conn = _accept(c, server)
    conn.sendall(bytes(50_000))  # far more than the loop reads in one cycle
    c.run_for(3.0)  # 160,000 statements, over the 100,000 a thread may run without waiting
    assert not errors(c)
    assert c.snapshot().output_int_registers[0] == 40000
    conn.close()
