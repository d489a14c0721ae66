"""Streams over real loopback sockets: what a client sees of the tick-thread fan-out.

The controller is ticked by the test (from its own thread, as the runner does); the asyncio
loop runs in a background thread with real listeners on 127.0.0.1, port 0.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.protocol import rtde
from rtde_emu.server.base import Hub, StreamConnection
from rtde_emu.server.realtime import FIRST_FRAME_TICKS, RealtimeConnection
from rtde_emu.server.rtde import RtdeServerConnection

HEADER = struct.Struct(">HB")


@dataclass
class Served:
    controller: Controller
    hub: Hub
    loop: asyncio.AbstractEventLoop
    ports: dict[str, int]

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.hub.on_tick(self.controller.tick())

    def streams(self) -> tuple[StreamConnection, ...]:
        return self.hub._streams


@pytest.fixture
def served() -> Iterator[Served]:
    c = Controller(KinematicPlant())
    loop = asyncio.new_event_loop()
    hub = Hub(c, loop)
    factories: dict[str, Callable[[], asyncio.Protocol]] = {
        "rtde": lambda: RtdeServerConnection(hub),
        "realtime": lambda: RealtimeConnection(hub),
    }
    servers: dict[str, asyncio.AbstractServer] = {}

    async def bind() -> None:
        for name, factory in factories.items():
            servers[name] = await loop.create_server(factory, "127.0.0.1", 0)

    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    asyncio.run_coroutine_threadsafe(bind(), loop).result(5)
    ports = {n: s.sockets[0].getsockname()[1] for n, s in servers.items()}

    async def shutdown() -> None:
        for s in servers.values():
            s.close()
        hub.close_all()
        for s in servers.values():
            await s.wait_closed()
        while hub.connections:  # every transport closed before the loop stops
            await asyncio.sleep(0.01)

    try:
        yield Served(c, hub, loop, ports)
    finally:
        asyncio.run_coroutine_threadsafe(shutdown(), loop).result(10)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(2)
        loop.close()


def _wait(cond: Callable[[], bool], timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.005)


def _packets(sock: socket.socket, n: int, timeout: float = 5.0) -> list[bytes]:
    """Read ``n`` whole RTDE packets (size-prefixed)."""
    sock.settimeout(timeout)
    buf, out = b"", []
    while len(out) < n:
        while len(buf) >= 3 and len(buf) >= HEADER.unpack_from(buf)[0]:
            size = HEADER.unpack_from(buf)[0]
            out.append(buf[:size])
            buf = buf[size:]
        if len(out) >= n:
            break
        chunk = sock.recv(65536)
        assert chunk, "the server closed the connection"
        buf += chunk
    return out[:n]


def _subscribe(port: int, names: tuple[str, ...]) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    s.sendall(rtde.encode_client_event(rtde.RequestProtocolVersion(version=2)))
    s.sendall(rtde.encode_client_event(rtde.SetupOutputs(frequency=500.0, names=names)))
    s.sendall(rtde.encode_client_event(rtde.Start()))
    replies = _packets(s, 3)
    assert [r[2] for r in replies] == [ord("V"), ord("O"), ord("S")]
    return s


def test_clients_with_one_recipe_receive_identical_packages_for_every_tick(
    served: Served,
) -> None:
    names = ("timestamp", "actual_q", "actual_TCP_pose")
    clients = [_subscribe(served.ports["rtde"], names) for _ in range(3)]
    _wait(lambda: len(served.streams()) == 3)
    served.tick(50)
    got = [_packets(s, 50) for s in clients]
    assert got[0] == got[1] == got[2]
    stamps = [rtde.unpack_data_package(p[3:], ["DOUBLE", "VECTOR6D", "VECTOR6D"], 2)[1][0]
              for p in got[0]]  # fmt: skip
    assert all(abs((b - a) - 0.002) < 1e-9 for a, b in zip(stamps, stamps[1:], strict=False))
    for s in clients:
        s.close()


def test_a_peer_that_vanished_is_never_written_to_again(
    served: Served, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING)
    s = socket.create_connection(("127.0.0.1", served.ports["realtime"]), timeout=5)
    _wait(lambda: len(served.streams()) == 1)
    served.tick(FIRST_FRAME_TICKS + 5)
    s.recv(1220)
    # close with a reset (unread data pending), as a crashed or killed client does
    s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    s.close()
    served.tick(100)
    _wait(lambda: served.streams() == ())
    served.tick(200)
    assert served.streams() == ()
    assert not [r for r in caplog.records if "socket.send() raised exception" in r.getMessage()]


def test_an_unread_realtime_peer_loses_whole_frames_and_then_resumes(served: Served) -> None:
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # fill up quickly
    s.connect(("127.0.0.1", served.ports["realtime"]))
    # this peer's connection, by its address (on a busy machine another process's client may
    # land on this ephemeral port too)
    me = "{}:{}".format(*s.getsockname())
    _wait(lambda: any(c.peer == me for c in served.streams()))
    (conn,) = [c for c in served.streams() if c.peer == me]
    for _ in range(200):
        served.tick(50)
        if conn.dropped > 0:
            break
    assert conn.dropped > 0, "frames were never dropped for the unread peer"
    assert conn in served.streams()  # it keeps its connection
    s.settimeout(0.2)
    data = b""
    try:
        while chunk := s.recv(1 << 20):
            data += chunk
    except TimeoutError:
        pass
    served.tick(20)  # the stream resumes once the peer reads again
    s.settimeout(5)
    while len(data) % 1220 or len(data) < 1220 * 10:
        data += s.recv(1 << 20)
    sizes = {struct.unpack_from(">i", data, k)[0] for k in range(0, len(data), 1220)}
    assert sizes == {1220}  # every message whole, none split or interleaved
    s.close()


def test_connect_send_close_on_the_realtime_port_always_runs_the_script(served: Served) -> None:
    stop = threading.Event()

    def ticker() -> None:
        while not stop.is_set():
            served.tick()
            time.sleep(0.0005)

    t = threading.Thread(target=ticker, daemon=True)
    t.start()
    try:
        for k in range(1, 101):
            with socket.create_connection(("127.0.0.1", served.ports["realtime"])) as s:
                s.sendall(f"write_output_integer_register(0, {k})\n".encode())
            _wait(lambda k=k: served.controller.snapshot().output_int_registers[0] == k)  # type: ignore[misc]
    finally:
        stop.set()
        t.join(2)
