"""Motion timing table and IK cost.

Runs movej/movel programs through the controller on the 2 ms robot clock (kinematic plant, so
the figures are the planner's, not the machine's) and prints, per case, UR's formula, the
measured duration and the error; then the cost of one ``ik_nearest`` call.

    .venv/bin/python bench/motion_timing.py
"""

from __future__ import annotations

import math
import time

import _root  # noqa: F401 - puts the repository root on sys.path
import numpy as np

from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.robots import UR3E
from rtde_emu.state import RuntimeState

JOINT = [  # name, joint offsets from home, a, v, t
    ("movej long trapezoid", (0.5, -0.2, 0.15, 0.0, 0.1, -0.3), 5.0, 1.0, 0.0),
    ("movej 1 rad base, defaults", (1.0, 0, 0, 0, 0, 0), 1.4, 1.05, 0.0),
    ("movej short triangle", (0.05, 0.0, -0.02, 0.0, 0.0, 0.0), 1.4, 1.05, 0.0),
    ("movej wrist-led", (0.0, 0.0, 0.0, -1.0, 0.4, 0.0), 8.0, 2.5, 0.0),
    ("movej long, t=0.8", (0.5, -0.2, 0.15, 0.0, 0.1, -0.3), 5.0, 1.0, 0.8),
    ("movej short, t=0.6", (0.05, 0.0, -0.02, 0.0, 0.0, 0.0), 1.4, 1.05, 0.6),
]
LINEAR = [  # name, TCP offset from home, a, v, t
    ("movel long trapezoid", (0.08, 0.03, -0.05), 2.0, 0.25, 0.0),
    ("movel 10 cm, defaults", (0.1, 0.0, 0.0), 1.2, 0.25, 0.0),
    ("movel short triangle", (0.01, -0.01, 0.0), 1.2, 0.25, 0.0),
    ("movel long, t=0.8", (0.08, 0.03, -0.05), 2.0, 0.25, 0.8),
]


def ur_time(d: float, a: float, v: float, t: float) -> float:
    if t > 0:
        return t
    return d / v + v / a if d > v * v / a else 2 * math.sqrt(d / a)


def measure(text: str) -> float:
    c = Controller(KinematicPlant())
    c.load_script(text)
    c.tick()
    start = c.time_s
    while c.snapshot().runtime_state is RuntimeState.PLAYING:
        c.tick()
    return c.time_s - start


def main() -> None:
    print(f"{'case':30} {'expected s':>11} {'measured s':>11} {'error %':>8}")
    for name, dq, a, v, t in JOINT:
        goal = [h + d for h, d in zip(HOME_Q, dq, strict=True)]
        expected = ur_time(max(abs(x) for x in dq), a, v, t)
        got = measure(f"movej({goal}, a={a}, v={v}, t={t})")
        print(f"{name:30} {expected:11.4f} {got:11.4f} {100 * (got - expected) / expected:8.2f}")
    p0 = kin.fk_tcp(UR3E, HOME_Q)
    for name, dp, a, v, t in LINEAR:
        goal = [p0[0] + dp[0], p0[1] + dp[1], p0[2] + dp[2], *p0[3:]]
        expected = ur_time(math.dist((0, 0, 0), dp), a, v, t)
        got = measure(f"movel(p{goal}, a={a}, v={v}, t={t})")
        print(f"{name:30} {expected:11.4f} {got:11.4f} {100 * (got - expected) / expected:8.2f}")
    rng = np.random.default_rng(0)
    qs = rng.uniform(-math.pi, math.pi, (2000, 6))
    poses = [kin.fk_tcp(UR3E, q) for q in qs]
    t0 = time.perf_counter()
    for q, pose in zip(qs, poses, strict=True):
        kin.ik_nearest(UR3E, pose, q + 0.01)
    per_call = (time.perf_counter() - t0) / len(qs)
    print(f"\nik_nearest: {per_call * 1e6:.1f} µs per call (mean of {len(qs)} random poses)")


if __name__ == "__main__":
    main()
