"""Per-tick cost of force mode, freedrive and direct torque next to position control doing the
same physical thing (UR3e, default scene, MuJoCo plant awake in every case).

    PYTHONPATH=. python bench/force.py [seconds per round] [rounds]    # defaults 0.2 40

Each case runs a URScript loop that commands every cycle, and each mode is compared with a
position-control reference in the same physical situation, so that the excess is what the
mode's controller costs:

* force mode in free air (pressing 1 N downwards, 1 cm/s at most, far above the table) against
  a ``servoj`` in free air: the force controller's own cost;
* force mode pressing 10 N on the table, against the same reference: the controller plus the
  physics of the tool's contacts (position control cannot stand in contact: there a touch is a
  collision and a protective stop);
* freedrive following a 10 N push, against a ``servoj`` holding the arm against the same push;
* direct torque of zero (the arm holds by gravity compensation), against a ``servoj`` in free
  air.

A round's figure is its mean CPU time of ``Controller.tick()`` (this thread's,
``time.thread_time``: other processes on the machine do not count in it, a wall clock would
charge them to whichever case ran beside them) after a warm-up; the cases alternate round by
round, so that what load remains reaches every case alike. Printed: the median of the rounds
and their floor (10th percentile: the rounds least disturbed by the machine; on a shared VM a
round's CPU time still varies by +-20 % with what runs beside it, and the floor is the
steadier figure of what the code itself costs). Defaults: 40 rounds of 0.2 s.
"""

from __future__ import annotations

import statistics
import sys
import time

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.mujoco_plant import MujocoPlant

PUSH = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0]
PRESS = (
    "def b():\n  p0 = get_actual_tcp_pose()\n"
    "  movel(p[p0[0], p0[1], 0.005, p0[3], p0[4], p0[5]], a=0.5, v=0.2)\n  while True:\n"
    "    force_mode(p[0,0,0,0,0,0], [0,0,1,0,0,0], [0,0,-10,0,0,0], 2, [0.1,0.1,0.1,1,1,1])\n"
    "    sync()\n  end\nend\n"
)
SERVO_HOLD = (
    "def b():\n  q = get_actual_joint_positions()\n  s = 1\n  while True:\n"
    "    q[5] = q[5] + s * 0.00001\n    s = -s\n    servoj(q, t=0.002)\n  end\nend\n"
)
# a setpoint that moves by a micro-radian keeps the plant awake and out of its hold (a hold
# of the same joints would let it sleep, and a sleeping plant costs nothing)
FLOAT = (
    "def b():\n  p0 = get_actual_tcp_pose()\n  while True:\n"
    "    force_mode(p[0,0,0,0,0,0], [0,0,1,0,0,0], [0,0,-1,0,0,0], 2, [0.1,0.1,0.01,1,1,1])\n"
    "    sync()\n  end\nend\n"
)
FREEDRIVE = "def b():\n  freedrive_mode()\n  while True:\n    sync()\n  end\nend\n"
FREEDRIVE_Z = (  # only z free: the x push moves nothing, the arm holds as under position control
    "def b():\n  freedrive_mode(freeAxes=[0,0,1,0,0,0])\n  while True:\n    sync()\n  end\nend\n"
)
TORQUE = (
    "def b():\n  while True:\n    direct_torque([0,0,0,0,0,0], friction_comp=True)\n  end\nend\n"
)


def _controller(script: str, push: list[float] | None) -> Controller:
    c = Controller(MujocoPlant())
    c.run_for(0.1)
    c.load_script(script)
    c.run_for(2.0)  # warm-up: the press reaches the table, a movej its goal
    if push is not None:
        c.push(push, 0.3)
        c.tick()
    return c


def _round(c: Controller, push: list[float] | None, seconds: float) -> float:
    n = round(seconds / 0.002)
    t0 = time.thread_time()
    for _ in range(n):
        c.tick()
        if push is not None and c.plant.push is None:  # type: ignore[attr-defined]
            c.push(push, 0.3)
    return (time.thread_time() - t0) / n * 1e6


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 0.2
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 40
    free = "position, free air (servoj)"
    cases = {  # name: (controller, push, reference name)
        free: (_controller(SERVO_HOLD, None), None, None),
        "position, pushed (servoj)": (_controller(SERVO_HOLD, PUSH), PUSH, None),
        "force mode, free air": (_controller(FLOAT, None), None, free),
        "force mode 10 N on the table": (_controller(PRESS, None), None, free),
        "freedrive, z free, x push": (
            _controller(FREEDRIVE_Z, PUSH),
            PUSH,
            "position, pushed (servoj)",
        ),
        "freedrive + push (moves)": (
            _controller(FREEDRIVE, PUSH),
            PUSH,
            "position, pushed (servoj)",
        ),
        "direct_torque 0": (_controller(TORQUE, None), None, free),
    }
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(rounds):
        for name, (c, push, _ref) in cases.items():
            samples[name].append(_round(c, push, seconds))
    median = {name: statistics.median(v) for name, v in samples.items()}
    floor = {name: statistics.quantiles(v, n=10)[0] for name, v in samples.items()}
    print(f"{'':28s} {'median':>8s} {'floor':>8s}   (us per tick; over position control)")
    for name, (_c, _push, ref) in cases.items():
        extra = ""
        if ref is not None:
            extra = (
                f"  median {median[name] - median[ref]:+7.1f}, floor "
                f"{floor[name] - floor[ref]:+7.1f} over {ref}"
            )
        print(f"{name:28s} {median[name]:8.1f} {floor[name]:8.1f}{extra}")


if __name__ == "__main__":
    main()
