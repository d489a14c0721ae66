#!/usr/bin/env python3
"""A 2-arm cell against two separate emulators, side by side in one run (one command)::

    .venv/bin/python bench/cell.py                  # 20 s windows, about a minute in all
    .venv/bin/python bench/cell.py --seconds 60

Both set-ups run the same load: two UR5e in bench/headroom.py's movej loop, one 500 Hz RTDE
client on each arm (bench/headroom.py's probe: one process, one thread, epoll). Printed: for
each arm, missed timestamps and robot time / wall time; the CPU of the emulator processes
(``utime + stime`` of the main process; the HTTP processes are switched off with
``--no-camera`` in both); and the cell's CPU over the two emulators'. Goals (the cells issue):
500 Hz on both arms with 0 missed ticks, and the cell at most 1.3x the CPU of two emulators.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

from _root import ROOT
from headroom import MOVEJ_LOOP, cpu_seconds, free, run_probe, send_script

from tests.support import dashboard
from tests.support.launcher import launch, spawn, stop_process, wait_serving

CELL = """scene = "handover"
options = ["--no-camera"]
[[arm]]
name = "left"
robot = "ur5e"
host = "{a}"
pos = [-0.45, 0.0, 0.0]
[[arm]]
name = "right"
robot = "ur5e"
host = "{b}"
pos = [0.45, 0.0, 0.0]
yaw = 180
"""


def start_cell(a: str, b: str) -> subprocess.Popen[bytes]:
    for h in (a, b):
        if not free(h):
            raise SystemExit(f"{h} is already serving; pick other addresses")
    tmp = Path(tempfile.mkdtemp(prefix="rtde-emu-cell-"))
    (tmp / "cell.toml").write_text(CELL.format(a=a, b=b))
    log = tmp / "cell.log"
    proc = spawn(["cell", str(tmp / "cell.toml")], log_path=log, cwd=ROOT)
    if not wait_serving(proc, [a, b], log_path=log, ready_lines=2):  # a banner an arm
        stop_process(proc)
        raise SystemExit(f"the cell did not start:\n{log.read_text()}")
    return proc


def safety(host: str) -> str:
    return dashboard.ask(host, "safetystatus")[0].split(": ")[-1]


def measure(pids: list[int], hosts: list[str], seconds: float) -> tuple[float, dict]:  # type: ignore[type-arg]
    c0, t0 = sum(cpu_seconds(p) for p in pids), time.monotonic()
    figs = run_probe([f"{h}:1" for h in hosts], seconds)
    cpu = 100.0 * (sum(cpu_seconds(p) for p in pids) - c0) / (time.monotonic() - t0)
    return cpu, figs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--hosts", default="127.0.0.231,127.0.0.232,127.0.0.233,127.0.0.234")
    args = ap.parse_args()
    h = args.hosts.split(",")
    rows = []
    procs: list[subprocess.Popen[bytes]] = []
    keep = []
    try:
        sep = [launch(x, "--robot", "ur5e", "--scene", "handover", "--no-camera", cwd=ROOT)
               for x in h[:2]]  # fmt: skip
        procs += sep
        keep += [send_script(x, MOVEJ_LOOP) for x in h[:2]]
        time.sleep(1.0)
        cpu_sep, figs = measure([p.pid for p in sep], h[:2], args.seconds)
        for x in h[:2]:
            f = figs[x]
            rows.append((f"separate {x}", f"{f.missed} / {f.robot_per_wall:.4f} {safety(x)}"))
        for k in keep:
            k.close()
        keep.clear()
        for p in sep:
            stop_process(p)
        cell = start_cell(h[2], h[3])
        procs.append(cell)
        keep += [send_script(x, MOVEJ_LOOP) for x in h[2:]]
        time.sleep(1.0)
        cpu_cell, figs = measure([cell.pid], h[2:], args.seconds)
        for x in h[2:]:
            f = figs[x]
            rows.append((f"cell arm {x}", f"{f.missed} / {f.robot_per_wall:.4f} {safety(x)}"))
    finally:
        for k in keep:
            k.close()
        for p in procs:
            stop_process(p)
    print(f"\n{'figure':<40} {'value':>18}  goal")
    for name, value in rows:
        print(f"{name + ': missed / robot:wall, safety':<44} {value:>24}  0 / >= 0.999 NORMAL")
    print(f"{'two emulators, CPU (% of a core)':<40} {cpu_sep:>17.1f}%  -")
    print(f"{'one 2-arm cell, CPU (% of a core)':<40} {cpu_cell:>17.1f}%  -")
    print(f"{'cell / two emulators':<40} {cpu_cell / cpu_sep:>17.2f}x  <= 1.3x")


if __name__ == "__main__":
    main()
