#!/usr/bin/env python3
"""Real-time headroom benchmark: the tick's cost, the process's CPU, and the 500 Hz stream under
load, next to a reference streamer measured by the same probe in the same run.

Run from the repository root (one command, about 8 minutes with the defaults)::

    .venv/bin/python bench/headroom.py                 # all targets, 60 s windows
    .venv/bin/python bench/headroom.py --seconds 20    # shorter windows
    .venv/bin/python bench/headroom.py --only 1,8      # some targets only
    .venv/bin/python bench/headroom.py --only 4 --robots 16 --seconds 30   # the fleet, fairness
    .venv/bin/python bench/headroom.py --only 7 --seconds 30   # 50 clients and the reference
    .venv/bin/python bench/headroom.py --only 8                # the tick that starts a move

Targets (bench/README.md explains each figure):
  1. ``Controller.tick()`` at rest and during a movel (MuJoCo plant, default scene), in-process.
  2. Emulator process CPU at rest with no client, and with one ISCoin-style client (RTDE v1 at
     500 Hz with URBasic's recipe, an unread 30003 connection, a dashboard connection).
  3. ``--clients`` RTDE v2 clients at 500 Hz plus one URBasic-style v1 client, the arm running a
     movej loop: p99 |dt - 2 ms|, largest gap, missed timestamps, robot time / wall time.
  4. The fleet: ``--robots`` (16) emulators from ``--fleet-base`` (127.0.0.60) on, every arm in
     a movej loop sent over 30003 (that stream never read), one 500 Hz RTDE client per robot,
     all in one probe: missed timestamps and robot time / wall time per robot, the emulators'
     CPU (their process trees) as a share of the machine. Then fairness: ``--user-procs``
     CPU-bound pure-Python processes beside the same fleet, and the share of the machine they
     get against the share the emulators left free.
  5. Wrist camera: first frame after the ports open, and frames/s at 640x480 read back to back
     during target 3.
  6. The reference floor: ``bench/reference_streamer.c`` (built with cc), one thread sending a
     fixed package to every client every 2 ms on absolute deadlines, measured by the same
     probe right before target 3; the table gives emulator / reference for p99 and max gap.
  7. ``--clients50`` (50) RTDE v2 clients at 500 Hz on one robot, the arm moving, after the
     reference streamer with as many clients: missed timestamps, p99 |dt - 2 ms| and its ratio
     to the reference's.
  8. The tick that starts a move, in-process: for movej, movel, movep, movec, servoj, speedj,
     speedl and a blended movel, the longest tick from the one that starts the motion to the
     10 after it (5 rounds: the worst and the median) and the most CPU time one of them took.

The probe is its own process with one thread and epoll over all its sockets, so it costs the
measured server as little as possible and measures the reference and the emulator alike. The
run ends with the full table, then a summary of the goals of issue #20 ("Twice the robots per
core while they move"): each figure, its goal, met or not, and the reference it is judged by.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import http.client
import json
import math
import os
import select
import shutil
import signal
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from _root import ROOT

from rtde_emu.testing import BOOT_TIMEOUT_S, RobotDidNotStart, launch, stop_process
from tests.support.rtde import packet as _packet  # one RTDE client's framing for all
from tests.support.rtde import read_packets as _read_packets
from tests.support.rtde import request as _request

TICK_S = 0.002
RTDE_PORT, REALTIME_PORT, DASHBOARD_PORT, CAMERA_PORT = 30004, 30003, 29999, 4242
RECIPE = ("timestamp", "actual_q", "actual_qd", "robot_mode")
PACKAGE_SIZE = 3 + 1 + 8 + 48 + 48 + 4

HOME = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
AWAY = [0.8, -1.2708, 1.2708, -1.5708, -1.5708, 0.5]
MOVEJ_LOOP = (
    "def loop():\n  while True:\n"
    f"    movej({AWAY}, a=1.4, v=1.05)\n    movej({HOME}, a=1.4, v=1.05)\n  end\nend\n"
)
MOVEL_LOOP = (
    "def lloop():\n  while True:\n"
    "    movel(pose_trans(get_actual_tcp_pose(), p[0.1, 0.0, 0.05, 0, 0, 0]), a=1.2, v=0.25)\n"
    "    movel(pose_trans(get_actual_tcp_pose(), p[-0.1, 0.0, -0.05, 0, 0, 0]), a=1.2, v=0.25)\n"
    "  end\nend\n"
)


# ---------------------------------------------------------------------------------------------
# The probe (a separate process): N protocol-2 subscribers per host, one thread, epoll
# ---------------------------------------------------------------------------------------------


def _subscribe(host: str) -> socket.socket:
    """A protocol-2 connection with the probe's recipe set up, not started yet (see
    :func:`_start_all`)."""
    sock = socket.create_connection((host, RTDE_PORT), timeout=5.0)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    if _request(sock, "V", struct.pack(">H", 2)) != b"\x01":
        raise RuntimeError("protocol 2 refused")
    reply = _request(sock, "O", struct.pack(">d", 500.0) + ",".join(RECIPE).encode())
    if reply[1:] != b"DOUBLE,VECTOR6D,VECTOR6D,INT32":
        raise RuntimeError(f"unexpected output types {reply!r}")
    return sock


def _start_all(socks: list[socket.socket], timeout: float = 30.0) -> list[bytes]:
    """Start every stream at once, then take each start reply; what came after a reply (the
    first data packages) is returned per socket. Started one by one, the first streams would
    go unread while the others start: on a saturated machine (the fleet) each round trip
    takes long, and a robot closes a client that reads nothing for 5 s (server/rtde.py)."""
    for s in socks:
        s.sendall(_packet("S"))
    rest = []
    for s in socks:
        buf = bytearray()
        for kind, body in _read_packets(s, buf, timeout):
            if kind == ord("S"):
                if body != b"\x01":
                    raise RuntimeError("start refused")
                break
        else:
            raise RuntimeError(f"no start reply in {timeout:g} s")
        s.setblocking(False)
        rest.append(bytes(buf))
    return rest


def realtime_priority() -> str:
    """SCHED_FIFO 1 for the calling thread where allowed (the probe, like the servers it
    measures: the emulator's tick thread and the reference's sender ask for the same)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        return "SCHED_FIFO 1"
    except (AttributeError, OSError):
        return "default"


