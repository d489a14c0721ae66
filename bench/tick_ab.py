"""The controller's tick, this tree against another one (a reference commit), side by side.

    git worktree add /tmp/ref <commit>
    .venv/bin/python bench/tick_ab.py /tmp/ref [--loop movej|movel] [--rounds 5] [--ticks 3000]
        [--paced]

Each round runs one process per tree, one after the other (interleaved, so that the machine's
drift falls on both alike): a controller at rest in the built-in scene, then the loop of
bench/headroom.py (``MOVEJ_LOOP`` or ``MOVEL_LOOP``) for 1 s, then ``--ticks`` ticks measured
by the tick thread's own CPU time. ``--paced`` runs them on the emulator's 2 ms grid (sleeping
between ticks, as the runner does: caches and the CPU cool down in between, and a tick costs
more than back to back). Prints each round's mean and median per tree and the ratio of the
means of all rounds.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import statistics, sys, time
root, loop, n, paced = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"
sys.path[:0] = [root, root + "/bench"]
import headroom
from rtde_emu.app import build_controller, build_plant
from rtde_emu.config import Config
cfg = Config()
c = build_controller(cfg, build_plant(cfg))
c.run_for(0.5)
c.load_script(headroom.MOVEJ_LOOP if loop == "movej" else headroom.MOVEL_LOOP)
c.run_for(1.0)
xs, due = [], time.perf_counter()
for _ in range(n):
    due += 0.002
    t = time.thread_time_ns()
    c.tick()
    xs.append((time.thread_time_ns() - t) / 1e3)
    if paced:
        time.sleep(max(0.0, due - time.perf_counter()))
assert c.snapshot().runtime_state.name == "PLAYING", "the loop is not running"
print(statistics.fmean(xs), statistics.median(xs))
"""


def _round(root: Path, loop: str, ticks: int, paced: bool) -> tuple[float, float]:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(root), loop, str(ticks), "1" if paced else "0"],
        cwd=root, check=True, capture_output=True, text=True,
    ).stdout.split()  # fmt: skip
    return float(out[0]), float(out[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("reference", type=Path, help="the other tree (a worktree of a commit)")
    ap.add_argument("--loop", choices=("movej", "movel"), default="movej")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--paced", action="store_true", help="ticks on the 2 ms grid")
    a = ap.parse_args()
    ref = a.reference.resolve()
    means: dict[str, list[float]] = {"this": [], "reference": []}
    for k in range(a.rounds):
        for name, root in (("reference", ref), ("this", ROOT)):
            mean, median = _round(root, a.loop, a.ticks, a.paced)
            means[name].append(mean)
            print(
                f"round {k + 1} {name:9s} mean {mean:6.1f} us  median {median:6.1f} us", flush=True
            )
    this, other = statistics.fmean(means["this"]), statistics.fmean(means["reference"])
    print(f"{a.loop} tick, thread CPU, mean of {a.rounds} rounds: this {this:.1f} us, "
          f"reference {other:.1f} us, ratio {this / other:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
