"""Start-up time, memory and command-to-motion latency of a real rtde-emu process.

    .venv/bin/python bench/startup_latency.py [--runs 5] [--host 127.0.0.240]

* start-up: from process start to the dashboard greeting on 29999 (what clients wait for);
* memory: resident set size (VmRSS) of the emulator once it serves;
* command-to-motion latency: from writing a one-line ``movej`` to 30003 until an RTDE v2
  client at 500 Hz sees a non-zero ``target_qd`` (and ``actual_qd``), in wall-clock ms.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import time
from pathlib import Path

from _root import ROOT

from tests.support.launcher import launch, stop_process
from tests.support.rtde import RtdeClient


def one_run(host: str) -> tuple[float, float, float, float]:
    t0 = time.monotonic()
    proc = launch(host, cwd=ROOT, poll_s=0.005)  # returns at the dashboard's greeting
    try:
        startup = time.monotonic() - t0
        rss_kib = int(Path(f"/proc/{proc.pid}/status").read_text().split("VmRSS:")[1].split()[0])
        rt = socket.create_connection((host, 30003), timeout=5)
        r = RtdeClient(host).subscribe(["timestamp", "target_qd", "actual_qd"])
        time.sleep(0.3)
        rt.sendall(b"movej([0.5, -1.5708, 1.5708, -1.5708, -1.5708, 0], a=1.4, v=1.05)\n")
        sent = time.monotonic()
        target = actual = None
        while actual is None:
            kind, body = r.next_packet()
            if kind != ord("U"):
                continue
            values = r.decode(body)
            now = time.monotonic()
            if target is None and any(abs(v) > 1e-9 for v in values["target_qd"]):
                target = now - sent
            if any(abs(v) > 1e-6 for v in values["actual_qd"]):
                actual = now - sent
            if now - sent > 5:
                raise RuntimeError("no motion within 5 s")
        r.close()
        rt.close()
        return startup, rss_kib / 1024, (target or 0.0) * 1e3, actual * 1e3
    finally:
        stop_process(proc)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--host", default="127.0.0.240")
    a = p.parse_args()
    rows = [one_run(a.host) for _ in range(a.runs)]
    for name, i, unit in (
        ("start-up to dashboard greeting", 0, "s"),
        ("resident memory", 1, "MiB"),
        ("movej on 30003 -> target_qd moving (RTDE)", 2, "ms"),
        ("movej on 30003 -> actual_qd moving (RTDE)", 3, "ms"),
    ):
        vals = [r[i] for r in rows]
        print(
            f"{name:44} median {statistics.median(vals):8.3f} {unit:3}  "
            f"min {min(vals):8.3f}  max {max(vals):8.3f}  ({a.runs} runs)"
        )


if __name__ == "__main__":
    main()
