"""What every robustness benchmark runs beside its load, and the table of figures it prints.

:class:`Run` starts a real emulator (tests/fuzz/harness.py), a reference streamer
(bench/reference_streamer.c) and the monitor process (tests/fuzz/monitor.py: RTDE clients at
500 Hz on both, dashboard probes), then, in threads of the benchmark:

* the *delivery prober*: connect, send a program, close at once (no read), in turn on 30001,
  30002 and 30003, every ``delivery_period`` seconds. Each program has its own name and moves
  the arm to the other of two poses, so the arm is moving all along. A program counts as
  delivered when a 30001 listener sees ``PROGRAM_XXX_STARTED <name>``, as refused when it sees
  a runtime exception naming it, as lost when neither comes within ``DELIVERY_TIMEOUT_S``;
* the *sampler*: the process's resident memory, open descriptors and threads every second.

:meth:`Run.finish` stops the probes, counts the log (lines, the most repeated cause per window
of 10 s), sends SIGTERM and times the exit, and :func:`table` prints figures 2 to 6 (and 8)
of the robustness issue, with the machine's load.
"""

from __future__ import annotations

import atexit
import json
import os
import re
import socket
import subprocess
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rtde_emu.protocol import primary
from tests.fuzz.harness import (
    Emulator,
    MonitorProcess,
    build_reference,
    claim_address,
    wait_port,
)
from tests.support.launcher import stop_process
from tests.support.primary import PrimaryListener

DELIVERY_TIMEOUT_S = 60.0
POSES = ("[0.4, -1.3, 1.3, -1.6, -1.6, 0.3]", "[-0.4, -1.8, 1.8, -1.6, -1.6, -0.3]")
PROBER_PREFIX = "dlv_"
_LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d),\d+ (\w+) ([\w.]+): (.*)$")


def loadavg() -> str:
    return " ".join(open("/proc/loadavg").read().split()[:3])


@dataclass
class Delivery:
    tries: int = 0
    delivered: int = 0
    refused: int = 0
    by_port: Counter[int] = field(default_factory=Counter)
    pending: dict[str, tuple[float, int]] = field(default_factory=dict)
    lost: list[str] = field(default_factory=list)
    connect_errors: int = 0


