"""The watcher of a fuzz, storm or soak run: a separate process that measures what well-behaved
clients of the robot see while the robot is being abused.

Run as ``python -m tests.fuzz.monitor --host H [--reference R] [--clients N]`` from the
repository root. It keeps, in one ``epoll`` loop of its own process (so the abuse, which runs
elsewhere, does not share its GIL):

* ``--clients`` RTDE protocol-2 clients at 500 Hz on the robot (``timestamp, actual_q,
  actual_qd, robot_mode``): packages, missed timestamps (a gap of n ticks counts n - 1), the
  largest arrival gap, gaps over 6 ms, p99 of |dt - 2 ms|; the worst gaps with the label that
  was active when they happened;
* the same client on a reference streamer (``bench/reference_streamer.c``) when ``--reference``
  is given: what the machine itself allows at that moment;
* one dashboard connection asking ``robotmode`` every 50 ms, and a new dashboard connection
  (connect, greeting, ``robotmode``) every second: reply latencies and failures.

Commands on stdin, one per line: ``mark LABEL`` (what the abuser is doing from now on),
``stats`` (print the figures so far as one JSON line), ``reset`` (start a new window), ``quit``
(or EOF: print the figures and exit).
"""

from __future__ import annotations

import argparse
import collections
import json
import queue
import select
import socket
import struct
import sys
import threading
import time
from dataclasses import dataclass, field

from tests.support.rtde import RtdeClient

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
RECIPE = ("timestamp", "actual_q", "actual_qd", "robot_mode")
TYPES = ["DOUBLE", "VECTOR6D", "VECTOR6D", "INT32"]
TICK_S = 0.002
GAP_LIMIT_S = 0.006
HEADER = struct.Struct(">HB")
TIMESTAMP = struct.Struct(">d")
PING_PERIOD_S = 0.05
NEW_CONNECTION_PERIOD_S = 1.0
WORST = 30


def subscribe(host: str, port: int = RTDE_PORT, timeout: float = 5.0) -> RtdeClient:
    """A started protocol-2 RTDE client at 500 Hz with the monitor's recipe, its socket
    non-blocking (for the epoll loop)."""
    client = RtdeClient(host, port, timeout).subscribe(RECIPE)
    if client.types != TYPES:
        client.close()
        raise ConnectionError(f"unexpected output types {client.types}")
    client.sock.setblocking(False)
    return client


@dataclass
class StreamStats:
    """What the RTDE clients of one server saw."""

    clients: int = 0
    packages: int = 0
    missed: int = 0
    max_gap_ms: float = 0.0
    gaps_over_6ms: int = 0
    closed: int = 0
    jitter: collections.Counter[int] = field(default_factory=collections.Counter)  # 10 us bins
    worst: list[tuple[float, float, str]] = field(default_factory=list)  # (gap ms, t, label)

    def note_gap(self, gap: float, t: float, label: str) -> None:
        self.jitter[int(abs(gap - TICK_S) * 1e5)] += 1
        if gap > self.max_gap_ms / 1e3:
            self.max_gap_ms = gap * 1e3
        if gap > GAP_LIMIT_S:
            self.gaps_over_6ms += 1
            self.worst.append((round(gap * 1e3, 2), round(t, 3), label))
            self.worst.sort(reverse=True)
            del self.worst[WORST:]

    def p99_jitter_ms(self) -> float | None:
        total = sum(self.jitter.values())
        if not total:
            return None
        seen = 0
        for b in sorted(self.jitter):
            seen += self.jitter[b]
            if seen >= 0.99 * total:
                return round(b / 100, 2)
        return None

    def figures(self) -> dict[str, object]:
        return {
            "clients": self.clients,
            "packages": self.packages,
            "missed": self.missed,
            "max_gap_ms": round(self.max_gap_ms, 2),
            "gaps_over_6ms": self.gaps_over_6ms,
            "p99_jitter_ms": self.p99_jitter_ms(),
            "closed": self.closed,
            "worst": self.worst,
        }


@dataclass
class LatencyStats:
    count: int = 0
    failures: int = 0
    values: list[float] = field(default_factory=list)
    worst: list[tuple[float, float, str]] = field(default_factory=list)

    def add(self, seconds: float, t: float, label: str) -> None:
        self.count += 1
        self.values.append(seconds)
        self.worst.append((round(seconds * 1e3, 2), round(t, 3), label))
        self.worst.sort(reverse=True)
        del self.worst[WORST:]

    def figures(self) -> dict[str, object]:
        v = sorted(self.values)
        return {
            "count": self.count,
            "failures": self.failures,
            "max_ms": round(1e3 * v[-1], 2) if v else None,
            "p99_ms": round(1e3 * v[int(0.99 * (len(v) - 1))], 2) if v else None,
            "worst": self.worst,
        }


class _Stream:
    def __init__(self, server: str, host: str, port: int) -> None:
        self.server, self.host, self.port = server, host, port
        self.sock: socket.socket | None = None
        self.buf = b""
        self.last_t: float | None = None
        self.last_ts: float | None = None
        self.retry_at = 0.0


