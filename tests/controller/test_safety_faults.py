"""Fault injection through the controller: protective, safeguard and emergency stops.

Each is checked in what a client sees: the snapshot (RTDE safety_mode, safety_status_bits,
robot_mode, runtime state) and the safety-mode robot messages that go out on 30001.
"""

from __future__ import annotations

import math

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.modes import PROTECTIVE_UNLOCK_DELAY_S
from rtde_emu.state import (
    MessageKind,
    RobotMode,
    RuntimeState,
    SafetyMode,
    SafetyStatusBit,
)
from tests.support.controller import do, kinematic

LONG_MOVE = (
    "def far():\n"
    "  movej([1.5, -1.2, 1.0, -1.4, -1.5, 0.3], a=0.5, v=0.3)\n"
    '  textmsg("arrived")\n'
    "end\n"
)


def safety_messages(c: Controller) -> list[tuple[str, int]]:
    return [(m.text, m.code) for m in c.drain_messages(0) if m.kind is MessageKind.SAFETY]


def start_long_move(c: Controller) -> None:
    c.load_script(LONG_MOVE)
    c.run_for(0.3)
    assert c.snapshot().runtime_state is RuntimeState.PLAYING
    assert any(abs(v) > 0.01 for v in c.snapshot().actual_qd)


def test_injected_protective_stop_halts_the_program_and_unlocks_after_five_seconds() -> None:
    c = kinematic()
    start_long_move(c)
    do(c, c.protective_stop("Protective stop (fault injection)"))  # type: ignore[arg-type]
    s = c.run_for(0.5)
    assert s.safety_mode is SafetyMode.PROTECTIVE_STOP
    assert s.safety_status_bits & SafetyStatusBit.PROTECTIVE_STOPPED
    assert s.runtime_state is RuntimeState.STOPPED and not s.is_program_running
    assert max(abs(v) for v in s.actual_qd) < 1e-6
    expected = ("Protective stop (fault injection)", int(SafetyMode.PROTECTIVE_STOP))
    assert expected in safety_messages(c)
    assert do(c, c.unlock_protective_stop()) is False  # type: ignore[arg-type]
    c.run_for(PROTECTIVE_UNLOCK_DELAY_S)
    assert do(c, c.unlock_protective_stop()) is True  # type: ignore[arg-type]
    assert c.snapshot().safety_status_bits == SafetyStatusBit.NORMAL_MODE


def test_safeguard_stop_pauses_the_program_which_resumes_with_play_after_reset() -> None:
    c = kinematic()
    start_long_move(c)
    assert do(c, c.safeguard_stop()) is True  # type: ignore[arg-type]
    s = c.run_for(0.6)
    assert s.safety_mode is SafetyMode.SAFEGUARD_STOP
    assert s.safety_status_bits & SafetyStatusBit.SAFEGUARD_STOPPED
    assert s.robot_mode is RobotMode.RUNNING  # category 2: still powered
    assert s.runtime_state is RuntimeState.PAUSED
    assert s.is_program_running  # RTDE program-running bit and dashboard "running" stay true
    assert max(abs(v) for v in s.actual_qd) < 1e-6
    held = s.actual_q
    assert do(c, c.play_program()) is False  # type: ignore[arg-type]  # refused while stopped
    assert c.run_for(0.2).actual_q == held
    assert do(c, c.safeguard_reset()) is True  # type: ignore[arg-type]
    assert c.snapshot().safety_mode is SafetyMode.NORMAL
    assert c.run_for(0.2).actual_q == held  # the program waits for play
    assert do(c, c.play_program()) is True  # type: ignore[arg-type]
    s = c.run_for(0.6)
    assert s.runtime_state is RuntimeState.PLAYING and s.actual_q != held
    codes = [code for _, code in safety_messages(c)]
    assert codes == [int(SafetyMode.SAFEGUARD_STOP), int(SafetyMode.NORMAL)]


def test_emergency_stop_powers_off_and_power_on_is_refused_until_released() -> None:
    c = kinematic()
    start_long_move(c)
    assert do(c, c.emergency_stop()) is True  # type: ignore[arg-type]
    s = c.run_for(0.1)
    assert s.safety_mode is SafetyMode.ROBOT_EMERGENCY_STOP
    bits = s.safety_status_bits
    assert bits & SafetyStatusBit.ROBOT_EMERGENCY_STOPPED
    assert bits & SafetyStatusBit.EMERGENCY_STOPPED
    assert s.robot_mode is RobotMode.POWER_OFF and not s.is_program_running
    assert do(c, c.power_on()) is False  # type: ignore[arg-type]
    assert c.snapshot().robot_mode is RobotMode.POWER_OFF
    assert do(c, c.emergency_release()) is True  # type: ignore[arg-type]
    s = c.snapshot()
    assert s.safety_mode is SafetyMode.NORMAL and s.robot_mode is RobotMode.POWER_OFF
    assert do(c, c.power_on()) is True  # type: ignore[arg-type]
    assert do(c, c.brake_release()) is True  # type: ignore[arg-type]
    assert c.run_for(2.0).robot_mode is RobotMode.RUNNING
    codes = [code for _, code in safety_messages(c)]
    assert codes == [int(SafetyMode.ROBOT_EMERGENCY_STOP), int(SafetyMode.NORMAL)]


def test_releases_without_a_stop_are_refused_and_change_nothing() -> None:
    c = kinematic()
    assert do(c, c.safeguard_reset()) is False  # type: ignore[arg-type]
    assert do(c, c.emergency_release()) is False  # type: ignore[arg-type]
    do(c, c.protective_stop("x"))  # type: ignore[arg-type]
    assert do(c, c.safeguard_stop()) is False  # type: ignore[arg-type]
    assert c.snapshot().safety_mode is SafetyMode.PROTECTIVE_STOP


class _Diverging:
    """A motion whose setpoint turns NaN, then infinite, on given ticks (the guard's cases)."""

    done = False
    speed_scale = 1.0

    def __init__(self, q0: list[float], bad_at: int, bad: float, in_speed: bool) -> None:
        self.q, self.n, self.bad_at, self.bad, self.in_speed = list(q0), 0, bad_at, bad, in_speed

    def step(self, dt: float) -> tuple[list[float], list[float], list[float]]:
        self.n += 1
        q, qd = list(self.q), [0.0] * 6
        if self.n >= self.bad_at:
            (qd if self.in_speed else q)[3] = self.bad
        return q, qd, [0.0] * 6


def test_a_motion_that_produces_a_non_finite_setpoint_is_a_protective_stop_the_arm_holds() -> None:
    for bad, in_speed in ((float("nan"), False), (float("inf"), True), (-float("inf"), False)):
        c = kinematic()
        c.run_for(0.1)
        held = list(c.snapshot().target_q)
        c.arm.motion = _Diverging(held, 5, bad, in_speed)  # type: ignore[assignment]
        c.run_for(0.1)
        s = c.snapshot()
        assert s.safety_mode is SafetyMode.PROTECTIVE_STOP, (bad, in_speed)
        assert all(math.isfinite(v) for v in s.target_q + s.actual_q)
        assert max(abs(a - b) for a, b in zip(s.target_q, held, strict=True)) < 1e-9
        texts = [t for t, _ in safety_messages(c)]
        assert texts == ["Motion planner produced a non-finite joint setpoint"], texts