class Run:
    def __init__(self, emulator_args: list[str], *, clients: int = 10, delivery_period: float = 0.05,
                 log_level: str = "INFO") -> None:  # fmt: skip
        self.load_at_start = loadavg()
        self.uptime_at_start = subprocess.run(
            ["uptime"], capture_output=True, text=True
        ).stdout.strip()
        self.emu = Emulator(emulator_args, log_level=log_level)
        self.host = self.emu.host
        self.ref_claim = claim_address(avoid=[self.host])
        ref_bin = build_reference()
        self.reference = None
        if ref_bin is not None:
            self.reference = subprocess.Popen([str(ref_bin), self.ref_claim.host],
                                              stdout=subprocess.DEVNULL)  # fmt: skip
            wait_port(self.ref_claim.host, 30004)
        # two processes: the dashboard probes must not wait behind 5,000 RTDE packages a second
        self.monitor = MonitorProcess(
            self.host,
            reference=self.ref_claim.host if self.reference else None,
            clients=clients,
            dashboard=False,
        )
        self.dashboard_monitor = MonitorProcess(self.host, clients=0)
        self.delivery = Delivery()
        self.delivery_period = delivery_period
        self.samples: list[tuple[float, int, int]] = []  # (t, rss kB, fds)
        self._stop = threading.Event()
        self._lock = threading.Lock()  # the delivery prober's pending programs
        self._threads: list[threading.Thread] = []
        self.baseline_clients = 0
        self.started = time.monotonic()
        atexit.register(self._cleanup)  # Ctrl-C or a crash of the benchmark: no orphans

    def _cleanup(self) -> None:
        for proc in (self.monitor.process, self.dashboard_monitor.process, self.reference,
                     self.emu.process):  # fmt: skip
            if proc is not None and proc.poll() is None:
                stop_process(proc)

    # ------------------------------------------------------------------ probes
    def start_probes(self, delivery: bool = True) -> None:
        self._threads.append(threading.Thread(target=self._sample, daemon=True))
        if delivery:
            self._listener = PrimaryListener(self.host)
            self._threads.append(threading.Thread(target=self._deliver, daemon=True))
            self._threads.append(threading.Thread(target=self._listen, daemon=True))
        for t in self._threads:
            t.start()
        time.sleep(1.0)
        self.baseline_clients = len(self.emu.world()["clients"])
        self.monitor.reset()
        self.dashboard_monitor.reset()

    def mark(self, label: str) -> None:
        self.monitor.mark(label)
        self.dashboard_monitor.mark(label)

    def _sample(self) -> None:
        while not self._stop.wait(1.0):
            try:
                self.samples.append(
                    (time.monotonic() - self.started, self.emu.rss_kb(), self.emu.fd_count())
                )
            except OSError:
                return

    def _deliver(self) -> None:
        d = self.delivery
        n = 0
        while not self._stop.wait(self.delivery_period):
            port = (30001, 30002, 30003)[n % 3]
            name = f"{PROBER_PREFIX}{n}"
            text = (f"def {name}():\n  write_output_integer_register(0, {n % 100000})\n"
                    f"  movej({POSES[n % 2]}, a=1.4, v=1.05)\nend\n")  # fmt: skip
            n += 1
            try:
                with socket.create_connection((self.host, port), timeout=10) as s:
                    s.sendall(text.encode())
            except OSError:
                d.connect_errors += 1
                continue
            with self._lock:
                d.tries += 1
                d.by_port[port] += 1
                d.pending[name] = (time.monotonic(), port)

    def _listen(self) -> None:
        d = self.delivery
        while not self._stop.is_set() or d.pending:
            try:
                msgs = self._listener.poll(0.2)
            except (OSError, ConnectionError):
                time.sleep(0.5)
                try:
                    self._listener = PrimaryListener(self.host)
                except OSError:
                    return
                continue
            with self._lock:
                self._settle(msgs)
            if self._stop.is_set() and time.monotonic() > self._stop_at + DELIVERY_TIMEOUT_S:
                with self._lock:
                    d.lost += list(d.pending)
                    d.pending.clear()

    def _settle(self, msgs: list[primary.PrimaryMessage]) -> None:
        """Match the robot's messages to the prober's programs (call with the lock held)."""
        d = self.delivery
        for m in msgs:
            text = getattr(m, "text", "")
            if isinstance(m, primary.KeyMessage) and m.title == "PROGRAM_XXX_STARTED":
                if d.pending.pop(text, None) is not None:
                    d.delivered += 1
            elif isinstance(m, primary.RuntimeExceptionMessage) and PROBER_PREFIX in text:
                for name in [k for k in d.pending if f"{k}:" in text or text.endswith(k)]:
                    d.pending.pop(name)
                    d.refused += 1
        now = time.monotonic()
        for name, (t, _port) in list(d.pending.items()):
            if now - t > DELIVERY_TIMEOUT_S:
                d.pending.pop(name)
                d.lost.append(name)

    # ------------------------------------------------------------------ end
    def finish(self, extra: dict[str, Any] | None = None,
               before_stop: Callable[[], None] | None = None) -> dict[str, Any]:  # fmt: skip
        """Stop the probes, take the last figures, then SIGTERM (after ``before_stop``: the
        storm opens its sockets again, so that the exit is timed with them open)."""
        monitor = {**self.monitor.figures(), **self.dashboard_monitor.figures()}
        self._stop_at = time.monotonic()
        self._stop.set()
        for t in self._threads:
            t.join(DELIVERY_TIMEOUT_S + 5)
        alive = self.emu.alive()
        clients_end = None
        nofile = None
        if alive:
            time.sleep(1.0)
            clients_end = len(self.emu.world()["clients"])
            nofile = self.emu.nofile_limits()[0]
        self.monitor.close()
        self.dashboard_monitor.close()
        if before_stop is not None and alive:
            before_stop()
        code, exit_s = self.emu.stop()
        if self.reference is not None:
            stop_process(self.reference)
        self.ref_claim.release()
        return {
            "load_start": self.load_at_start,
            "load_end": loadavg(),
            "uptime": self.uptime_at_start,
            "seconds": round(time.monotonic() - self.started),
            "alive_to_the_end": alive,
            "monitor": monitor,
            "delivery": self.delivery,
            "samples": self.samples,
            "clients": (self.baseline_clients, clients_end),
            "log": log_figures(self.emu.log()),
            "exit": (code, exit_s),
            "nofile": nofile,
            **(extra or {}),
        }