class Monitor:
    def __init__(self, host: str, reference: str | None, clients: int, dashboard: bool) -> None:
        self.t0 = time.monotonic()
        self.label = "start"
        self.lock = threading.Lock()
        self.streams = [_Stream("robot", host, RTDE_PORT) for _ in range(clients)]
        if reference:
            ref_host, _, ref_port = reference.partition(":")
            self.streams.append(_Stream("reference", ref_host, int(ref_port or RTDE_PORT)))
        self.host = host
        self.dashboard = dashboard
        self.reset()
        self.ep = select.epoll()
        self.by_fd: dict[int, _Stream] = {}
        for s in self.streams:
            self._connect(s)

    def reset(self) -> None:
        with self.lock:
            self.stats = {"robot": StreamStats(), "reference": StreamStats()}
            for s in getattr(self, "streams", []):
                s.last_t = s.last_ts = None
            self.ping = LatencyStats()
            self.fresh = LatencyStats()
            self.window_start = time.monotonic()

    def _connect(self, s: _Stream) -> None:
        try:
            client = subscribe(s.host, s.port)
        except OSError:
            s.sock = None
            s.retry_at = time.monotonic() + 0.5
            return
        s.sock = client.sock
        s.buf = bytes(client.buf)  # what came after the start's reply
        s.last_t = s.last_ts = None
        self.by_fd[s.sock.fileno()] = s
        self.ep.register(s.sock.fileno(), select.EPOLLIN)

    def _read(self, s: _Stream) -> None:
        assert s.sock is not None
        try:
            chunk = s.sock.recv(1 << 16)
        except BlockingIOError:
            return
        except OSError:
            chunk = b""
        t = time.monotonic()
        st = self.stats[s.server]
        if not chunk:
            self.ep.unregister(s.sock.fileno())
            del self.by_fd[s.sock.fileno()]
            s.sock.close()
            s.sock = None
            s.retry_at = t + 0.5
            st.closed += 1
            return
        buf = s.buf + chunk
        off = 0
        while len(buf) - off >= 3:
            size, ptype = HEADER.unpack_from(buf, off)
            if size < 3:
                s.buf = b""
                return
            if len(buf) - off < size:
                break
            if ptype == ord("U"):
                ts = TIMESTAMP.unpack_from(buf, off + 4)[0]
                st.packages += 1
                if s.last_t is not None and s.last_ts is not None:
                    st.note_gap(t - s.last_t, t - self.t0, self.label)
                    st.missed += max(round((ts - s.last_ts) / TICK_S) - 1, 0)
                s.last_t, s.last_ts = t, ts
            off += size
        s.buf = buf[off:]

    # ------------------------------------------------------------------ dashboard
    def _pinger(self, stop: threading.Event) -> None:
        sock: socket.socket | None = None
        f = None
        while not stop.is_set():
            try:
                if sock is None:
                    sock = socket.create_connection((self.host, DASHBOARD_PORT), timeout=5)
                    f = sock.makefile("rb")
                    f.readline()
                t = time.monotonic()
                sock.sendall(b"robotmode\n")
                line = f.readline() if f else b""
                if not line.startswith(b"Robotmode"):
                    raise ConnectionError(f"unexpected reply {line!r}")
                with self.lock:
                    self.ping.add(time.monotonic() - t, t - self.t0, self.label)
            except OSError:
                with self.lock:
                    self.ping.failures += 1
                if sock is not None:
                    sock.close()
                sock = None
            stop.wait(PING_PERIOD_S)

    def _fresh(self, stop: threading.Event) -> None:
        while not stop.wait(NEW_CONNECTION_PERIOD_S):
            t = time.monotonic()
            try:
                with socket.create_connection((self.host, DASHBOARD_PORT), timeout=5) as sock:
                    f = sock.makefile("rb")
                    if not f.readline().startswith(b"Connected"):
                        raise ConnectionError("no greeting")
                    sock.sendall(b"robotmode\n")
                    if not f.readline().startswith(b"Robotmode"):
                        raise ConnectionError("no reply")
                with self.lock:
                    self.fresh.add(time.monotonic() - t, t - self.t0, self.label)
            except OSError:
                with self.lock:
                    self.fresh.failures += 1

    def figures(self) -> dict[str, object]:
        with self.lock:
            out: dict[str, object] = {"window_s": round(time.monotonic() - self.window_start, 1)}
            for name, st in self.stats.items():
                st.clients = sum(1 for s in self.streams if s.server == name)
                if st.clients:
                    out[name] = st.figures()
            if self.dashboard:
                out["dashboard_ping"] = self.ping.figures()
                out["dashboard_new_connection"] = self.fresh.figures()
            return out

    def run(self, commands: queue.Queue[str]) -> None:
        stop = threading.Event()
        if self.dashboard:
            for target in (self._pinger, self._fresh):
                threading.Thread(target=target, args=(stop,), daemon=True).start()
        print(json.dumps({"ready": True}), flush=True)
        while True:
            for fd, _ev in self.ep.poll(0.01):
                s = self.by_fd.get(fd)
                if s is not None:
                    self._read(s)
            now = time.monotonic()
            for s in self.streams:
                if s.sock is None and now >= s.retry_at:
                    self._connect(s)
            while not commands.empty():
                cmd = commands.get()
                word, _, arg = cmd.partition(" ")
                if word == "mark":
                    self.label = arg
                elif word == "stats":
                    print(json.dumps(self.figures()), flush=True)
                elif word == "reset":
                    self.reset()
                elif word in ("quit", ""):
                    stop.set()
                    print(json.dumps(self.figures()), flush=True)
                    return


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--host", required=True)
    ap.add_argument("--reference", default=None, help="HOST[:PORT] of a reference streamer")
    ap.add_argument("--clients", type=int, default=1)
    ap.add_argument("--no-dashboard", action="store_true")
    a = ap.parse_args()
    commands: queue.Queue[str] = queue.Queue()

    def read_stdin() -> None:
        for line in sys.stdin:
            commands.put(line.strip())
        commands.put("")

    threading.Thread(target=read_stdin, daemon=True).start()
    Monitor(a.host, a.reference, a.clients, not a.no_dashboard).run(commands)


if __name__ == "__main__":
    main()
