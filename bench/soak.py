"""The soak: ten minutes of clients coming and going, with figures.

    .venv/bin/python bench/soak.py                  # 10 minutes (and about 1 more)
    .venv/bin/python bench/soak.py --minutes 2

Every second a new batch of clients: an RTDE client that sets up a recipe, streams for 0.5-3 s
and leaves (some pause first, some reset), a dashboard client with a few queries and ``quit``, a
30003 and a 30001 client that read a while and close, a gripper client, a ``GET /world``, and
every fifth second a camera frame. Beside them (tests/fuzz/probes.py) the monitor's 10 RTDE
clients at 500 Hz with a reference streamer, the dashboard probes, and a program sent with
connect-send-close every second with the arm moving. Memory is sampled every second; its growth
is taken from the end of the first minute (the warm-up: caches, the camera worker) to the end.
At the end: figures 2-6 and 8, and the robot's clients must be the probes' alone again.
"""

from __future__ import annotations

import argparse
import faulthandler
import random
import signal
import socket
import struct
import threading
import time
import urllib.request

import _root  # noqa: F401 - puts the repository root on sys.path

from tests.fuzz.probes import Run, table
from tests.support.dashboard import Dashboard
from tests.support.rtde import read_packets, request

RECIPES = [b"timestamp,actual_q", b"timestamp,robot_mode,safety_mode,runtime_state",
           b"actual_TCP_pose,actual_qd,output_int_register_0", b"timestamp,target_speed_fraction"]  # fmt: skip


class Sessions:
    def __init__(self, host: str) -> None:
        self.host = host
        self.done = 0
        self.failed: list[str] = []
        self.lock = threading.Lock()

    def _ok(self) -> None:
        with self.lock:
            self.done += 1

    def _fail(self, what: str, exc: BaseException) -> None:
        with self.lock:
            self.failed.append(f"{what}: {exc!r}")

    def rtde(self, rnd: random.Random) -> None:
        with socket.create_connection((self.host, 30004), timeout=10) as s:
            buf = bytearray()
            request(s, "V", b"\x00\x02", buf=buf)
            frequency = struct.pack(">d", rnd.choice([125.0, 500.0]))
            request(s, "O", frequency + rnd.choice(RECIPES), buf=buf)
            if rnd.random() < 0.5:
                request(s, "I", b"input_int_register_30", buf=buf)
            request(s, "S", buf=buf)
            n = 0
            end = time.monotonic() + rnd.uniform(0.5, 3.0)
            while time.monotonic() < end:
                n += sum(1 for t, _ in read_packets(s, buf, 0.1, until=end) if t == ord("U"))
            if n == 0:
                raise RuntimeError("no data package")
            if rnd.random() < 0.3:
                request(s, "P", buf=buf)
            if rnd.random() < 0.2:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))

    def dashboard(self, rnd: random.Random) -> None:
        with Dashboard(self.host) as db:
            for cmd in rnd.sample(["robotmode", "programState", "safetystatus", "running",
                                   "get loaded program", "PolyscopeVersion"], 3):  # fmt: skip
                if not db.raw(cmd):
                    raise RuntimeError(f"no reply to {cmd!r}")
            db.raw("quit")

    def reader(self, port: int, rnd: random.Random) -> None:
        with socket.create_connection((self.host, port), timeout=10) as s:
            end = time.monotonic() + rnd.uniform(0.2, 1.5)
            got = 0
            while time.monotonic() < end:
                s.settimeout(max(0.01, end - time.monotonic()))
                try:
                    got += len(s.recv(1 << 16))
                except TimeoutError:
                    break
            if port == 30003 and got == 0:
                raise RuntimeError("30003 streamed nothing")

    def gripper(self, rnd: random.Random) -> None:
        with socket.create_connection((self.host, 63352), timeout=10) as s:
            for name in (b"STA", b"POS"):
                s.sendall(b"GET " + name + b"\n")
                if not s.recv(64).startswith(name):
                    raise RuntimeError("no gripper reply")

    def http(self, path: str) -> None:
        with urllib.request.urlopen(f"http://{self.host}:4242{path}", timeout=30) as r:
            r.read()

    def batch(self, k: int) -> None:
        rnd = random.Random(k)
        jobs = [("rtde", lambda: self.rtde(rnd)), ("dashboard", lambda: self.dashboard(rnd)),
                ("30003", lambda: self.reader(30003, rnd)), ("30001", lambda: self.reader(30001, rnd)),
                ("gripper", lambda: self.gripper(rnd)), ("world", lambda: self.http("/world"))]  # fmt: skip
        if k % 5 == 0:
            jobs.append(("camera", lambda: self.http("/current.jpg")))
        for what, job in jobs:
            threading.Thread(target=self._run, args=(what, job), daemon=True).start()

    def _run(self, what: str, job: object) -> None:
        try:
            job()  # type: ignore[operator]
            self._ok()
        except Exception as exc:  # noqa: BLE001 - a failed session is a figure
            self._fail(what, exc)


def main() -> None:
    faulthandler.register(signal.SIGUSR1)  # kill -USR1 PID: where is it?
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    a = ap.parse_args()
    run = Run([], clients=10, delivery_period=1.0)
    print(
        f"bench/soak.py: emulator on {run.host} (pid {run.emu.pid}), {a.minutes:g} min", flush=True
    )
    run.start_probes()
    sessions = Sessions(run.host)
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < a.minutes * 60:
        sessions.batch(k)
        k += 1
        if k % 60 == 0:
            print(f"  {k} s: {sessions.done} sessions, {len(sessions.failed)} failed, "
                  f"RSS {run.emu.rss_kb()} kB, {run.emu.fd_count()} fds", flush=True)  # fmt: skip
        time.sleep(max(0.0, t0 + k - time.monotonic()))
    time.sleep(5.0)  # the last sessions end
    f = run.finish({"warmup_s": 60.0})
    rows = [
        (
            "4",
            "client sessions: completed / failed",
            f"{sessions.done} / {len(sessions.failed)}",
            "- / 0",
        )
    ]
    print()
    print(table(f"bench/soak.py ({a.minutes:g} min): figures", f, rows))
    for fail in sessions.failed[:20]:
        print("  failed:", fail)


if __name__ == "__main__":
    main()
