"""The storm: 1,000 sockets opened at once, with figures.

    .venv/bin/python bench/storm.py                 # about 2 minutes
    .venv/bin/python bench/storm.py --sockets 2000 --hold 60

Phase 1 opens ``--sockets`` connections at once, spread over the ten ports; a third stay idle,
a third send a request and never read (RTDE ones start a 500 Hz stream they never read), a
third half-close after it. They are held ``--hold`` seconds, during which well-behaved clients
must be served: the monitor's 10 RTDE clients at 500 Hz (beside a reference streamer), a
dashboard client every 50 ms and a new one every second, a new RTDE client that streams for 3 s,
and the connect-send-close prober on 30001-30003 with the arm moving (tests/fuzz/probes.py).
Each port's connection limit (rtde_emu/server/limits.py) must hold, with a clean close beyond
it, and the process must never run out of descriptors. Phase 2 closes them all: the robot's
connections and descriptors return to what they were. Phase 3 opens ``--sockets`` on the
dashboard alone and, with them open, sends SIGTERM: the exit is timed.
"""

from __future__ import annotations

import argparse
import faulthandler
import signal
import socket
import struct
import time
from collections import Counter

import _root  # noqa: F401 - puts the repository root on sys.path

from rtde_emu.server.limits import PORT_LIMITS
from tests.fuzz.harness import PORT
from tests.fuzz.probes import Run, table
from tests.support.rtde import RtdeClient, read_packets
from tests.support.rtde import packet as rtde_packet

LIMIT_NAME = {
    "dashboard": "dashboard", "primary": "primary", "secondary": "secondary",
    "realtime": "realtime", "rtde": "RTDE", "primary-ro": "primary read-only",
    "secondary-ro": "secondary read-only", "realtime-ro": "realtime read-only",
    "gripper": "gripper", "http": "camera/HTTP",
}  # fmt: skip
REQUEST = {
    "dashboard": b"robotmode\n" * 20,
    "gripper": b"GET POS\n" * 20,
    "http": b"GET /world HTTP/1.1\r\nHost: x\r\n\r\n" * 5,
    "rtde": rtde_packet("V", b"\x00\x02")
    + rtde_packet("O", struct.pack(">d", 500.0) + b"timestamp,actual_q")
    + rtde_packet("S"),
}


def open_many(host: str, ports: list[str], n: int) -> list[tuple[str, socket.socket]]:
    """``n`` non-blocking connects, round robin over ``ports``, as fast as they go."""
    out = []
    for i in range(n):
        port = ports[i % len(ports)]
        s = socket.socket()
        s.setblocking(False)
        try:
            s.connect((host, PORT[port]))
        except BlockingIOError:
            pass
        out.append((port, s))
    return out


def settle(
    socks: list[tuple[str, socket.socket]], timeout: float = 5.0
) -> tuple[Counter[str], Counter[str]]:
    """(admitted, refused) per port: refused = closed by the robot without a byte."""
    admitted: Counter[str] = Counter()
    refused: Counter[str] = Counter()
    deadline = time.monotonic() + timeout
    for port, s in socks:
        s.settimeout(max(0.01, min(0.5, deadline - time.monotonic())))
        try:
            data = s.recv(1, socket.MSG_PEEK)
        except (TimeoutError, BlockingIOError):
            admitted[port] += 1  # open and quiet: admitted (RTDE, gripper, HTTP greet no one)
            continue
        except OSError:
            refused[port] += 1
            continue
        (admitted if data else refused)[port] += 1
    return admitted, refused


def abuse(socks: list[tuple[str, socket.socket]]) -> None:
    for i, (port, s) in enumerate(socks):
        style = i % 3
        if style == 0:
            continue
        try:
            s.setblocking(True)
            s.settimeout(1)
            if port in REQUEST:
                s.sendall(REQUEST[port])
            if style == 2:
                s.shutdown(socket.SHUT_WR)
        except OSError:
            pass


def well_behaved_rtde(host: str, seconds: float = 3.0) -> int:
    """Packages a new RTDE client gets in ``seconds`` while the storm is on."""
    client = RtdeClient(host, timeout=10).subscribe(["timestamp"])
    try:
        n = 0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            n += sum(
                1 for t, _ in read_packets(client.sock, client.buf, 0.2, until=end) if t == ord("U")
            )
        return n
    finally:
        client.close()


