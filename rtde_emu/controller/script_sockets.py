"""Outbound TCP sockets of URScript programs (``socket_open`` and friends).

Theory of operation
-------------------
A URScript program may open named client sockets (``socket_open(address, port, name)``);
the builtins in ``rtde_emu.script.builtins`` reach them through the ``RobotApi`` socket
methods, which :class:`ScriptSockets` implements for the controller. Everything here runs
inside the 2 ms tick, so nothing may block:

* **Connect** is non-blocking. :meth:`ScriptSockets.open` starts it and
  :meth:`ScriptSockets.status` reports ``"connecting"``, ``"open"`` or ``"closed"``; the
  ``socket_open`` builtin yields ticks until it is open or failed, or until its 2 s timeout.
* **Receive** is non-blocking: :meth:`ScriptSockets.peek` moves whatever the OS holds into the
  socket's receive buffer and returns the buffer; the read builtins parse it (in script/,
  pure code), :meth:`ScriptSockets.consume` drops what they used, and they yield ticks while
  what they need has not arrived.
* **Send** is non-blocking: what the OS does not take at once is queued and flushed on the
  next send, peek or :meth:`ScriptSockets.poll` (called once per tick).
* **Loopback only (the emulator's rule).** Connections go to 127.0.0.0/8 and ::1 (and the
  name ``localhost``, taken as 127.0.0.1 without a DNS lookup). Any other address makes
  ``socket_open`` return False and logs the reason: an emulated program never reaches the
  network. When the emulator listens on one loopback address other than 127.0.0.1 (several
  robots on one machine), ``127.0.0.1`` and ``localhost`` mean the robot itself, as on a
  real controller: they are sent to ``own_host``, so the Robotiq preamble's
  ``socket_open("127.0.0.1", 63352, "1")`` reaches this robot's gripper server.
* Opening a name that is already open closes the old socket first. All sockets close when
  the program stops (:meth:`ScriptSockets.close_all`), as on the robot.
"""

from __future__ import annotations

import errno
import ipaddress
import logging
import select
import socket

log = logging.getLogger(__name__)

MAX_SOCKETS = 32
"""Open sockets a program may hold at once."""
MAX_BUFFER = 1 << 20
"""Received bytes kept per socket (older bytes are dropped beyond this)."""

_IN_PROGRESS = {errno.EINPROGRESS, errno.EWOULDBLOCK, errno.EALREADY}


class _Conn:
    __slots__ = ("sock", "state", "rx", "tx")

    def __init__(self, sock: socket.socket, state: str) -> None:
        self.sock = sock
        self.state = state  # "connecting", "open" or "closed"
        self.rx = bytearray()
        self.tx = bytearray()


def client_socket(family: int) -> socket.socket:
    """A TCP socket for a connection the robot makes (URScript sockets, Modbus, the External
    Control fetch), with ``SO_REUSEADDR``.

    On a real cell the controller is another host. Here it shares the machine's port space
    with its clients, and its connection's local port is an ephemeral one, which may be a port
    a client will listen on later (Linux hands out 32768-60999, UR's client library listens on
    50001-50004). Without ``SO_REUSEADDR`` on both sides that client's ``bind`` then fails for
    as long as the robot's connection lasts (seen: UR's suite unable to bind 50004 for 3 min);
    with it, the bind succeeds and both work.
    """
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    return sock


def resolve_loopback(address: str, own_host: str | None) -> tuple[str, int] | str:
    """``(host, family)`` to connect to, or the reason the address is refused."""
    name = address.strip()
    if name.lower() == "localhost":
        name = "127.0.0.1"
    try:
        ip = ipaddress.ip_address(name.strip("[]"))
    except ValueError:
        return f"{address!r} is not an IP address (the emulator does not resolve names)"
    if not ip.is_loopback:
        return f"{address} is not a loopback address (only 127.0.0.0/8 and ::1 are reachable)"
    if str(ip) == "127.0.0.1" and own_host:
        try:
            own = ipaddress.ip_address(own_host)
        except ValueError:
            own = None
        if own is not None and own.is_loopback and own.version == 4:
            return (str(own), socket.AF_INET)
    return (str(ip), socket.AF_INET6 if ip.version == 6 else socket.AF_INET)


