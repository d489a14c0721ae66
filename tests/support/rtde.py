"""A small RTDE (30004) client written from the protocol, and the packet framing under it.

A packet is ``size:uint16, type:uint8, payload`` (big-endian, size counts the header). The
client asks for a protocol version (``V``), sets up an output recipe (``O``), starts (``S``) and
reads data packages (``U``); requests skip the packets that come between (data packages, text
messages). Functions on a bare socket (:func:`packet`, :func:`read_packets`, :func:`request`)
serve the fuzz, which sends what no client would.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import time
from collections.abc import Iterator, Sequence
from typing import Self

RTDE_PORT = 30004
HEADER = struct.Struct(">HB")
FORMAT = {"INT32": "i", "UINT32": "I", "UINT64": "Q", "DOUBLE": "d", "VECTOR6D": "6d",
          "VECTOR3D": "3d", "VECTOR6INT32": "6i", "VECTOR6UINT32": "6I", "UINT8": "B",
          "BOOL": "?"}  # fmt: skip
"""struct format of each RTDE type (vectors come as tuples)."""


def packet(kind: str | int, payload: bytes = b"") -> bytes:
    """One packet of type ``kind`` (a letter or its code)."""
    ptype = ord(kind) if isinstance(kind, str) else kind
    return HEADER.pack(HEADER.size + len(payload), ptype) + payload


def _take(buf: bytearray) -> tuple[int, bytes] | None:
    """The first whole packet in ``buf`` (removed from it); None if there is none yet, or if
    its size is below the header's (the fuzz sends such; nothing after it can be framed)."""
    if len(buf) < HEADER.size:
        return None
    size, ptype = HEADER.unpack_from(buf)
    if size < HEADER.size or len(buf) < size:
        return None
    body = bytes(buf[HEADER.size : size])
    del buf[:size]
    return ptype, body


def read_packets(
    sock: socket.socket, buf: bytearray, timeout: float, until: float | None = None
) -> Iterator[tuple[int, bytes]]:
    """Packets from ``sock`` (``buf`` keeps what is read past the last one) until ``timeout``
    passes without one, EOF, or the monotonic clock reaches ``until`` (a stream never pauses:
    give it an end)."""
    sock.settimeout(timeout)
    while until is None or time.monotonic() < until:
        while (got := _take(buf)) is not None:
            yield got
        try:
            chunk = sock.recv(65536)
        except TimeoutError:
            return
        if not chunk:
            return
        buf += chunk


def request(
    sock: socket.socket,
    kind: str,
    payload: bytes = b"",
    *,
    buf: bytearray | None = None,
    timeout: float = 5.0,
) -> bytes:
    """Send one request and return its reply's body, skipping the packets before it. ``buf``
    keeps what is read past the reply (None: it is dropped, which is safe before ``S``).

    ``ConnectionError`` if the robot closes the connection first, ``TimeoutError`` if no reply
    comes within ``timeout`` seconds. The socket's own timeout is left as it was."""
    buf = bytearray() if buf is None else buf
    sock.sendall(packet(kind, payload))
    deadline = time.monotonic() + timeout
    before = sock.gettimeout()
    try:
        while True:
            while (got := _take(buf)) is not None:
                if got[0] == ord(kind):
                    return got[1]
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no reply to RTDE {kind!r} in {timeout:g} s")
            sock.settimeout(left)
            try:
                chunk = sock.recv(65536)
            except TimeoutError:
                continue
            if not chunk:
                raise ConnectionError(f"the robot closed the connection before its {kind!r} reply")
            buf += chunk
    finally:
        sock.settimeout(before)