def probe_main(spec: list[str], seconds: float, warmup: float, announce: bool = False) -> None:
    """``spec``: HOST:N entries. Prints one JSON object with per-host figures on stdout; with
    ``announce``, a line ``start`` when the window opens and ``end`` when it closes before it
    (so that the caller can take CPU readings over the same window)."""
    realtime_priority()
    socks: dict[int, tuple[str, socket.socket]] = {}
    for entry in spec:
        host, n = entry.rsplit(":", 1)
        for _ in range(int(n)):
            s = _subscribe(host)
            socks[s.fileno()] = (host, s)
    first = _start_all([s for _h, s in socks.values()])
    ep = select.epoll()
    for fd in socks:
        ep.register(fd, select.EPOLLIN)
    bufs = dict(zip(socks, first, strict=True))
    arrivals: dict[int, list[float]] = {fd: [] for fd in socks}
    stamps: dict[int, list[float]] = {fd: [] for fd in socks}
    closed: set[int] = set()
    unpack_ts = struct.Struct(">d").unpack_from
    start = time.monotonic() + warmup
    end = start + seconds
    mono = time.monotonic
    opened = not announce
    while True:
        now = mono()
        if now >= end:
            break
        if not opened and now >= start:
            print("start", flush=True)
            opened = True
        for fd, _ev in ep.poll(0.05):
            host, s = socks[fd]
            try:
                chunk = s.recv(65536)
            except BlockingIOError:
                continue
            except OSError:
                chunk = b""
            t = mono()
            if not chunk:
                ep.unregister(fd)
                closed.add(fd)
                continue
            buf = bufs[fd] + chunk
            record = t >= start
            n = len(buf) // PACKAGE_SIZE
            if record:
                a, ts = arrivals[fd], stamps[fd]
                for k in range(n):
                    off = k * PACKAGE_SIZE
                    a.append(t)
                    ts.append(unpack_ts(buf, off + 4)[0])
            bufs[fd] = buf[n * PACKAGE_SIZE :]
    if announce:
        print("start\nend" if not opened else "end", flush=True)
    result: dict[str, dict[str, object]] = {}
    for fd, (host, _s) in socks.items():
        r = result.setdefault(host, {"arrivals": [], "stamps": [], "closed": 0})
        r["arrivals"].append(arrivals[fd])  # type: ignore[union-attr]
        r["stamps"].append(stamps[fd])  # type: ignore[union-attr]
        r["closed"] = int(r["closed"]) + (fd in closed)  # type: ignore[call-overload]
    print(json.dumps({h: summarise(r) for h, r in result.items()}))


@dataclass
class StreamFigures:
    clients: int
    packages: int
    p99_jitter_ms: float  # p99 of |dt - 2 ms| over every client's inter-arrival times
    max_gap_ms: float
    missed: int
    robot_per_wall: float  # robot time advanced / wall time, the slowest client
    closed: int


def summarise(r: dict[str, object]) -> dict[str, object]:
    jitter: list[float] = []
    gaps: list[float] = []
    missed = 0
    packages = 0
    ratios: list[float] = []
    for arr, ts in zip(r["arrivals"], r["stamps"], strict=True):  # type: ignore[call-overload]
        packages += len(arr)
        for k in range(1, len(arr)):
            dt = arr[k] - arr[k - 1]
            gaps.append(dt)
            jitter.append(abs(dt - TICK_S))
            steps = round((ts[k] - ts[k - 1]) / TICK_S)
            missed += max(steps - 1, 0)
        if len(arr) > 1 and arr[-1] > arr[0]:
            ratios.append((ts[-1] - ts[0]) / (arr[-1] - arr[0]))
    jitter.sort()
    return StreamFigures(
        clients=len(r["arrivals"]),  # type: ignore[arg-type]
        packages=packages,
        p99_jitter_ms=1e3 * jitter[int(0.99 * (len(jitter) - 1))] if jitter else float("nan"),
        max_gap_ms=1e3 * max(gaps) if gaps else float("nan"),
        missed=missed,
        robot_per_wall=min(ratios) if ratios else float("nan"),
        closed=int(r["closed"]),  # type: ignore[call-overload]
    ).__dict__


def run_probe(spec: list[str], seconds: float, warmup: float = 1.0) -> dict[str, StreamFigures]:
    out = subprocess.run(
        [sys.executable, __file__, "--probe", *spec, "--seconds", str(seconds),
         "--warmup", str(warmup)],
        capture_output=True, text=True, timeout=seconds + warmup + 60, check=False,
    )  # fmt: skip
    if out.returncode != 0:
        raise SystemExit(f"probe failed:\n{out.stderr}")
    return {h: StreamFigures(**v) for h, v in json.loads(out.stdout).items()}


def machine_ticks() -> tuple[int, int]:
    """Busy and total time of all CPUs since boot (``/proc/stat``, clock ticks)."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:9]]
    return sum(fields) - fields[3] - fields[4], sum(fields)  # idle and iowait are not busy


def process_table() -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, CPU seconds of the process and of its children it has reaped)."""
    table: dict[int, tuple[int, float]] = {}
    hz = os.sysconf("SC_CLK_TCK")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue  # gone meanwhile
        f = stat[stat.rindex(")") + 2 :].split()
        table[int(entry)] = (int(f[1]), (int(f[11]) + int(f[12]) + int(f[13]) + int(f[14])) / hz)
    return table


def tree_cpu(table: dict[int, tuple[int, float]], roots: list[int]) -> float:
    """CPU seconds of the processes ``roots`` and all their descendants (the emulator's HTTP
    process and render worker count with it), including children that ended and were reaped."""
    children: dict[int, list[int]] = {}
    for pid, (ppid, _cpu) in table.items():
        children.setdefault(ppid, []).append(pid)
    total, todo, seen = 0.0, [r for r in roots if r in table], set()
    while todo:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        total += table[pid][1]
        todo += children.get(pid, [])
    return total


@dataclass
class Shares:
    """CPU over a probe window, in % of the whole machine (100 % = every core busy)."""

    groups: dict[str, float]  # each group's process trees
    machine: float  # everything that ran, from /proc/stat
    rest: float  # machine minus the groups: the benchmark itself and other work