class ScriptSockets:
    """The named client sockets of the running program."""

    def __init__(self, own_host: str | None = None) -> None:
        self.own_host = own_host
        self._conns: dict[str, _Conn] = {}

    def __len__(self) -> int:
        return len(self._conns)

    # ---- connect / close
    def open(self, address: str, port: int, name: str) -> None:
        """Start connecting ``name`` to ``address:port`` (see :meth:`status`)."""
        self.close(name)
        target = resolve_loopback(address, self.own_host)
        if isinstance(target, str):
            log.warning("socket_open(%r, %d, %r) refused: %s", address, port, name, target)
            return
        if not 0 < port < 65536:
            log.warning("socket_open(%r, %d, %r) refused: bad port", address, port, name)
            return
        if len(self._conns) >= MAX_SOCKETS:
            log.warning("socket_open(%r, %d, %r) refused: %d sockets open", address, port, name,
                        MAX_SOCKETS)  # fmt: skip
            return
        host, family = target
        sock = client_socket(family)
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        err = sock.connect_ex((host, port))
        if err == 0:
            self._conns[name] = _Conn(sock, "open")
        elif err in _IN_PROGRESS:
            self._conns[name] = _Conn(sock, "connecting")
        else:
            sock.close()
            why = errno.errorcode.get(err, err)
            log.warning("socket_open(%r, %d, %r) failed: %s", address, port, name, why)

    def status(self, name: str) -> str:
        """``"connecting"``, ``"open"`` or ``"closed"`` (also for unknown names)."""
        conn = self._conns.get(name)
        if conn is None:
            return "closed"
        if conn.state == "connecting":
            _, writable, _ = select.select([], [conn.sock], [], 0)
            if writable:
                err = conn.sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
                if err == 0:
                    conn.state = "open"
                else:
                    why = errno.errorcode.get(err, err)
                    log.warning("socket %r: connect failed: %s", name, why)
                    self.close(name)
                    return "closed"
        return conn.state

    def close(self, name: str) -> None:
        conn = self._conns.pop(name, None)
        if conn is not None:
            self._flush(conn)
            conn.sock.close()

    def close_all(self) -> None:
        for name in list(self._conns):
            self.close(name)

    # ---- data
    def send(self, name: str, data: bytes) -> bool:
        """Queue ``data`` on an open socket; False when ``name`` is not open."""
        conn = self._open(name)
        if conn is None:
            return False
        conn.tx += data
        self._flush(conn)
        return conn.state == "open"

    def peek(self, name: str) -> bytes | None:
        """Bytes received and not yet consumed (after a non-blocking read); None if not open.

        A socket whose peer has closed stays readable until its buffer is consumed.
        """
        conn = self._conns.get(name)
        if conn is None or conn.state == "connecting" and self.status(name) != "open":
            return None
        self._flush(conn)
        while conn.state == "open":
            try:
                chunk = conn.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                log.info("socket %r: %s", name, exc)
                conn.state = "eof"
                break
            if not chunk:
                conn.state = "eof"
                break
            conn.rx += chunk
            if len(conn.rx) > MAX_BUFFER:
                del conn.rx[: len(conn.rx) - MAX_BUFFER]
        if conn.state == "eof" and not conn.rx:
            return None
        return bytes(conn.rx)

    def consume(self, name: str, n: int) -> None:
        conn = self._conns.get(name)
        if conn is not None:
            del conn.rx[:n]

    def poll(self) -> None:
        """Once per tick: flush queued output."""
        for conn in self._conns.values():
            if conn.tx:
                self._flush(conn)

    def _open(self, name: str) -> _Conn | None:
        conn = self._conns.get(name)
        if conn is None or self.status(name) != "open":
            return None
        return conn

    @staticmethod
    def _flush(conn: _Conn) -> None:
        if not conn.tx or conn.state != "open":
            return
        try:
            sent = conn.sock.send(conn.tx)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            conn.state = "eof"
            conn.tx.clear()
            return
        del conn.tx[:sent]
