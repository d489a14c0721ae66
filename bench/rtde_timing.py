#!/usr/bin/env python3
"""RTDE timing benchmark: how regularly N clients receive 500 Hz data while the arm moves.

Run from the repository root::

    .venv/bin/python bench/rtde_timing.py [--clients 10] [--seconds 10] [--host 127.0.0.1]

If nothing answers RTDE on ``--host``, the script starts an emulator itself on 127.0.0.250 and
stops it at the end. See bench/README.md for how to read the figures.

What it does:
1. subscribes ``--clients`` RTDE protocol-2 clients at 500 Hz, each in its own thread, to
   ``timestamp, actual_q, actual_qd, robot_mode``; they read with a proper stream buffer
   (nothing is thrown away);
2. subscribes one URBasic-style protocol-1 client (the conformance client of the e2e tests:
   single ``recv(16384)`` per wake-up, partial packets discarded);
3. sends a never-ending two-point movej loop over 30003 (that socket is never read, as URBasic);
4. measures for ``--seconds``: per client, the wall-clock inter-arrival time of data packages
   (p50 / p99 / max, ms) and the timestamps missing from the 2 ms grid; for the emulator process,
   the CPU time used over the window as a percentage of one core (from /proc/<pid>/stat).
"""

from __future__ import annotations

import argparse
import os
import socket
import struct
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from _root import ROOT

from tests.e2e.urbasic_client import UrbasicRtde
from tests.support.launcher import launch, stop_process
from tests.support.rtde import RtdeClient

RTDE_PORT = 30004
REALTIME_PORT = 30003
OWN_HOST = "127.0.0.250"
TICK_S = 0.002
RECIPE = ("timestamp", "actual_q", "actual_qd", "robot_mode")
RECIPE_FORMAT = ">B d 6d 6d i".replace(" ", "")  # recipe id, then the values

HOME = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
AWAY = [0.8, -1.2708, 1.2708, -1.5708, -1.5708, 0.5]
LOOP_PROGRAM = (
    "def loop():\n"
    "  while True:\n"
    f"    movej({AWAY}, a=1.4, v=1.05)\n"
    f"    movej({HOME}, a=1.4, v=1.05)\n"
    "  end\n"
    "end\n"
)


# ---------------------------------------------------------------------------------------------
# Protocol-2 RTDE subscribers (the test kit's client), one thread each
# ---------------------------------------------------------------------------------------------


@dataclass
class Samples:
    arrivals: list[float] = field(default_factory=list)  # time.monotonic() per package
    timestamps: list[float] = field(default_factory=list)  # RTDE timestamp per package


class V2Client(threading.Thread):
    """RTDE protocol 2 at 500 Hz; records arrival time and timestamp of every package."""

    def __init__(self, host: str, index: int) -> None:
        super().__init__(name=f"rtde-v2-{index}", daemon=True)
        self.host = host
        self.samples = Samples()
        self.recording = threading.Event()
        self.ready = threading.Event()
        self.stop = threading.Event()
        self.error: BaseException | None = None
        self.rtde = RtdeClient(host, RTDE_PORT, timeout=2.0)

    def setup(self) -> None:
        self.rtde.handshake(2)
        types = self.rtde.setup_outputs(RECIPE)
        if types != ["DOUBLE", "VECTOR6D", "VECTOR6D", "INT32"]:
            raise RuntimeError(f"unexpected output types {types!r}")
        self.rtde.start()

    def run(self) -> None:
        try:
            self.setup()
            self.ready.set()
            size_expected = struct.calcsize(RECIPE_FORMAT)
            self.rtde.sock.settimeout(1.0)
            while not self.stop.is_set():
                kind, body = self.rtde.next_packet()
                now = time.monotonic()
                if kind != ord("U") or len(body) != size_expected:
                    continue
                if self.recording.is_set():
                    self.samples.arrivals.append(now)
                    self.samples.timestamps.append(struct.unpack_from(">d", body, 1)[0])
        except BaseException as exc:  # report, do not kill the benchmark
            if not self.stop.is_set():
                self.error = exc
            self.ready.set()

    def close(self) -> None:
        self.stop.set()
        try:
            self.rtde.close()
        except OSError:
            pass


# ---------------------------------------------------------------------------------------------
# Emulator process
# ---------------------------------------------------------------------------------------------


def answers(host: str) -> bool:
    try:
        with socket.create_connection((host, RTDE_PORT), timeout=0.5):
            return True
    except OSError:
        return False