def measure_window(
    spec: list[str], seconds: float, groups: dict[str, list[int]], warmup: float = 1.0
) -> tuple[dict[str, StreamFigures], Shares]:
    """:func:`run_probe`, with the CPU of each group of process trees (and of the probe, group
    ``probe``) read when the probe's window opens and when it closes."""
    proc = subprocess.Popen(
        [sys.executable, __file__, "--probe", *spec, "--seconds", str(seconds),
         "--warmup", str(warmup), "--announce"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    groups = {**groups, "probe": [proc.pid]}
    try:
        readings = []
        for mark in ("start", "end"):
            line = proc.stdout.readline().strip() if proc.stdout else ""
            if line != mark:
                proc.wait(timeout=60)
                err = proc.stderr.read() if proc.stderr else ""
                raise SystemExit(f"probe failed (expected {mark!r}, got {line!r}):\n{err}")
            table, (busy, total), t = process_table(), machine_ticks(), time.monotonic()
            readings.append(({g: tree_cpu(table, pids) for g, pids in groups.items()}, busy,
                             total, t))  # fmt: skip
        # read(), not communicate(): communicate() would miss what readline() buffered
        out = proc.stdout.read() if proc.stdout else ""
        proc.wait(timeout=60)
        err = proc.stderr.read() if proc.stderr else ""
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if proc.returncode != 0:
        raise SystemExit(f"probe failed:\n{err}")
    (c0, b0, n0, t0), (c1, b1, n1, t1) = readings
    cores = os.cpu_count() or 1
    share = {g: 100.0 * (c1[g] - c0[g]) / ((t1 - t0) * cores) for g in groups}
    machine = 100.0 * (b1 - b0) / max(n1 - n0, 1)
    figs = {h: StreamFigures(**v) for h, v in json.loads(out.strip().splitlines()[-1]).items()}
    return figs, Shares(share, machine, machine - sum(share.values()))


# ---------------------------------------------------------------------------------------------
# Processes under test
# ---------------------------------------------------------------------------------------------


def free(host: str) -> bool:
    for port in (RTDE_PORT, DASHBOARD_PORT):
        with socket.socket() as s:
            if s.connect_ex((host, port)) == 0:
                return False
    return True


def start_emulator(
    host: str,
    *extra: str,
    python: str = sys.executable,
    new_session: bool = False,
    timeout: float = BOOT_TIMEOUT_S,
) -> tuple[subprocess.Popen[bytes], float]:
    """Start ``python -m rtde_emu``; returns it and the time its dashboard port answered.
    ``new_session``: in a session of its own, as ``rtde-emu fleet`` starts its robots (the
    scheduler then shares the CPU between it and other sessions as between separate jobs)."""
    if not free(host):
        raise SystemExit(f"{host} is already serving; pick other addresses")
    try:
        proc = launch(
            host, *extra, python=python, cwd=ROOT, poll_s=0.02, start_new_session=new_session,
            timeout=timeout,
        )  # fmt: skip
    except RobotDidNotStart as exc:
        raise SystemExit(f"emulator on {host}: {exc}") from None
    return proc, time.monotonic()


stop = stop_process  # SIGTERM, then SIGKILL after 5 s


def cpu_seconds(pid: int) -> float:
    stat = Path(f"/proc/{pid}/stat").read_text()
    fields = stat[stat.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_percent(pid: int, seconds: float) -> float:
    c0, t0 = cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    return 100.0 * (cpu_seconds(pid) - c0) / (time.monotonic() - t0)


def build_reference() -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("no C compiler (cc) for the reference streamer")
    out = Path(tempfile.gettempdir()) / "rtde_emu_reference_streamer"
    src = ROOT / "bench" / "reference_streamer.c"
    if not out.exists() or out.stat().st_mtime < src.stat().st_mtime:
        subprocess.run([cc, "-O2", "-pthread", "-o", str(out), str(src)], check=True)
    return out


def send_script(host: str, text: str) -> socket.socket:
    """Send a program on 30003 and keep the socket open, never read (as URBasic does)."""
    s = socket.create_connection((host, REALTIME_PORT), timeout=2.0)
    s.sendall(text.encode())
    return s


def dashboard(host: str, command: str) -> str:
    """One dashboard command on a connection of its own; returns the reply line."""
    with socket.create_connection((host, DASHBOARD_PORT), timeout=5.0) as s:
        f = s.makefile("rwb")
        f.readline()  # the greeting
        f.write(command.encode() + b"\n")
        f.flush()
        return f.readline().decode(errors="replace").strip()


def playing(host: str) -> bool:
    """Whether the robot still runs a program (the movej loop that keeps its arm moving)."""
    try:
        return dashboard(host, "programState").startswith("PLAYING")
    except OSError:
        return False


class CameraReader(threading.Thread):
    """Reads /current.jpg back to back and counts the frames that arrive in the window."""

    def __init__(self, host: str) -> None:
        super().__init__(name="camera-reader", daemon=True)
        self.host = host
        self.times: list[float] = []
        self.errors = 0
        self.halt = threading.Event()

    def run(self) -> None:
        conn = http.client.HTTPConnection(self.host, CAMERA_PORT, timeout=10)
        while not self.halt.is_set():
            try:
                conn.request("GET", "/current.jpg?type=color")
                resp = conn.getresponse()
                body = resp.read()
                if resp.status == 200 and body[:2] == b"\xff\xd8":
                    self.times.append(time.monotonic())
                else:
                    self.errors += 1
                    time.sleep(0.05)
            except (OSError, http.client.HTTPException):
                self.errors += 1
                conn.close()
                conn = http.client.HTTPConnection(self.host, CAMERA_PORT, timeout=10)
                time.sleep(0.05)
        conn.close()

    def fps(self, t0: float, t1: float) -> float:
        n = sum(1 for t in self.times if t0 <= t <= t1)
        return n / (t1 - t0)


def first_frame_s(host: str, opened_at: float, limit_s: float = 30.0) -> float:
    deadline = opened_at + limit_s
    while time.monotonic() < deadline:
        try:
            conn = http.client.HTTPConnection(host, CAMERA_PORT, timeout=limit_s)
            conn.request("GET", "/current.jpg?type=color")
            resp = conn.getresponse()
            body = resp.read()
            conn.close()
            if resp.status == 200 and body[:2] == b"\xff\xd8":
                return time.monotonic() - opened_at
        except (OSError, http.client.HTTPException):
            pass
        time.sleep(0.02)
    return float("nan")


# ---------------------------------------------------------------------------------------------
# Targets
# ---------------------------------------------------------------------------------------------


def tick_costs(samples: int, rounds: int = 5) -> dict[str, float]:
    """Target 1, in this process: Controller.tick() at rest and during a movel (microseconds),
    and the movel tick of the reference in the same run: every tick solving the exact IK, the
    resting cube never asleep, two physics steps every tick (``planned.KNOTS``,
    ``mujoco_plant.OBJECT_SLEEP`` and ``mujoco_plant.FREE_SPACE_STEP`` off, the tick before
    all three). The two movel loops run side by side, ``rounds`` chunks each in turn."""
    from rtde_emu.app import build_controller, build_plant
    from rtde_emu.config import Config
    from rtde_emu.physics import mujoco_plant
    from rtde_emu.physics.trajectory import planned

    def build(reference: bool) -> Any:
        mujoco_plant.OBJECT_SLEEP = not reference
        try:
            cfg = Config()
            return build_controller(cfg, build_plant(cfg))
        finally:
            mujoco_plant.OBJECT_SLEEP = True

    c, ref = build(False), build(True)
    gc.freeze()  # what was built lives as long as the process: out of the collector's passes, as
    # the emulator keeps it once it has started (app.py)

    def measure(ctrl: Any, n: int, reference: bool = False) -> list[float]:
        out = []
        pc = time.perf_counter_ns
        planned.KNOTS = mujoco_plant.FREE_SPACE_STEP = not reference
        try:
            for _ in range(n):
                t = pc()
                ctrl.tick()
                out.append((pc() - t) / 1e3)
        finally:
            planned.KNOTS = mujoco_plant.FREE_SPACE_STEP = True
        return out

    for ctrl in (c, ref):
        ctrl.run_for(1.0)  # settle: the plant reaches rest
    rest = sorted(measure(c, samples))
    for ctrl in (c, ref):
        ctrl.load_script(MOVEL_LOOP)
    c.run_for(0.1)
    measure(ref, 50, reference=True)
    movel: list[float] = []
    movel_ref: list[float] = []
    for _ in range(rounds):
        movel += measure(c, samples // rounds)
        movel_ref += measure(ref, samples // rounds, reference=True)
    for ctrl in (c, ref):
        assert ctrl.snapshot().runtime_state.name == "PLAYING", "the movel loop is not running"
    movel.sort()
    movel_ref.sort()
    pct = lambda xs, p: xs[int(p * (len(xs) - 1))]  # noqa: E731
    return {
        "rest_median": statistics.median(rest),
        "rest_p99": pct(rest, 0.99),
        "movel_median": statistics.median(movel),
        "movel_p99": pct(movel, 0.99),
        "movel_mean": statistics.fmean(movel),
        "ref_median": statistics.median(movel_ref),
        "ref_p99": pct(movel_ref, 0.99),
        "ref_mean": statistics.fmean(movel_ref),
    }


def host_factor(steps: int = 500, rounds: int = 4) -> dict[str, float]:
    """Context for targets 1, 4 and 8: what this machine does to a fixed piece of work that
    runs on the emulator's 2 ms grid instead of back to back. The work is one MuJoCo step of
    the built-in scene in free space (C code only, the same instructions every time), timed by
    the thread's CPU time; ``steps`` back to back, then ``steps`` each followed by a 1.5 ms
    sleep (as a tick is), ``rounds`` times in turn. On a machine whose caches, branch
    predictors and clock survive a 1.5 ms sleep the ratio is near 1; a tick of the emulator
    pays the same factor on its Python and its MuJoCo parts alike, and a fleet on a saturated
    machine pays part of it (its ticks run back to back across processes)."""
    import mujoco

    from rtde_emu.physics.mujoco_plant import DEFAULT_SCENE, MujocoPlant

    plant = MujocoPlant(DEFAULT_SCENE)
    plant.reset(HOME)
    m, d = plant.model, mujoco.MjData(plant.model)
    mujoco.mj_copyData(d, m, plant.data)
    cpu = time.thread_time_ns
    b2b: list[float] = []
    paced: list[float] = []
    for _ in range(rounds):
        for out, pause in ((b2b, 0.0), (paced, 0.0015)):
            for _ in range(steps):
                t = cpu()
                mujoco.mj_step(m, d)
                out.append((cpu() - t) / 1e3)
                if pause:
                    time.sleep(pause)
    back, grid = statistics.median(b2b), statistics.median(paced)
    return {"b2b": back, "paced": grid, "factor": grid / back}


_REL = "pose_trans(p0, p[{}, {}, {}, 0, 0, 0])"  # relative to the pose where the program starts
MOVE_PROGRAMS = {  # one motion command each, from the home pose at rest
    "movej": f"def m():\n  movej({AWAY}, a=1.4, v=1.05)\nend\n",
    "movel": "def m():\n  p0 = get_actual_tcp_pose()\n"
    f"  movel({_REL.format(0.1, 0, 0.05)}, a=1.2, v=0.25)\nend\n",
    "movep": "def m():\n  p0 = get_actual_tcp_pose()\n"
    f"  movep({_REL.format(0.1, 0, 0.05)}, a=1.2, v=0.25)\nend\n",
    "movec": "def m():\n  p0 = get_actual_tcp_pose()\n"
    f"  movec({_REL.format(0.05, 0.05, 0)}, {_REL.format(0.1, 0, 0)}, a=1.2, v=0.25)\nend\n",
    "servoj": "def m():\n  q = get_actual_joint_positions()\n  i = 0\n  while i < 250:\n"
    "    q[0] = q[0] + 0.002\n    servoj(q, t=0.002, lookahead_time=0.1, gain=300)\n"
    "    i = i + 1\n  end\nend\n",
    "speedj": "def m():\n  speedj([0.3, 0, 0, 0, 0, 0], a=1.4, t=0.5)\nend\n",
    "speedl": "def m():\n  speedl([0.05, 0, 0, 0, 0, 0], a=0.5, t=0.5)\nend\n",
    "movel r=0.02": "def m():\n  p0 = get_actual_tcp_pose()\n"
    f"  movel({_REL.format(0.05, 0, 0)}, a=1.2, v=0.25, r=0.02)\n"
    f"  movel({_REL.format(0.05, 0.05, 0)}, a=1.2, v=0.25, r=0.02)\n"
    "  movel(p0, a=1.2, v=0.25)\nend\n",
}
TICKS_AFTER_START = 10
MOVE_ROUNDS = 5
BLENDED = "movel r=0.02"  # also measured to its end: the blends start the next moves
MOVE_START_LIMIT_US = 1000.0
PERIOD_NS = 2_000_000  # the controller's tick
FLEET_BOOT_S = 240.0  # target 4: the longest an emulator of the fleet may take to serve


def move_starts(rounds: int = MOVE_ROUNDS) -> dict[str, dict[str, float]]:
    """Target 8, in this process: for each program of MOVE_PROGRAMS, loaded at rest from the
    home pose, the longest ``Controller.tick()`` from the program's first tick (where the move
    is issued and planned) to TICKS_AFTER_START after the one in which the arm starts to move
    (its target joint speeds leave zero) (microseconds, wall clock, that tick's own CPU time,
    and its place counted from the program's first tick), worst and median over
    ``rounds``, and the most CPU time one of those ticks took (the emulator's own work, whatever
    the machine's load); for BLENDED also the ticks after those, to the program's end. Every
    round resets the robot first. The controller has a planner thread, as in the emulator
    (controller/planning.py): a move starts in the first tick after its plan is ready. The
    ticks run on a 2 ms grid inside the tick gate, as the runner runs them: the planner works
    between them (back to back, it could only work during them)."""
    from rtde_emu.app import build_controller, build_plant
    from rtde_emu.config import Config
    from rtde_emu.controller.planning import TICK_GATE
    from rtde_emu.server.worker import DaemonWorker

    cfg = Config()
    c = build_controller(cfg, build_plant(cfg))
    # as the emulator runs it (app.py): moves planned on a thread of their own, and the GIL's
    # switch interval the app sets, so that the ticks measured here are the ones it would run
    c.planner = DaemonWorker("bench-planner")
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.0002)
    c.run_for(1.0)
    gc.freeze()  # as the emulator does once it has started (app.py)
    pc, cpu = time.perf_counter_ns, time.thread_time_ns
    names = [*MOVE_PROGRAMS, f"{BLENDED} to its end"]
    worst: dict[str, list[tuple[float, float, int]]] = {name: [] for name in names}
    most_cpu = dict.fromkeys(names, 0.0)
    for _ in range(rounds):
        for name, text in MOVE_PROGRAMS.items():
            c.reset()
            c.run_for(0.5)  # at rest at home again
            c.load_script(text)
            ticks: list[tuple[float, float]] = []
            started = None
            due = pc()
            while len(ticks) < 1500:
                # on the emulator's 2 ms grid, as its runner ticks: the planner works between
                # the ticks and gives way during them (controller/planning.py)
                due += PERIOD_NS
                t0, u0 = pc(), cpu()
                with TICK_GATE:
                    s = c.tick()
                ticks.append(((pc() - t0) / 1e3, (cpu() - u0) / 1e3))
                time.sleep(max(0.0, (due - pc()) / 1e9))
                if started is None and any(abs(v) > 1e-9 for v in s.target_qd):
                    started = len(ticks) - 1
                if started is None:
                    if len(ticks) >= 500:
                        break  # no motion within 1 s: none recorded (the table says so)
                    continue
                if len(ticks) == started + TICKS_AFTER_START + 1:
                    window = ticks  # from the program's first tick: a plan is made before
                    # the arm starts to move (while it holds), on the planner thread
                    worst[name].append(max((w, u, k) for k, (w, u) in enumerate(window)))
                    most_cpu[name] = max(most_cpu[name], *(u for _, u in window))
                    if name != BLENDED:
                        break
                elif s.runtime_state.name != "PLAYING":  # BLENDED ended
                    break
            if name == BLENDED and started is not None:
                later = ticks[started + TICKS_AFTER_START + 1 :] or [(0.0, 0.0)]
                w, u, k = max((w, u, k) for k, (w, u) in enumerate(later))
                worst[names[-1]].append((w, u, k + TICKS_AFTER_START + 1))
                most_cpu[names[-1]] = max(most_cpu[names[-1]], *(u for _, u in later))
    sys.setswitchinterval(switch)
    c.planner.shutdown(wait=False)
    out = {}
    for name, w in worst.items():
        if len(w) < rounds:
            out[name] = dict.fromkeys(("worst", "worst_cpu", "worst_at", "median", "cpu"), math.nan)
            continue
        wall, used, at = max(w)
        out[name] = {"worst": wall, "worst_cpu": used, "worst_at": at,
                     "median": statistics.median(x for x, _, _ in w), "cpu": most_cpu[name]}  # fmt: skip
    return out


@dataclass
class Row:
    target: str
    figure: str
    value: str
    goal: str = "-"
    met: bool | None = None  # None: a figure without a goal


def verdict(met: bool | None) -> str:
    return "" if met is None else "met" if met else "NOT MET"


def reference_figures(host: str, clients: int, seconds: float) -> StreamFigures:
    """The reference streamer on ``host``, measured by the probe with ``clients`` clients; the
    streamer runs only for that window."""
    ref = subprocess.Popen([str(build_reference()), host], stdout=subprocess.DEVNULL)
    try:
        time.sleep(0.3)
        return run_probe([f"{host}:{clients}"], seconds)[host]
    finally:
        stop(ref)


def fleet_hosts(base: str, n: int) -> list[str]:
    """The first ``n`` free addresses from ``base`` on."""
    prefix, first = base.rsplit(".", 1)
    hosts, k = [], int(first)
    while len(hosts) < n and k < 255:
        if free(f"{prefix}.{k}"):
            hosts.append(f"{prefix}.{k}")
        k += 1
    if len(hosts) < n:
        raise SystemExit(f"only {len(hosts)} free addresses from {base} on")
    return hosts


def start_fleet(hosts: list[str], procs: list[subprocess.Popen[bytes]]) -> list[int]:
    """Start an emulator on every host, each in its own session as ``rtde-emu fleet`` does, two
    at a time (a boot is mostly CPU); each goes into ``procs`` as soon as it runs, so that the
    caller stops it whatever happens next."""
    pids: list[int] = []
    failure: BaseException | None = None
    with ThreadPoolExecutor(2) as pool:
        # a boot beside robots that already take the whole machine at rest (16 on two cores
        # here) gets what their real-time tick threads leave: more than a lone boot's minute
        jobs = [
            pool.submit(start_emulator, h, new_session=True, timeout=FLEET_BOOT_S) for h in hosts
        ]
        for fut in jobs:
            try:
                proc = fut.result()[0]
            except BaseException as exc:  # SystemExit from start_emulator included
                failure = failure or exc
                continue
            procs.append(proc)
            pids.append(proc.pid)
    if failure is not None:
        raise failure
    return pids


USER_LOOP = """import os, sys
leader = os.getpid()
for _ in range(int(sys.argv[1]) - 1):
    if os.fork() == 0:
        break
while os.getpid() == leader or os.getppid() == leader:  # a child ends with the first
    for _ in range(100000):
        pass
"""


def busy_loops(n: int) -> subprocess.Popen[bytes]:
    """The user's CPU-bound job: ``n`` processes, each a pure-Python busy loop at normal
    priority, all in one session of their own (as a job started from the user's terminal).
    The first forks the others; :func:`stop_busy_loops` ends them all."""
    return subprocess.Popen([sys.executable, "-c", USER_LOOP, str(n)], start_new_session=True)


def stop_busy_loops(job: subprocess.Popen[bytes]) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(job.pid, signal.SIGTERM)
    stop(job)


def fleet_target(args: argparse.Namespace, procs: list[subprocess.Popen[bytes]],
                 keep: list[socket.socket], rows: list[Row], res: dict[str, Any]) -> None:  # fmt: skip
    """Target 4: the fleet alone, then beside the user's CPU-bound processes."""
    cores = os.cpu_count() or 1
    hosts = fleet_hosts(args.fleet_base, args.robots)
    print(f"target 4: {len(hosts)} emulators, {hosts[0]} ... {hosts[-1]}", flush=True)
    t0 = time.monotonic()
    pids = start_fleet(hosts, procs)
    print(f"  all up after {time.monotonic() - t0:.1f} s", flush=True)
    for h in hosts:
        keep.append(send_script(h, MOVEJ_LOOP))  # never read
    time.sleep(2.0)  # every arm moving
    spec = [f"{h}:1" for h in hosts]
    figs, alone = measure_window(spec, args.seconds, {"emulators": pids})
    loops = sum(playing(h) for h in hosts)
    n = len(hosts)
    for h in hosts:
        f = figs[h]
        rows.append(Row("4", f"robot {h}: missed / robot:wall",
                        f"{f.missed} / {f.robot_per_wall:.4f}", "0 / >= 0.999",
                        f.missed == 0 and f.robot_per_wall >= 0.999))  # fmt: skip
    missed = sum(f.missed for f in figs.values())
    clock = min(f.robot_per_wall for f in figs.values())
    closed = sum(f.closed for f in figs.values())
    emu = alone.groups["emulators"]
    rows += [
        Row("4", f"{n} robots: missed timestamps, all", str(missed), "0", missed == 0),
        Row("4", "  worst robot time / wall time", f"{clock:.4f}", ">= 0.999", clock >= 0.999),
        Row("4", "  RTDE connections closed by the robots", str(closed), "0", closed == 0),
        Row("4", "  robots still playing the movej loop", f"{loops} / {n}", f"{n} / {n}",
            loops == n),
        Row("4", f"  emulators' CPU, % of the machine ({cores} cores)", f"{emu:.1f} %",
            "<= 75 %", emu <= 75.0),
        Row("4", "  per robot, % of one core", f"{emu * cores / n:.1f} %"),
        Row("4", "  the probe / the rest of the machine", f"{alone.groups['probe']:.1f} / "
            f"{alone.rest:.1f} %"),
    ]  # fmt: skip
    res["fleet"] = {"n": n, "cores": cores, "missed": missed, "clock": clock, "closed": closed,
                    "loops": loops, "emulators": emu,
                    "rest": alone.rest + alone.groups["probe"]}  # fmt: skip
    print("target 4 (fleet) done", flush=True)

    k = args.user_procs
    job = busy_loops(k)
    try:
        time.sleep(1.0)
        figs, beside = measure_window(spec, args.seconds, {"emulators": pids, "user": [job.pid]})
        loops = sum(playing(h) for h in hosts)
    finally:
        stop_busy_loops(job)
    user = beside.groups["user"]
    free_share = 100.0 - emu  # what the fleet alone left
    others = beside.groups["probe"] + beside.rest  # competing with the user's processes too
    due = max(0.0, min(100.0 * k / cores, free_share - others))  # k processes: k cores at most
    missed2 = sum(f.missed for f in figs.values())
    clock2 = min(f.robot_per_wall for f in figs.values())
    rows += [
        Row("4", f"fairness: {k} CPU-bound user process(es), share", f"{user:.1f} %",
            f">= {due:.1f} %", user >= due - 1.0),
        Row("4", "  100 % - emulators' share (fleet alone)", f"{free_share:.1f} %"),
        Row("4", "  the probe and the rest of the machine", f"{others:.1f} %"),
        Row("4", "  emulators' share beside the user's", f"{beside.groups['emulators']:.1f} %"),
        Row("4", "  robots meanwhile: missed / worst robot:wall",
            f"{missed2} / {clock2:.4f}", "0 / >= 0.999", missed2 == 0 and clock2 >= 0.999),
        Row("4", "  robots still playing the movej loop", f"{loops} / {n}", f"{n} / {n}",
            loops == n),
    ]  # fmt: skip
    res["fairness"] = {"k": k, "user": user, "free": free_share, "others": others, "due": due}
    print("target 4 (fairness) done", flush=True)


SummaryRow = tuple[str, str, str, bool | None, str]  # figure, measured, goal, met, reference


def summary(res: dict[str, Any]) -> list[SummaryRow]:
    """The rows of issue #20's table, from the figures of the targets that ran."""
    out: list[SummaryRow] = []

    def row(
        figure: str, goal: str, key: str, measure: Callable[[Any], tuple[str, bool | None, str]]
    ) -> None:
        if key in res:
            value, met, ref = measure(res[key])
            out.append((figure, value, goal, met, ref))
        else:
            out.append((figure, "not run", goal, None, ""))

    def tick(t: dict[str, float]) -> tuple[str, bool, str]:
        return (f"{t['movel_median']:.0f} / {t['movel_p99']:.0f} us",
                t["movel_median"] <= 120 and t["movel_p99"] <= 300,
                f"at rest {t['rest_median']:.0f} / {t['rest_p99']:.0f} us; exact IK, cube awake, "
                f"2 steps every tick {t['ref_median']:.0f} / {t['ref_p99']:.0f} us; mean "
                f"{t['movel_mean'] / t['ref_mean']:.2f}x")  # fmt: skip

    def fleet(f: dict[str, Any]) -> tuple[str, bool, str]:
        closed = f", {f['closed']} closed" if f["closed"] else ""
        stopped = f", {f['n'] - f['loops']} not playing" if f["loops"] < f["n"] else ""
        return (f"{f['n']} robots: {f['missed']} missed{closed}{stopped}, robot:wall >= "
                f"{f['clock']:.4f}, emulators {f['emulators']:.1f} % of the machine",
                f["missed"] == 0 and not f["closed"] and f["loops"] == f["n"]
                and f["clock"] >= 0.999 and f["emulators"] <= 75.0,
                f"{f['cores']} cores; probe + other work {f['rest']:.1f} %")  # fmt: skip

    def fairness(u: dict[str, Any]) -> tuple[str, bool, str]:
        return (f"user {u['user']:.1f} % vs 100 % - emulators {u['free']:.1f} %",
                u["user"] >= u["due"] - 1.0,
                f"{u['k']} busy loop(s); probe + other work {u['others']:.1f} %, so "
                f"{u['due']:.1f} % due")  # fmt: skip

    def versus(
        limit: float, need_zero_missed: bool
    ) -> Callable[[Any], tuple[str, bool | None, str]]:
        def measure(r: dict[str, Any]) -> tuple[str, bool | None, str]:
            closed = f", {r['closed']} closed" if r.get("closed") else ""
            value = f"{r['missed']} missed{closed}, p99 {r['p99']:.3f} ms"
            if "ref_p99" not in r:
                return value, None, "no reference measured (target 6)"
            ratio = r["p99"] / r["ref_p99"]
            return (value,
                    ratio <= limit
                    and (not need_zero_missed or r["missed"] == 0 and not r.get("closed")),
                    f"reference {r['ref_p99']:.3f} ms: {ratio:.2f}x; robot:wall {r['clock']:.4f}")  # fmt: skip

        return measure

    def moves(m: dict[str, dict[str, float]]) -> tuple[str, bool, str]:
        over = [n for n, v in m.items() if not v["worst"] <= MOVE_START_LIMIT_US]
        name = max(m, key=lambda n: math.inf if math.isnan(m[n]["worst"]) else m[n]["worst"])
        worst = m[name]["worst"]
        value = (
            f"{name}: the arm did not move"
            if math.isnan(worst)
            else f"worst {worst:.0f} us ({name})"
        )
        busiest = max(m, key=lambda n: -1.0 if math.isnan(m[n]["cpu"]) else m[n]["cpu"])
        return (value, not over,
                ("over 1 ms: " + ", ".join(over) if over else "all under 1 ms")
                + f"; that tick's own CPU time {m[name]['worst_cpu']:.0f} us; the most CPU one"
                f" tick took: {m[busiest]['cpu']:.0f} us ({busiest})")  # fmt: skip

    row("host: a fixed MuJoCo step, paced on the 2 ms grid / back to back", "-", "host",
        lambda h: (f"{h['factor']:.2f}x", None, f"{h['paced']:.1f} / {h['b2b']:.1f} us: what "
                   "this machine adds to work that sleeps between ticks (context)"))  # fmt: skip
    row("tick during movel, median / p99 (target 1)", "<= 120 / 300 us", "tick", tick)
    row("N emulators, arms moving, 1 client each + unread 30003 (target 4)",
        "0 missed, robot:wall >= 0.999, <= 75 %", "fleet", fleet)  # fmt: skip
    row("fairness: the user's CPU-bound processes beside them (target 4)",
        "user >= 100 % - emulators", "fairness", fairness)  # fmt: skip
    row("1 robot, 20 v2 + 1 v1 clients: p99 |dt-2ms| (targets 3, 6)", "<= 1.5x the reference",
        "t3", versus(1.5, False))  # fmt: skip
    row("1 robot, 50 clients at 500 Hz (target 7)", "0 missed, p99 <= 2x the reference", "t7",
        versus(2.0, True))  # fmt: skip
    row(f"the tick that starts a move, {len(MOVE_PROGRAMS)} commands (target 8)",
        "no tick over 1 ms", "moves", moves)  # fmt: skip
    row("camera first frame after the ports open (target 5)", "<= 1 s", "camera",
        lambda c: (f"{c:.2f} s", c <= 1.0, "-"))  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="window of targets 3, 4, 6, 7")
    ap.add_argument("--clients", type=int, default=20, help="RTDE v2 clients of target 3")
    ap.add_argument("--clients50", type=int, default=50, help="RTDE v2 clients of target 7")
    ap.add_argument("--robots", type=int, default=16, help="emulators of target 4")
    ap.add_argument("--user-procs", type=int, default=os.cpu_count() or 1,
                    help="CPU-bound user processes beside the fleet (target 4; default one per core)")  # fmt: skip
    ap.add_argument("--host", default="127.0.0.240", help="emulator of targets 2, 3, 5, 7")
    ap.add_argument("--reference-host", default="127.0.0.241")
    ap.add_argument("--fleet-base", default="127.0.0.60", help="first address of target 4")
    ap.add_argument("--only", default="1,2,3,4,5,6,7,8", help="comma-separated targets to run")
    ap.add_argument("--probe", nargs="*", help=argparse.SUPPRESS)
    ap.add_argument("--warmup", type=float, default=1.0, help=argparse.SUPPRESS)
    ap.add_argument("--announce", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.probe is not None:
        probe_main(args.probe, args.seconds, args.warmup, args.announce)
        return
    only = {int(x) for x in args.only.split(",")}
    rows: list[Row] = []
    res: dict[str, Any] = {}  # the figures of the summary

    print(f"rtde_emu real-time headroom, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}", flush=True)  # fmt: skip
    if only & {1, 4, 8}:
        res["host"] = host_factor()
        h = res["host"]
        rows.append(Row("1,4,8", "host: a fixed MuJoCo step, paced / back to back (median)",
                        f"{h['paced']:.1f} / {h['b2b']:.1f} us = {h['factor']:.2f}x", "-"))  # fmt: skip
    if 1 in only:
        t = tick_costs(5000)
        res["tick"] = t
        rows += [
            Row("1", "tick at rest, median", f"{t['rest_median']:.0f} us", "<= 150 us",
                t["rest_median"] <= 150),
            Row("1", "tick at rest, p99", f"{t['rest_p99']:.0f} us", "<= 400 us",
                t["rest_p99"] <= 400),
            Row("1", "tick during movel, median", f"{t['movel_median']:.0f} us", "<= 120 us",
                t["movel_median"] <= 120),
            Row("1", "tick during movel, p99", f"{t['movel_p99']:.0f} us", "<= 300 us",
                t["movel_p99"] <= 300),
            Row("1", "reference movel tick (exact IK, cube awake, 2 steps a tick), median / p99",
                f"{t['ref_median']:.0f} / {t['ref_p99']:.0f} us", "-", None),
            Row("1", "movel tick, mean / the reference's mean",
                f"{t['movel_mean']:.0f} / {t['ref_mean']:.0f} us = "
                f"{t['movel_mean'] / t['ref_mean']:.2f}x", "-", None),
        ]  # fmt: skip
        print("target 1 done", flush=True)
    if 8 in only:
        moves = move_starts(MOVE_ROUNDS)
        res["moves"] = moves
        rows.append(Row("8", f"longest tick from a move's start ({MOVE_ROUNDS} rounds)",
                        "worst / median / most CPU"))  # fmt: skip
        for name, v in moves.items():
            if math.isnan(v["worst"]):
                rows.append(Row("8", f"{name}: the arm did not move", "-", "<= 1000 us", False))
                continue
            rows.append(Row("8", f"  {name}: worst at +{v['worst_at']}",
                            f"{v['worst']:.0f} / {v['median']:.0f} / {v['cpu']:.0f} us",
                            "<= 1000 us", v["worst"] <= MOVE_START_LIMIT_US))  # fmt: skip
        print("target 8 done", flush=True)

    procs: list[subprocess.Popen[bytes]] = []
    keep: list[object] = []
    try:
        if only & {2, 3, 5, 6, 7}:
            emu, opened = start_emulator(args.host)
            procs.append(emu)
            if 5 in only:
                ff = first_frame_s(args.host, opened)
                res["camera"] = ff
                rows.append(Row("5", "camera first frame after ports open", f"{ff:.2f} s",
                                "<= 1 s", ff <= 1.0))  # fmt: skip
            if 2 in only:
                time.sleep(2.0)  # start-up work done
                c = cpu_percent(emu.pid, 10.0)
                rows.append(Row("2", "CPU at rest, no client", f"{c:.1f} %", "<= 10 %", c <= 10))
            iscoin: list[object] = []  # the ISCoin-style client of targets 2, 3
            if only & {2, 3, 5, 6}:
                from tests.e2e.urbasic_client import UrbasicRtde

                urbasic = UrbasicRtde(args.host)
                urbasic.connect()
                iscoin.append(urbasic)
                iscoin.append(socket.create_connection((args.host, REALTIME_PORT)))  # never read
                dash = socket.create_connection((args.host, DASHBOARD_PORT))
                dash.recv(256)
                iscoin.append(dash)
                keep += iscoin
                if 2 in only:
                    time.sleep(1.0)
                    c = cpu_percent(emu.pid, 10.0)
                    rows.append(Row("2", "CPU with one ISCoin-style client", f"{c:.1f} %",
                                    "<= 25 %", c <= 25))  # fmt: skip
                    print("target 2 done", flush=True)
            sender: socket.socket | None = None  # the movej loop's 30003 connection
            if only & {3, 6}:
                ref_fig = None
                if 6 in only:
                    ref_fig = reference_figures(args.reference_host, args.clients, args.seconds)
                    print("reference done", flush=True)
                sender = send_script(args.host, MOVEJ_LOOP)
                keep.append(sender)
                camera = CameraReader(args.host) if 5 in only else None
                if camera is not None:
                    camera.start()
                time.sleep(1.0)
                lost0 = urbasic.lost_rtde_events
                cpu0, t0 = cpu_seconds(emu.pid), time.monotonic()
                fig = run_probe([f"{args.host}:{args.clients}"], args.seconds)[args.host]
                t1 = time.monotonic()
                loop = playing(args.host)
                cpu = 100.0 * (cpu_seconds(emu.pid) - cpu0) / (t1 - t0)
                n = args.clients
                lost = urbasic.lost_rtde_events - lost0
                rows += [
                    Row("3", f"{n} v2 + 1 v1 clients: p99 |dt-2ms|", f"{fig.p99_jitter_ms:.3f} ms",
                        "<= 0.5 ms", fig.p99_jitter_ms <= 0.5),
                    Row("3", "  largest gap", f"{fig.max_gap_ms:.2f} ms"),
                    Row("3", "  missed timestamps", str(fig.missed), "0", fig.missed == 0),
                    Row("3", "  robot time / wall time", f"{fig.robot_per_wall:.4f}", ">= 0.999",
                        fig.robot_per_wall >= 0.999),
                    Row("3", "  URBasic 'Lost some RTDE' events", str(lost), "0", lost == 0),
                    Row("3", "  emulator CPU", f"{cpu:.0f} %"),
                    Row("3", "  the movej loop still playing", str(loop), "True", loop),
                ]  # fmt: skip
                res["t3"] = {"missed": fig.missed, "p99": fig.p99_jitter_ms,
                             "clock": fig.robot_per_wall}  # fmt: skip
                if camera is not None:
                    camera.halt.set()
                    fps = camera.fps(t0 + 1.0, t1)
                    rows.append(Row("5", "camera frames/s at 640x480 during target 3",
                                    f"{fps:.1f}", ">= 15", fps >= 15))  # fmt: skip
                if ref_fig is not None:
                    p99 = fig.p99_jitter_ms / ref_fig.p99_jitter_ms
                    gap = fig.max_gap_ms / ref_fig.max_gap_ms
                    rows += [
                        Row("6", f"reference, {n} clients: p99 |dt-2ms|",
                            f"{ref_fig.p99_jitter_ms:.3f} ms"),
                        Row("6", "  largest gap", f"{ref_fig.max_gap_ms:.2f} ms"),
                        Row("6", "  missed timestamps", str(ref_fig.missed), "0",
                            ref_fig.missed == 0),
                        Row("6", "emulator / reference, p99", f"{p99:.2f}x", "<= 1.5x",
                            p99 <= 1.5),
                        Row("6", "emulator / reference, largest gap", f"{gap:.2f}x", "<= 1.5x",
                            gap <= 1.5),
                    ]  # fmt: skip
                    res["t3"]["ref_p99"] = ref_fig.p99_jitter_ms
                print("target 3 done", flush=True)
            if 7 in only:
                for k in iscoin:  # from here on, only the RTDE clients and the script sender
                    k.close()  # type: ignore[attr-defined]
                    keep.remove(k)
                if sender is not None:  # the arm at rest while the reference streams (as in 6)
                    dashboard(args.host, "stop")
                    sender.close()
                    keep.remove(sender)
                n = args.clients50
                ref_fig = reference_figures(args.reference_host, n, args.seconds)
                print(f"reference, {n} clients done", flush=True)
                sender = send_script(args.host, MOVEJ_LOOP)
                keep.append(sender)
                time.sleep(1.0)
                cpu0, t0 = cpu_seconds(emu.pid), time.monotonic()
                fig = run_probe([f"{args.host}:{n}"], args.seconds)[args.host]
                cpu = 100.0 * (cpu_seconds(emu.pid) - cpu0) / (time.monotonic() - t0)
                loop = playing(args.host)
                p99 = fig.p99_jitter_ms / ref_fig.p99_jitter_ms
                rows += [
                    Row("7", f"{n} v2 clients: missed timestamps", str(fig.missed), "0",
                        fig.missed == 0),
                    Row("7", "  p99 |dt-2ms|", f"{fig.p99_jitter_ms:.3f} ms"),
                    Row("7", "  largest gap", f"{fig.max_gap_ms:.2f} ms"),
                    Row("7", "  robot time / wall time", f"{fig.robot_per_wall:.4f}", ">= 0.999",
                        fig.robot_per_wall >= 0.999),
                    Row("7", "  RTDE connections closed by the robot", str(fig.closed), "0",
                        fig.closed == 0),
                    Row("7", "  emulator CPU", f"{cpu:.0f} %"),
                    Row("7", "  the movej loop still playing", str(loop), "True", loop),
                    Row("7", f"reference, {n} clients: p99 |dt-2ms|",
                        f"{ref_fig.p99_jitter_ms:.3f} ms"),
                    Row("7", "  largest gap / missed", f"{ref_fig.max_gap_ms:.2f} ms / "
                        f"{ref_fig.missed}"),
                    Row("7", "emulator / reference, p99", f"{p99:.2f}x", "<= 2x", p99 <= 2.0),
                ]  # fmt: skip
                res["t7"] = {"missed": fig.missed, "closed": fig.closed, "p99": fig.p99_jitter_ms,
                             "clock": fig.robot_per_wall, "ref_p99": ref_fig.p99_jitter_ms}  # fmt: skip
                print("target 7 done", flush=True)
            for k in keep:
                k.close()  # type: ignore[attr-defined]
            keep.clear()
            stop(emu)
        if 4 in only:
            fleet_target(args, procs, keep, rows, res)  # type: ignore[arg-type]
    finally:
        for k in keep:
            try:
                k.close()  # type: ignore[attr-defined]
            except OSError:
                pass
        for p in procs:
            stop(p)
        # the figures measured so far, also when a later target could not run
        print(f"\n{'target':<7} {'figure':<48} {'value':>25}  {'goal':<14} met")
        for r in rows:
            print(f"{r.target:<7} {r.figure:<48} {r.value:>25}  {r.goal:<14} {verdict(r.met)}")
        print(f"load at the end: {os.getloadavg()[0]:.2f}")
        print("\nIssue #20, 'Twice the robots per core while they move':\n")
        print("| figure | measured | goal | met | reference / context |")
        print("|---|---|---|---|---|")
        for figure, value, goal, met, ref in summary(res):
            cells = (figure, value, goal, verdict(met) or "-", ref or "-")
            print("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")


if __name__ == "__main__":
    main()
