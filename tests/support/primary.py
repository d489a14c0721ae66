"""A primary interface (30001) client that collects what the robot says."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

from rtde_emu.protocol import primary


class PrimaryListener:
    """A 30001 connection that collects the robot messages (text, key, error code, runtime
    exception, safety mode, ...); with ``states=True`` the 10 Hz robot-state messages too."""

    def __init__(self, host: str, port: int = 30001, *, states: bool = False) -> None:
        self.sock = socket.create_connection((host, port), timeout=5)
        self.parser = primary.PrimaryParser()
        self.states = states
        self.messages: list[primary.PrimaryMessage] = []
        self._next = 0  # where next() goes on in messages

    def send(self, text: bytes) -> None:
        """Send script text (30001 runs it as the secondary port does)."""
        self.sock.sendall(text)

    def poll(self, seconds: float) -> list[primary.PrimaryMessage]:
        """Read for ``seconds``; the messages that arrived (also added to :attr:`messages`)."""
        deadline = time.monotonic() + seconds
        new: list[primary.PrimaryMessage] = []
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.sock.settimeout(left)
            try:
                chunk = self.sock.recv(1 << 16)
            except TimeoutError:
                break
            if not chunk:
                raise ConnectionError("primary connection closed")
            self.parser.receive_data(chunk)
            while True:
                ev = self.parser.next_event()
                if isinstance(ev, primary.Signal):
                    break
                if self.states or not isinstance(
                    ev, (primary.RobotStateMessage, primary.VersionMessage)
                ):
                    new.append(ev)
        self.messages += new
        return new

    def wait_for(
        self, predicate: Callable[[primary.PrimaryMessage], bool], timeout: float
    ) -> primary.PrimaryMessage | None:
        """The first message, collected already or arriving within ``timeout`` seconds, that
        ``predicate`` holds for; None if there is none."""
        deadline = time.monotonic() + timeout
        for m in self.messages:
            if predicate(m):
                return m
        while time.monotonic() < deadline:
            for m in self.poll(min(0.1, max(0.0, deadline - time.monotonic()))):
                if predicate(m):
                    return m
        return None

    def next(
        self, predicate: Callable[[primary.PrimaryMessage], bool], timeout: float = 10.0
    ) -> primary.PrimaryMessage | None:
        """The first message after the one ``next`` returned last (of all, the first time)
        that ``predicate`` holds for, within ``timeout`` seconds; None if there is none. For
        what happens in order: a fault, then its release."""
        deadline = time.monotonic() + timeout
        while True:
            while self._next < len(self.messages):
                m = self.messages[self._next]
                self._next += 1
                if predicate(m):
                    return m
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.poll(min(0.1, left))

    def close(self) -> None:
        self.sock.close()