def stop_timings(sockets: int) -> list[tuple[str, str, str, str]]:
    """Ctrl-C and the dashboard's ``shutdown``, each on a fresh robot with ``sockets`` open,
    unread streams and a large program compiling: (exit status, seconds) rows."""
    import signal as sig

    from tests.fuzz.harness import Emulator

    rows = []
    for how in ("SIGINT (Ctrl-C)", "dashboard shutdown"):
        emu = Emulator([])
        socks = open_many(emu.host, list(PORT), sockets)
        time.sleep(1.0)
        abuse(socks)
        with socket.create_connection((emu.host, 30003), timeout=10) as s:
            s.sendall(b"def slow():\n" + b"  x = [1, 2, 3]\n" * 40_000 + b"end\n")
        time.sleep(0.5)  # compiling now
        if how.startswith("SIGINT"):
            code, seconds = emu.stop(sig.SIGINT)
            value = f"{code}, {seconds:.3f}"
        else:
            t = time.monotonic()
            reply = emu.dashboard("shutdown")
            replied = time.monotonic() - t
            code, after_reply = emu.wait_exit(10)
            if reply != "Shutting down":
                code = None
            value = f"{code}, {replied + after_reply:.3f} ({after_reply:.3f} after the reply)"
        for _, s2 in socks:
            s2.close()
        rows.append(("8", f"{how} with {sockets} sockets and a compile running: status, s",
                     value, "0, <= 1"))  # fmt: skip
    return rows


def main() -> None:
    faulthandler.register(signal.SIGUSR1)  # kill -USR1 PID: where is it?
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sockets", type=int, default=1000)
    ap.add_argument("--hold", type=float, default=20.0, help="seconds the storm is held")
    a = ap.parse_args()
    run = Run([], clients=10, delivery_period=0.1)
    host = run.host
    print(f"bench/storm.py: emulator on {host} (pid {run.emu.pid})", flush=True)
    run.start_probes()
    fds0 = run.emu.fd_count()
    clients0 = len(run.emu.world()["clients"])

    run.mark("storm: opening")
    t = time.monotonic()
    socks = open_many(host, list(PORT), a.sockets)
    opened_s = time.monotonic() - t
    time.sleep(1.0)
    admitted, refused = settle(socks)  # before the abuse: aiohttp closes half-closed ones
    abuse(socks)
    run.mark("storm: held")
    fds_held = run.emu.fd_count()
    t = time.monotonic()
    try:
        packages: int | str = well_behaved_rtde(host)
    except OSError as exc:
        packages = f"failed after {time.monotonic() - t:.1f} s: {exc}"
    time.sleep(max(0.0, a.hold - 3.0))
    run.mark("storm: closing")
    for _, s in socks:
        s.close()
    time.sleep(3.0)
    fds_after, clients_after = run.emu.fd_count(), len(run.emu.world()["clients"])
    run.mark("after the storm")
    time.sleep(2.0)

    phase3: list[tuple[str, socket.socket]] = []

    def before_stop() -> None:
        phase3.extend(open_many(host, ["dashboard"], a.sockets))
        time.sleep(1.0)

    f = run.finish({"warmup_s": 0.0}, before_stop=before_stop)
    for _, s in phase3:
        s.close()
    over = {p: n for p, n in admitted.items() if n > PORT_LIMITS[LIMIT_NAME[p]]}
    per_port = ", ".join(f"{p} {admitted[p]}/{refused[p]}" for p in PORT)
    rows = [
        ("3", f"{a.sockets} sockets opened in (s)", f"{opened_s:.3f}", "-"),
        ("3", "admitted / closed by the robot, per port", per_port[:200], "limit holds"),
        ("3", "ports over their limit", str(over or "none"), "none"),
        (
            "3",
            "robot's descriptors: before / storm held / after",
            f"{fds0} / {fds_held} / {fds_after}",
            "after = before",
        ),
        ("3", "robot's clients: before / after", f"{clients0} / {clients_after}", "equal"),
        ("3", "a new RTDE client during the storm: packages in 3 s", str(packages)[:80], "~1500"),
        ("8", f"(the SIGTERM row below: with {a.sockets} dashboard sockets open)", "", ""),
    ]
    rows += stop_timings(a.sockets)
    print()
    print(table("bench/storm.py: figures", f, rows))


if __name__ == "__main__":
    main()
