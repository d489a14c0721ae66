"""How long movej / movel take when run by the controller, against UR's trapezoid formula."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.kinematics import fk_tcp
from rtde_emu.physics.robots import UR3E
from rtde_emu.state import RuntimeState, SafetyMode
from tests.support.controller import program_time

TICK = 0.002


def ur_duration(d: float, a: float, v: float, t: float) -> float:
    """UR's move time for a leading-axis (or TCP) distance d: t if given, else the trapezoid."""
    if t > 0.0:
        return t
    return d / v + v / a if d > v * v / a else 2.0 * math.sqrt(d / a)


JOINT_CASES = [
    # (name, dq, a, v, t): robot time is kept short (each tick also runs the whole controller)
    ("long_trapezoid", (0.5, -0.2, 0.15, 0.0, 0.1, -0.3), 5.0, 1.0, 0.0),
    ("short_triangle", (0.05, 0.0, -0.02, 0.0, 0.0, 0.0), 1.4, 1.05, 0.0),
    ("wrist_led_trapezoid", (0.0, 0.0, 0.0, -1.0, 0.4, 0.0), 8.0, 2.5, 0.0),
    ("long_with_t", (0.5, -0.2, 0.15, 0.0, 0.1, -0.3), 5.0, 1.0, 0.8),
    ("short_with_t", (0.05, 0.0, -0.02, 0.0, 0.0, 0.0), 1.4, 1.05, 0.6),
]


@pytest.mark.parametrize(
    ("dq", "a", "v", "t"), [c[1:] for c in JOINT_CASES], ids=[c[0] for c in JOINT_CASES]
)
def test_movej_takes_urs_time(dq: tuple[float, ...], a: float, v: float, t: float) -> None:
    c = Controller(KinematicPlant())
    goal = [h + d for h, d in zip(HOME_Q, dq, strict=True)]
    measured = program_time(c, f"movej({goal}, a={a}, v={v}, t={t})")
    expected = ur_duration(max(abs(x) for x in dq), a, v, t)
    # the program's start and end each cost a tick or two around the motion itself
    assert measured == pytest.approx(expected, rel=0.02, abs=3 * TICK)
    assert np.allclose(c.snapshot().actual_q, goal, atol=1e-6)


LINEAR_CASES = [
    # (name, dp, a, v, t)
    ("long_trapezoid", (0.08, 0.03, -0.05), 2.0, 0.25, 0.0),
    ("short_triangle", (0.01, -0.01, 0.0), 1.2, 0.25, 0.0),
    ("long_with_t", (0.08, 0.03, -0.05), 2.0, 0.25, 0.8),
    ("short_with_t", (0.01, -0.01, 0.0), 1.2, 0.25, 0.5),
]


@pytest.mark.parametrize(
    ("dp", "a", "v", "t"), [c[1:] for c in LINEAR_CASES], ids=[c[0] for c in LINEAR_CASES]
)
def test_movel_takes_urs_time(dp: tuple[float, float, float], a: float, v: float, t: float) -> None:
    c = Controller(KinematicPlant())
    start = fk_tcp(UR3E, HOME_Q)
    goal = [start[0] + dp[0], start[1] + dp[1], start[2] + dp[2], *start[3:]]
    measured = program_time(c, f"movel(p{goal}, a={a}, v={v}, t={t})")
    expected = ur_duration(math.dist(dp, (0, 0, 0)), a, v, t)
    assert measured == pytest.approx(expected, rel=0.02, abs=3 * TICK)
    assert np.allclose(c.snapshot().actual_TCP_pose[:3], goal[:3], atol=1e-6)


def test_speed_slider_stretches_the_controller_move() -> None:
    c = Controller(KinematicPlant())
    c.apply_rtde_inputs({"speed_slider_mask": 1, "speed_slider_fraction": 0.5})
    goal = [h + d for h, d in zip(HOME_Q, (0.3, 0, 0, 0, 0, 0), strict=True)]
    measured = program_time(c, f"movej({goal}, a=5.0, v=1.0)")
    assert measured == pytest.approx(2 * ur_duration(0.3, 5.0, 1.0, 0.0), rel=0.02)


def test_movej_beyond_the_joint_limits_is_refused_before_moving() -> None:
    c = Controller(KinematicPlant())
    goal = list(HOME_Q)
    goal[0] = 7.0  # past +2 pi on the base
    assert c.load_script(f"movej({goal}, a=1.4, v=1.05)") is not None
    for _ in range(3):
        c.tick()
    s = c.snapshot()
    assert s.runtime_state is RuntimeState.STOPPED
    assert np.allclose(s.actual_q, HOME_Q, atol=1e-9)
    texts = [m.text for m in c.drain_messages(0)]
    assert any("Position close to joint limits" in t for t in texts), texts
    assert s.safety_mode is SafetyMode.NORMAL