def log_figures(log: str) -> dict[str, Any]:
    """Lines, bytes, and the most repeated cause within one 10 s window."""
    windows: Counter[tuple[str, str]] = Counter()
    first = None
    for line in log.splitlines():
        m = _LOG_TIME.match(line)
        if not m:
            continue
        stamp = time.mktime(time.strptime(m.group(1), "%Y-%m-%d %H:%M:%S"))
        first = first or stamp
        window = str(int((stamp - first) // 10))
        windows[(window, re.sub(r"'[^']*'|\d+", "#", f"{m.group(3)} {m.group(4)}")[:120])] += 1
    worst = windows.most_common(1)
    return {
        "lines": log.count("\n"),
        "bytes": len(log),
        "tracebacks": log.count("Traceback"),
        "summaries": log.count("more messages held back"),
        "worst_cause_per_10s": (worst[0][1], worst[0][0][1]) if worst else (0, ""),
    }


def rss_growth(samples: list[tuple[float, int, int]], warmup_s: float) -> tuple[float, int, int]:
    """(growth %, RSS after the warm-up, RSS at the end), from the sampler's series."""
    after = [r for t, r, _ in samples if t >= warmup_s]
    if len(after) < 2:
        return float("nan"), 0, 0
    base = min(after[: max(1, len(after) // 10)])
    end = sorted(after[-max(1, len(after) // 10) :])[len(after[-max(1, len(after) // 10) :]) // 2]
    return 100.0 * (end - base) / base, base, end


def _per_client(stats: dict[str, Any]) -> str:
    if not stats.get("clients"):
        return "-"
    return f"{stats['gaps_over_6ms'] / stats['clients']:.1f}"


def table(title: str, f: dict[str, Any], rows_extra: list[tuple[str, str, str, str]] = ()) -> str:  # type: ignore[assignment]
    """Figures 2-6 (and 8) as a table: target, what, value, goal."""
    m = f["monitor"]
    robot, ref = m.get("robot", {}), m.get("reference", {})
    ping, fresh = m.get("dashboard_ping", {}), m.get("dashboard_new_connection", {})
    d: Delivery = f["delivery"]
    growth, base, end = rss_growth(f["samples"], f.get("warmup_s", 30.0))
    fds = max((x for _, _, x in f["samples"]), default=0)
    log = f["log"]
    code, exit_s = f["exit"]
    rows = [
        (
            "2",
            "emulator alive to the end, exit status",
            f"{f['alive_to_the_end']}, {code}",
            "True, 0",
        ),
        (
            "2",
            f"RTDE monitor ({robot.get('clients')} clients at 500 Hz): missed ticks",
            str(robot.get("missed")),
            "0",
        ),
        (
            "2",
            "largest arrival gap, robot / reference (ms)",
            f"{robot.get('max_gap_ms')} / {ref.get('max_gap_ms', '-')}",
            "<= 6",
        ),
        (
            "2",
            "gaps over 6 ms per client, robot / reference",
            f"{_per_client(robot)} / {_per_client(ref)}",
            "0",
        ),
        (
            "2",
            "p99 |dt - 2 ms|, robot / reference (ms)",
            f"{robot.get('p99_jitter_ms')} / {ref.get('p99_jitter_ms', '-')}",
            "~ reference",
        ),
        (
            "2",
            "dashboard robotmode every 50 ms: max / p99 latency (ms), failures",
            f"{ping.get('max_ms')} / {ping.get('p99_ms')}, {ping.get('failures')}",
            "<= 100, 0",
        ),
        (
            "2",
            "new dashboard client every 1 s: max latency (ms), failures",
            f"{fresh.get('max_ms')}, {fresh.get('failures')}",
            "<= 100, 0",
        ),
        *rows_extra,
        (
            "3",
            "open descriptors, most seen / soft limit",
            f"{fds} / {f.get('nofile') or '-'}",
            "< limit",
        ),
        (
            "4",
            "resident memory after warm-up -> end (kB), growth",
            f"{base} -> {end}, {growth:+.1f} %",
            "<= 5 %",
        ),
        (
            "4",
            "robot's clients before / after (no leaked connections)",
            f"{f['clients'][0]} / {f['clients'][1]}",
            "equal",
        ),
        ("5", "log: lines, bytes", f"{log['lines']}, {log['bytes']}", "bounded"),
        (
            "5",
            "most repeated cause in one 10 s window (lines; the filter's own windows straddle these)",
            f"{log['worst_cause_per_10s'][0]}",
            "<= 10",
        ),
        (
            "5",
            "summary lines (causes counted), tracebacks",
            f"{log['summaries']}, {log['tracebacks']}",
            "-, 0",
        ),
        (
            "6",
            "connect-send-close on 30001-30003 with the arm moving: tries",
            f"{d.tries} ({', '.join(f'{p}: {n}' for p, n in sorted(d.by_port.items()))})",
            ">= 1000",
        ),
        (
            "6",
            "delivered / refused with a message / lost",
            f"{d.delivered} / {d.refused} / {len(d.lost)}",
            "- / - / 0",
        ),
        ("8", "SIGTERM to exit (s)", f"{exit_s:.3f}", "<= 1"),
    ]
    w = max(len(r[1]) for r in rows)
    out = [f"{title}", f"  machine load (1/5/15 min) at start {f['load_start']}, at end {f['load_end']}; "
           f"{os.cpu_count()} cores; {f['seconds']} s", ""]  # fmt: skip
    out.append(f"  {'#':2} {'figure':{w}}  {'value':>30}  goal")
    for target, what, value, goal in rows:
        out.append(f"  {target:2} {what:{w}}  {value:>30}  {goal}")
    if robot.get("worst"):
        out.append("")
        out.append("  worst robot gaps (ms, s into the run, what was going on): "
                   + json.dumps(robot["worst"][:5]))  # fmt: skip
    if ping.get("worst"):
        out.append("  worst dashboard latencies: " + json.dumps(ping["worst"][:5]))
    if d.lost:
        out.append(f"  lost programs: {d.lost[:20]}")
    return "\n".join(out)