class RtdeClient:
    """One RTDE connection: :meth:`handshake`, :meth:`setup_outputs`, :meth:`start` (the three:
    :meth:`subscribe`), then :meth:`data` (or :meth:`next_packet` for the raw packets)::

        client = RtdeClient(host).subscribe(["timestamp", "actual_q"])
        q = client.data()["actual_q"]
    """

    def __init__(self, host: str, port: int = RTDE_PORT, timeout: float = 5.0) -> None:
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buf = bytearray()  # read past the last packet taken
        self.version = 1
        self.names: list[str] = []
        self.types: list[str] = []
        self._format: struct.Struct | None = None

    def request(self, kind: str, payload: bytes = b"", timeout: float = 5.0) -> bytes:
        """:func:`request` on this connection (what is read past the reply is kept)."""
        return request(self.sock, kind, payload, buf=self.buf, timeout=timeout)

    def handshake(self, version: int = 2) -> None:
        """Ask for protocol ``version``; ``ConnectionError`` if the robot refuses it."""
        if self.request("V", struct.pack(">H", version)) != b"\x01":
            raise ConnectionError(f"RTDE protocol {version} refused")
        self.version = version

    def setup_outputs(self, names: Sequence[str], frequency: float = 500.0) -> list[str]:
        """Set up the output recipe (protocol 2: at ``frequency`` Hz); the types the robot gave.

        ``ConnectionError`` if it named one of them ``NOT_FOUND``."""
        head = struct.pack(">d", frequency) if self.version >= 2 else b""
        reply = self.request("O", head + ",".join(names).encode())
        types = (reply[1:] if self.version >= 2 else reply).decode().split(",")
        if "NOT_FOUND" in types or len(types) != len(names):
            raise ConnectionError(f"output recipe {list(names)} refused: {types}")
        self.names, self.types = list(names), types
        recipe_id = "B" if self.version >= 2 else ""
        self._format = struct.Struct(">" + recipe_id + "".join(FORMAT[t] for t in types))
        return types

    def start(self) -> None:
        """Start the data packages; ``ConnectionError`` if the robot refuses."""
        if self.request("S") != b"\x01":
            raise ConnectionError("RTDE start refused")

    def next_packet(self) -> tuple[int, bytes]:
        """The next packet (type, body), waiting as long as the socket's timeout lets it;
        ``ConnectionError`` once the robot closes the connection."""
        while (got := _take(self.buf)) is None:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("the robot closed the RTDE connection")
            self.buf += chunk
        return got

    def decode(self, body: bytes) -> dict[str, object]:
        """A data package's body as {name: value} (vectors as tuples) by the output recipe."""
        assert self._format is not None, "no output recipe set up"
        flat = list(self._format.unpack(body))[1 if self.version >= 2 else 0 :]
        out: dict[str, object] = {}
        for name, t in zip(self.names, self.types, strict=True):
            n = int(FORMAT[t][:-1] or 1)  # "6d": six values
            out[name] = tuple(flat[:n]) if n > 1 else flat[0]
            del flat[:n]
        return out

    def data(self, timeout: float = 5.0) -> dict[str, object]:
        """The next data package, decoded; ``TimeoutError`` if none comes within ``timeout``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                ptype, body = self.next_packet()
            except TimeoutError:
                break
            if ptype == ord("U"):
                return self.decode(body)
        raise TimeoutError(f"no RTDE data package in {timeout:g} s")

    def subscribe(self, names: Sequence[str], frequency: float = 500.0, version: int = 2) -> Self:
        """:meth:`handshake`, :meth:`setup_outputs` of ``names`` at ``frequency`` Hz (protocol
        1: the robot's rate), :meth:`start`; this client, started (closed if any step fails)."""
        with contextlib.ExitStack() as on_failure:
            on_failure.callback(self.close)
            self.handshake(version)
            self.setup_outputs(names, frequency)
            self.start()
            on_failure.pop_all()
        return self

    def close(self) -> None:
        self.sock.close()


def read_once(host: str, names: Sequence[str], timeout: float = 5.0) -> dict[str, object]:
    """One data package of ``names`` from a new protocol-2 connection, as {name: value}."""
    client = RtdeClient(host, timeout=timeout).subscribe(names)
    try:
        return client.data(timeout)
    finally:
        client.close()
