"""A dashboard server (29999) client, as a script talks to it: a command line out, one reply
line back."""

from __future__ import annotations

import socket
import time
from types import TracebackType

from rtde_emu.testing import DASHBOARD_PORT, GREETING


class Dashboard:
    """One dashboard connection. Opening it reads the greeting and raises ``ConnectionError``
    if it is not the dashboard's."""

    def __init__(self, host: str, timeout: float = 10.0, port: int = DASHBOARD_PORT) -> None:
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # a line, then its reply
        self.file = self.sock.makefile("rb")
        self.greeting = self.file.readline()
        if self.greeting != GREETING + b"\n":
            self.close()
            raise ConnectionError(f"not the dashboard's greeting: {self.greeting!r}")

    def raw(self, line: str) -> bytes:
        """Send ``line``; the reply line as it came, newline and all (b"" once closed)."""
        self.sock.sendall(line.encode() + b"\n")
        return self.file.readline()

    def ask(self, line: str) -> str:
        """Send ``line``; the reply line without its newline."""
        return self.raw(line).decode(errors="replace").rstrip("\n")

    def wait_for(self, line: str, want: str, timeout: float = 10.0) -> None:
        """Ask ``line`` every 50 ms until the reply is ``want``; ``TimeoutError`` with the last
        reply if it is not within ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while (got := self.ask(line)) != want:
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{line!r}: still {got!r} after {timeout:g} s, not {want!r}")
            time.sleep(0.05)

    def close(self) -> None:
        self.file.close()
        self.sock.close()

    def __enter__(self) -> Dashboard:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def ask(host: str, *commands: str, timeout: float = 10.0) -> list[str]:
    """The replies to ``commands``, one line each, on one new connection."""
    with Dashboard(host, timeout) as db:
        return [db.ask(c) for c in commands]
