"""The long fuzz: thousands of bad inputs on every port of one real emulator, with figures.

    .venv/bin/python bench/fuzz.py                    # 1,000 inputs per port (about 40 min)
    .venv/bin/python bench/fuzz.py --examples 200     # shorter
    .venv/bin/python bench/fuzz.py --seed 7 --ports dashboard,rtde

The same protocol-aware strategies and checks as the bounded run in the suite
(tests/fuzz/inputs.py), with bigger floods, lines and programs. Four groups run at once, each
in its own process: the dashboard, the gripper, RTDE + HTTP, and the script ports 30001-30003
with their read-only copies (one after the other: their checks count the robot's messages).
Meanwhile (tests/fuzz/probes.py) an RTDE monitor with 10 clients at 500 Hz beside a reference
streamer, dashboard probes, and a prober that connects, sends a program and closes, 1,000 times
or more, on 30001-30003, with the arm moving. At the end: figures 2-6 and 8 of the robustness
issue, and every input the robot answered wrongly (with the seed to run it again).
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import random
import signal
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path

from _root import ROOT

GROUPS = {
    "dashboard": ["dashboard"],
    "gripper": ["gripper"],
    "rtde+http": ["rtde", "http"],
    "scripts": ["primary", "secondary", "realtime", "primary-ro", "secondary-ro", "realtime-ro"],
}


def worker(host: str, pid: int, log: str, ports: list[str], examples: int, seed: int) -> None:
    """One group's ports, one after the other; JSON lines on stdout (marks, results)."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hseed

    from tests.fuzz.harness import Emulator
    from tests.fuzz.inputs import PORTS, FuzzContext
    from tests.fuzz.probes import PROBER_PREFIX

    emu = Emulator.attach(host, pid, Path(log))
    ctx = FuzzContext(emu, big=True, reply_timeout=30.0, ignore_text=PROBER_PREFIX,
                      ignore_fields=frozenset({"runtime_state"}))  # fmt: skip
    ctx.start()
    for port in ports:
        strategy, exercise = PORTS[port]
        failures: list[str] = []
        count = [0]

        @settings(max_examples=examples, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck),
                  phases=[Phase.generate], report_multiple_bugs=True)  # fmt: skip
        @given(strategy(True))
        def run(case: object) -> None:
            count[0] += 1
            print(json.dumps({"mark": f"{port} #{count[0]}: {case.describe()}"}), flush=True)  # type: ignore[attr-defined]
            try:
                exercise(ctx, case)  # type: ignore[arg-type]
                ctx.check_state(f"{port} input ({case.describe()})")  # type: ignore[attr-defined]
            except Exception as exc:  # noqa: BLE001 - every wrong answer is a figure, go on
                failures.append(f"{type(exc).__name__}: {str(exc)[:600]} | case {case!r}"[:1500])
                if not emu.alive():
                    raise

        try:
            hseed(seed)(run)()
        except Exception:  # noqa: BLE001 - the emulator died: say so
            failures.append("run stopped: " + traceback.format_exc()[-1500:])
        print(json.dumps({"port": port, "examples": count[0], "failures": failures}), flush=True)
        if not emu.alive():
            break
    ctx.close()


def main() -> None:
    faulthandler.register(signal.SIGUSR1)  # kill -USR1 PID: where is it?
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--examples", type=int, default=1000, help="inputs per port (default 1000)")
    ap.add_argument("--seed", type=int, default=None, help="hypothesis seed (default random)")
    ap.add_argument("--ports", default="", help="only these ports (comma separated)")
    ap.add_argument(
        "--worker", nargs=4, metavar=("HOST", "PID", "LOG", "PORTS"), help=argparse.SUPPRESS
    )
    a = ap.parse_args()
    seed = a.seed if a.seed is not None else random.randrange(1 << 30)
    if a.worker:
        host, pid, log, ports = a.worker
        worker(host, int(pid), log, ports.split(","), a.examples, seed)
        return

    from tests.fuzz.probes import Run, table

    only = set(filter(None, a.ports.split(",")))
    print(f"bench/fuzz.py: {a.examples} inputs per port, seed {seed}", flush=True)
    run = Run([], clients=10, delivery_period=0.5)
    print(f"emulator on {run.host} (pid {run.emu.pid}), log {run.emu.log_path}", flush=True)
    run.start_probes()
    results: list[dict[str, object]] = []
    procs = []
    for group, ports in GROUPS.items():
        ports = [p for p in ports if not only or p in only]
        if not ports:
            continue
        procs.append(subprocess.Popen(
            [sys.executable, __file__, "--examples", str(a.examples), "--seed", str(seed),
             "--worker", run.host, str(run.emu.pid), str(run.emu.log_path), ",".join(ports)],
            cwd=ROOT, stdout=subprocess.PIPE, text=True,
        ))  # fmt: skip

    def relay(p: subprocess.Popen[str]) -> None:
        assert p.stdout is not None
        for line in p.stdout:
            msg = json.loads(line)
            if "mark" in msg:
                run.mark(msg["mark"])
            else:
                results.append(msg)
                print(f"  {msg['port']}: {msg['examples']} inputs, {len(msg['failures'])} answered "
                      f"wrongly ({time.monotonic() - run.started:.0f} s)", flush=True)  # fmt: skip
                for failure in msg["failures"]:  # at once: a long run may be cut short
                    print(f"    {failure}", flush=True)

    relays = [threading.Thread(target=relay, args=(p,)) for p in procs]
    for t in relays:
        t.start()
    for p in procs:
        p.wait()
    for t in relays:
        t.join()
    inputs = sum(int(r["examples"]) for r in results)  # type: ignore[call-overload]
    wrong = [(r["port"], f) for r in results for f in r["failures"]]  # type: ignore[union-attr]
    f = run.finish({"warmup_s": 30.0})
    rows = [
        ("2", "inputs sent (ports fuzzed)", f"{inputs} ({len(results)})", ">= 1000 per port"),
        ("2", "inputs answered wrongly or changing the robot's state", str(len(wrong)), "0"),
    ]
    print()
    print(table(f"bench/fuzz.py, seed {seed}: figures", f, rows))
    for port, failure in wrong[:30]:
        print(f"\n  [{port}] {failure}")


if __name__ == "__main__":
    main()
