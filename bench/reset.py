"""1,000 ``emu reset`` over the dashboard with an RTDE client streaming at 500 Hz.

    .venv/bin/python bench/reset.py [--resets 1000] [--physics mujoco]

Starts one rtde-emu (on a free 127.0.0.N, as the pytest plugin does), connects an RTDE v2
client reading ``timestamp,actual_q`` at 500 Hz on a thread, and sends ``emu reset`` on one
dashboard connection, one at a time, each after the previous reply. Prints:

* the reply latency (command written to reply line read), p50 / p99 / max, goal p99 <= 50 ms;
* the emulator's resident set size (VmRSS) before the first reset and after the last, goal
  within 5 % (a reset resets the MuJoCo data in place: no model, no thread, no socket is new);
* what the RTDE client saw: packages, the largest gap between two of them, and whether it
  stayed connected (a reset runs as one command of one tick: the stream never stops).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import _root  # noqa: F401 - puts the repository root on sys.path

from tests.support.dashboard import Dashboard
from tests.support.launcher import RobotOptions, start_robot
from tests.support.rtde import RtdeClient

P99_GOAL_MS = 50.0
RSS_GOAL = 0.05


class RtdeReader(threading.Thread):
    """An RTDE v2 client at 500 Hz that counts packages and the largest gap between two."""

    def __init__(self, host: str) -> None:
        super().__init__(daemon=True)
        self.client = RtdeClient(host).subscribe(["timestamp", "actual_q"])
        self.packages = 0
        self.max_gap_s = 0.0
        self.error: Exception | None = None
        self.measure = False
        self.stop = False

    def run(self) -> None:
        last = None
        try:
            while not self.stop:
                kind, _ = self.client.next_packet()
                if kind != ord("U"):
                    continue
                now = time.monotonic()
                if self.measure:
                    self.packages += 1
                    if last is not None:
                        self.max_gap_s = max(self.max_gap_s, now - last)
                last = now
        except Exception as exc:  # noqa: BLE001 - reported at the end
            if not self.stop:
                self.error = exc


def _rss_kib(pid: int) -> int:
    return int(Path(f"/proc/{pid}/status").read_text().split("VmRSS:")[1].split()[0])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resets", type=int, default=1000)
    ap.add_argument("--physics", choices=("mujoco", "kinematic"), default="mujoco")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        robot = start_robot(Path(tmp), RobotOptions(physics=a.physics, args=("--no-camera",)))
        try:
            reader = RtdeReader(robot.host)
            reader.start()
            dash = Dashboard(robot.host)

            def reset() -> float:
                t0 = time.perf_counter()
                reply = dash.raw("emu reset")
                dt = time.perf_counter() - t0
                if not reply.startswith(b"Robot reset"):
                    raise RuntimeError(f"unexpected reply {reply!r}")
                return dt

            for _ in range(20):  # warm-up: first use of every code path
                reset()
            time.sleep(1.0)
            rss0 = _rss_kib(robot.process.pid)
            reader.measure = True
            t_start = time.monotonic()
            lat = [reset() for _ in range(a.resets)]
            elapsed = time.monotonic() - t_start
            reader.measure = False
            time.sleep(1.0)
            rss1 = _rss_kib(robot.process.pid)
            connected = reader.is_alive() and reader.error is None
            reader.stop = True
            reader.client.close()
            dash.close()
        finally:
            robot.stop()
    ms = sorted(x * 1000 for x in lat)
    p99 = ms[min(len(ms) - 1, int(0.99 * len(ms)))]
    growth = (rss1 - rss0) / rss0
    print(f"bench/reset.py: {a.resets} x 'emu reset' on 29999, {a.physics} physics, one RTDE "
          f"client at 500 Hz ({elapsed:.1f} s)")  # fmt: skip
    print(f"  reply latency  p50 {statistics.median(ms):.2f} ms  p99 {p99:.2f} ms  "
          f"max {ms[-1]:.2f} ms   goal p99 <= {P99_GOAL_MS:g} ms: "
          f"{'met' if p99 <= P99_GOAL_MS else 'MISSED'}")  # fmt: skip
    print(f"  RSS            before {rss0 / 1024:.1f} MiB  after {rss1 / 1024:.1f} MiB  "
          f"({growth:+.2%})   goal within {RSS_GOAL:.0%}: "
          f"{'met' if abs(growth) <= RSS_GOAL else 'MISSED'}")  # fmt: skip
    print(f"  RTDE client    {reader.packages} packages ({reader.packages / elapsed:.0f}/s), "
          f"largest gap {reader.max_gap_s * 1000:.1f} ms, "
          f"{'stayed connected' if connected else f'LOST: {reader.error!r}'}")  # fmt: skip
    ok = p99 <= P99_GOAL_MS and abs(growth) <= RSS_GOAL and connected
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