def find_emulator_pid(host: str) -> int | None:
    """The pid of a running ``rtde_emu`` serving ``host`` (by its command line), if any."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in argv if a]
        if not any("rtde_emu" in a or "rtde-emu" in a for a in args):
            continue
        served = args[args.index("--host") + 1] if "--host" in args[:-1] else "127.0.0.1"
        if served == host:
            return int(entry.name)
    return None


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (all its threads), in seconds."""
    stat = Path(f"/proc/{pid}/stat").read_text()
    fields = stat[stat.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------


@dataclass
class Figures:
    packages: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    missed: int
    off_grid: int


def figures(arrivals: list[float], timestamps: list[float]) -> Figures:
    if len(arrivals) < 2:
        return Figures(len(arrivals), float("nan"), float("nan"), float("nan"), 0, 0)
    gaps_ms = np.diff(np.array(arrivals)) * 1e3
    steps = np.diff(np.array(timestamps)) / TICK_S
    whole = np.rint(steps)
    off_grid = int(np.count_nonzero(np.abs(steps - whole) * TICK_S > 1e-9))
    missed = int(np.sum(np.maximum(whole - 1, 0)))
    return Figures(
        packages=len(arrivals),
        p50_ms=float(np.percentile(gaps_ms, 50)),
        p99_ms=float(np.percentile(gaps_ms, 99)),
        max_ms=float(gaps_ms.max()),
        missed=missed,
        off_grid=off_grid,
    )


def row(name: str, f: Figures) -> str:
    return (
        f"{name:<14} {f.packages:>8} {f.p50_ms:>8.3f} {f.p99_ms:>8.3f} {f.max_ms:>8.3f}"
        f" {f.missed:>8} {f.off_grid:>8}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=10, help="protocol-2 RTDE clients (default 10)")
    ap.add_argument("--seconds", type=float, default=10.0, help="measurement window (default 10)")
    ap.add_argument("--host", default="127.0.0.1", help="emulator address (default 127.0.0.1)")
    ap.add_argument("--pid", type=int, default=None, help="emulator pid for the CPU figure")
    args = ap.parse_args()

    proc: subprocess.Popen[bytes] | None = None
    host = args.host
    if not answers(host):
        print(f"no RTDE server on {host}; starting an emulator on {OWN_HOST}")
        host = OWN_HOST
        proc = launch(host, cwd=ROOT, timeout=30.0)
    pid = args.pid or (proc.pid if proc else find_emulator_pid(host))

    clients: list[V2Client] = []
    urbasic: UrbasicRtde | None = None
    rt: socket.socket | None = None
    try:
        clients = [V2Client(host, i) for i in range(args.clients)]
        for c in clients:
            c.start()
        for c in clients:
            c.ready.wait(5.0)
            if c.error is not None:
                raise SystemExit(f"{c.name}: {c.error!r}")
        urbasic = UrbasicRtde(host)
        urbasic.connect()

        rt = socket.create_connection((host, REALTIME_PORT), timeout=2.0)
        rt.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        rt.sendall(LOOP_PROGRAM.encode())
        time.sleep(0.5)  # let the loop start moving

        print(f"measuring {args.seconds:g} s: {args.clients} v2 clients + 1 URBasic v1 client")
        v1_start = urbasic.package_count
        cpu0 = cpu_seconds(pid) if pid else None
        wall0 = time.monotonic()
        for c in clients:
            c.recording.set()
        time.sleep(args.seconds)
        for c in clients:
            c.recording.clear()
        wall = time.monotonic() - wall0
        cpu1 = cpu_seconds(pid) if pid else None
        v1_count = urbasic.package_count - v1_start
        with urbasic._lock:  # a consistent copy of what the receive thread recorded
            n = min(v1_count, len(urbasic.arrivals))
            v1_arrivals = list(urbasic.arrivals)[-n:] if n else []
            v1_stamps = list(urbasic.timestamps)[-n:] if n else []
        v1_discarded = urbasic.discarded_reads
        moving = urbasic.packages_since(v1_start)
        peak_qd = max((max(abs(v) for v in p["actual_qd"]) for p in moving), default=0.0)

        heads = ("packages", "p50 ms", "p99 ms", "max ms", "missed", "offgrid")
        print(f"\n{'client':<14} " + " ".join(f"{h:>8}" for h in heads))
        per_client: list[Figures] = []
        for c in clients:
            if c.error is not None:
                print(f"{c.name:<14} failed: {c.error!r}")
                continue
            f = figures(c.samples.arrivals, c.samples.timestamps)
            per_client.append(f)
            print(row(c.name, f))
        pooled_gaps = np.concatenate(
            [
                np.diff(np.array(c.samples.arrivals)) * 1e3
                for c in clients
                if len(c.samples.arrivals) > 1
            ]
            or [np.array([np.nan])]
        )
        total = sum(f.packages for f in per_client)
        missed = sum(f.missed for f in per_client)
        off = sum(f.off_grid for f in per_client)
        print(
            f"{'all v2':<14} {total:>8} {np.percentile(pooled_gaps, 50):>8.3f}"
            f" {np.percentile(pooled_gaps, 99):>8.3f} {np.max(pooled_gaps):>8.3f}"
            f" {missed:>8} {off:>8}"
        )
        print(row("urbasic v1", figures(v1_arrivals, v1_stamps)))
        print(
            f"\nURBasic v1: {urbasic.lost_rtde_events} 'Lost some RTDE' events since it connected, "
            f"{v1_discarded} reads ended in a partial packet it threw away"
        )
        print(f"arm motion: peak |actual_qd| {peak_qd:.3f} rad/s (0: the loop never ran)")
        expected = round(wall / TICK_S)
        print(f"expected per client in {wall:.2f} s at 500 Hz: about {expected} packages")
        if cpu0 is not None and cpu1 is not None:
            print(f"emulator pid {pid}: CPU {100.0 * (cpu1 - cpu0) / wall:.1f} % of one core")
        else:
            print("emulator CPU: unknown (pass --pid)")
    finally:
        if rt is not None:
            try:
                rt.sendall(b"stopj(2.0)\n")
            except OSError:
                pass
            rt.close()
        for c in clients:
            c.close()
        if urbasic is not None:
            urbasic.close()
        if proc is not None:
            stop_process(proc)


if __name__ == "__main__":
    main()
