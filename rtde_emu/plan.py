"""``rtde-emu plan [--robot MODEL]``: what a move will do, without starting the server.

Plans ``movej`` or ``movel`` exactly as the controller does (same planner, same 2 ms steps, the
arm's own joint speed limits, kinematics and URScript defaults: ``--robot ur20``) and prints
the duration, the peak joint speeds and accelerations, the IK branch of the goal and, for
``movel``, how far the TCP strays from the straight line.

IK branch names follow the three sign choices of UR's closed-form IK (up to 8 solutions):
* shoulder ``front``/``back``: which of the two base angles that put the wrist-2 centre in the
  arm plane (q1 = atan2(p05) + pi/2 -/+ acos(d4/r)); ``front`` is the one of the home pose;
* elbow ``up``/``down``: the sign of sin(q3) (``up`` at the home pose, q3 = +pi/2);
* wrist ``positive``/``negative``: the sign of sin(q5).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rtde_emu.controller.controller import HOME_Q
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.robots import MODELS, UR3E, RobotModel, robot_model
from rtde_emu.physics.trajectory import (
    JointMotion,
    LinearMotion,
    MotionError,
    plan_movej,
    plan_movel,
)
from rtde_emu.state import TICK_S


@dataclass(frozen=True, slots=True)
class PlanReport:
    kind: str
    duration_s: float
    peak_qd: tuple[float, ...]
    peak_qdd: tuple[float, ...]
    q_goal: tuple[float, ...]
    branch: str
    max_line_deviation_m: float | None


def ik_branch(model: RobotModel, q: Sequence[float]) -> str:
    """Name the closed-form IK branch that ``q`` lies on (see the module docstring)."""
    flange = kin.fk_flange(model, q)
    p05 = flange[:3, 3] - model.dh_d[5] * flange[:3, 2]  # wrist-2 centre
    delta = math.remainder(q[0] - math.atan2(p05[1], p05[0]) - math.pi / 2, 2 * math.pi)
    shoulder = "front" if delta >= 0 else "back"
    elbow = "up" if math.sin(q[2]) >= 0 else "down"
    wrist = "positive" if math.sin(q[4]) >= 0 else "negative"
    return f"shoulder {shoulder}, elbow {elbow}, wrist {wrist}"


def plan(
    kind: str,
    target: Sequence[float],
    *,
    start: Sequence[float] = HOME_Q,
    a: float | None = None,
    v: float | None = None,
    t: float = 0.0,
    tcp: Sequence[float] = (0.0,) * 6,
    model: RobotModel = UR3E,
) -> PlanReport:
    """Plan one move and step it to the end on the controller's 2 ms grid."""
    q0 = np.asarray(start, dtype=float)
    motion: JointMotion | LinearMotion
    if kind == "movej":
        motion = plan_movej(
            q0,
            np.asarray(target, dtype=float),
            a or model.default_joint_accel,
            v or model.default_joint_speed,
            t,
            model=model,
        )
    elif kind == "movel":
        motion = plan_movel(
            model,
            q0,
            list(target),
            a or model.default_tool_accel,
            v or model.default_tool_speed,
            t,
            tcp=tcp,
        )
    else:
        raise ValueError(f"unknown move {kind!r} (movej or movel)")
    p0 = np.array(kin.fk_tcp(model, q0, tcp)[:3])
    p1 = np.array(target[:3], dtype=float) if kind == "movel" else None
    peak_qd = np.zeros(6)
    peak_qdd = np.zeros(6)
    deviation = 0.0
    steps = 0
    q = q0
    while not motion.done:
        q, qd, qdd = motion.step(TICK_S)
        steps += 1
        peak_qd = np.maximum(peak_qd, np.abs(qd))
        peak_qdd = np.maximum(peak_qdd, np.abs(qdd))
        if p1 is not None:
            p = np.array(kin.fk_tcp(model, q, tcp)[:3])
            line = p1 - p0
            length = float(np.linalg.norm(line))
            if length > 1e-12:
                off = p - p0
                deviation = max(
                    deviation, float(np.linalg.norm(off - np.dot(off, line) / length**2 * line))
                )
    return PlanReport(
        kind=kind,
        duration_s=steps * TICK_S,
        peak_qd=tuple(float(x) for x in peak_qd),
        peak_qdd=tuple(float(x) for x in peak_qdd),
        q_goal=tuple(float(x) for x in q),
        branch=ik_branch(model, [float(x) for x in q]),
        max_line_deviation_m=deviation if kind == "movel" else None,
    )


def format_report(r: PlanReport) -> str:
    deg = 180 / math.pi
    lines = [
        f"{r.kind}: duration {r.duration_s:.3f} s",
        "  peak joint speed  [deg/s] " + " ".join(f"{x * deg:7.2f}" for x in r.peak_qd),
        "  peak joint accel [deg/s²] " + " ".join(f"{x * deg:7.1f}" for x in r.peak_qdd),
        "  goal joints       [rad]   " + " ".join(f"{x:7.4f}" for x in r.q_goal),
        f"  IK branch  {r.branch}",
    ]
    if r.max_line_deviation_m is not None:
        lines.append(
            f"  max deviation from the straight line {r.max_line_deviation_m * 1e3:.4f} mm"
        )
    return "\n".join(lines)


def main(argv: Sequence[str]) -> int:
    p = argparse.ArgumentParser(prog="rtde-emu plan", description=__doc__.splitlines()[0])
    p.add_argument("kind", choices=("movej", "movel"))
    p.add_argument(
        "target",
        type=float,
        nargs=6,
        help="6 joint values [rad] (movej) or a pose x y z rx ry rz (movel)",
    )
    p.add_argument(
        "--from", dest="start", type=float, nargs=6, default=list(HOME_Q), help="start joints [rad]"
    )
    p.add_argument("-a", type=float, default=None, help="acceleration (rad/s² or m/s²)")
    p.add_argument("-v", type=float, default=None, help="speed (rad/s or m/s)")
    p.add_argument("-t", type=float, default=0.0, help="duration [s]; overrides a and v")
    p.add_argument(
        "--robot",
        type=_robot,
        default=UR3E,
        metavar="MODEL",
        help="the arm, by URSim's model name (case-insensitive; default ur3e): "
        + ", ".join(MODELS),
    )
    a = p.parse_args(list(argv))
    try:
        report = plan(a.kind, a.target, start=a.start, a=a.a, v=a.v, t=a.t, model=a.robot)
    except (MotionError, ValueError) as exc:
        print(f"rtde-emu plan: {exc}")
        return 1
    print(f"{a.robot.name}: " + format_report(report))
    return 0


def _robot(text: str) -> RobotModel:
    try:
        return robot_model(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
