#!/usr/bin/env python3
"""The tick's cost per arm, at rest and moving, side by side with the UR3e in the same run.

Run from the repository root (one command, about a minute)::

    .venv/bin/python bench/arms.py                  # every arm, 3000 ticks per figure
    .venv/bin/python bench/arms.py --samples 10000 --arms ur3e,ur5e,ur20

For each arm: ``Controller.tick()`` in this process with the MuJoCo plant and the default scene
(the arm generated from its table, the scene scaled to its reach), median and p99 in
microseconds, at rest and during a movel loop (the same loop as bench/headroom.py target 1),
and the ratio of the medians to the UR3e's measured in the same run, interleaved round by round
so that the machine's background load falls on every arm alike. Goal (the every-arm issue):
no bigger model more than 10 % over the UR3e.
"""

from __future__ import annotations

import argparse
import statistics
import time

import _root  # noqa: F401 - puts the repository root on sys.path

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.mujoco_plant import DEFAULT_SCENE, MujocoPlant
from rtde_emu.physics.robots import ARMS, robot_model

MOVEL_LOOP = (
    "def lloop():\n  while True:\n"
    "    movel(pose_trans(get_actual_tcp_pose(), p[0.1, 0.0, 0.05, 0, 0, 0]), a=1.2, v=0.25)\n"
    "    movel(pose_trans(get_actual_tcp_pose(), p[-0.1, 0.0, -0.05, 0, 0, 0]), a=1.2, v=0.25)\n"
    "  end\nend\n"
)


def _measure(c: Controller, n: int) -> list[float]:
    pc = time.perf_counter_ns
    out = []
    for _ in range(n):
        t = pc()
        c.tick()
        out.append((pc() - t) / 1e3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--samples", type=int, default=3000, help="ticks per figure and arm")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    ap.add_argument("--arms", default=",".join(a.key for a in ARMS))
    args = ap.parse_args()
    arms = [robot_model(k) for k in args.arms.split(",")]
    if arms[0].key != "ur3e":
        arms.insert(0, robot_model("ur3e"))
    rest: dict[str, list[float]] = {a.key: [] for a in arms}
    moving: dict[str, list[float]] = {a.key: [] for a in arms}
    ctrls = {}
    for a in arms:
        c = Controller(MujocoPlant(DEFAULT_SCENE, arm=a), model=a)
        c.run_for(1.0)  # the plant comes to rest
        ctrls[a.key] = c
    per = max(1, args.samples // args.rounds)
    for _ in range(args.rounds):
        for a in arms:
            rest[a.key] += _measure(ctrls[a.key], per)
    for a in arms:
        c = ctrls[a.key]
        c.load_script(MOVEL_LOOP)
        c.run_for(0.1)
    for _ in range(args.rounds):
        for a in arms:
            c = ctrls[a.key]
            moving[a.key] += _measure(c, per)
            state = c.snapshot()
            if state.runtime_state.name != "PLAYING" or state.safety_mode.name != "NORMAL":
                raise SystemExit(f"{a.key}: the movel loop stopped ({state.safety_mode.name})")

    def pct(xs: list[float], p: float) -> float:
        s = sorted(xs)
        return s[int(p * (len(s) - 1))]

    ref_r = statistics.median(rest["ur3e"])
    ref_m = statistics.median(moving["ur3e"])
    print("| arm | rest median / p99 us | vs UR3e | movel median / p99 us | vs UR3e |")
    print("|---|---|---|---|---|")
    for a in arms:
        r, m = rest[a.key], moving[a.key]
        print(
            f"| {a.name} | {statistics.median(r):.0f} / {pct(r, 0.99):.0f} | "
            f"{statistics.median(r) / ref_r:.2f}x | "
            f"{statistics.median(m):.0f} / {pct(m, 0.99):.0f} | "
            f"{statistics.median(m) / ref_m:.2f}x |"
        )
    print("goal: every arm within 1.10x of the UR3e (medians, same run)")


if __name__ == "__main__":
    main()
