"""The controller, driven tick by tick (robot time only; no test waits on the wall clock)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.physics.kinematics import fk_tcp
from rtde_emu.physics.robots import UR3E
from rtde_emu.state import (
    MessageKind,
    RobotMode,
    RobotStatusBit,
    RuntimeState,
    SafetyMode,
    SafetyStatusBit,
)
from tests.support.controller import kinematic, run_until


def load(c: Controller, text: str) -> None:
    """Load ``text`` and run one tick, whatever becomes of it (refused, a syntax error)."""
    assert c.load_script(text) is not None
    c.tick()


def test_timestamps_sit_on_an_exact_2ms_grid() -> None:
    c = kinematic()
    stamps = [c.tick().timestamp for _ in range(2000)]
    diffs = np.diff(stamps)
    assert np.all(np.abs(diffs - 0.002) < 1e-12)
    assert stamps[-1] == pytest.approx(4.0, abs=1e-12)


def test_boots_ready_by_default_and_powered_off_on_cold_boot() -> None:
    s = kinematic().tick()
    assert s.robot_mode is RobotMode.RUNNING and s.safety_mode is SafetyMode.NORMAL
    assert s.robot_status_bits & RobotStatusBit.POWER_ON
    cold = kinematic(cold_boot=True).tick()
    assert cold.robot_mode is RobotMode.POWER_OFF
    assert not cold.robot_status_bits & RobotStatusBit.POWER_ON


def test_movej_program_runs_with_ur_trapezoid_timing_and_reports_program_state() -> None:
    c = kinematic()
    goal = [0.5, -1.2, 1.0, -1.4, -1.5, 0.3]
    load(c, f"def move_j():\n    movej({goal}, a=1.4, v=1.05, r=0)\nend\n")
    s = c.snapshot()
    assert s.runtime_state is RuntimeState.PLAYING
    assert s.robot_status_bits & RobotStatusBit.PROGRAM_RUNNING
    t = run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED)
    d = max(abs(g - h) for g, h in zip(goal, HOME_Q, strict=True))
    a, v = 1.4, 1.05
    expected = d / v + v / a if d > v * v / a else 2 * math.sqrt(d / a)
    assert t == pytest.approx(expected, rel=0.02, abs=0.01)
    assert np.allclose(c.snapshot().actual_q, goal, atol=1e-6)
    assert not c.snapshot().robot_status_bits & RobotStatusBit.PROGRAM_RUNNING


def test_movel_ends_at_the_pose_and_get_inverse_kin_matches_fk() -> None:
    c = kinematic()
    start = fk_tcp(UR3E, HOME_Q)
    goal = [start[0] + 0.05, start[1] - 0.03, start[2] - 0.05, *start[3:]]
    load(c, f"movel(p{goal}, a=1.2, v=0.25)")
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED)
    assert np.allclose(c.snapshot().actual_TCP_pose[:3], goal[:3], atol=1e-6)
    load(
        c,
        "def ik():\n"
        f"  kin = get_inverse_kin(p{goal}, {list(HOME_Q)}, maxPositionError=1e-10, maxOrientationError=1e-10)\n"
        "  write_output_float_register(0, kin[0])\n  write_output_float_register(1, kin[1])\n"
        "  write_output_float_register(2, kin[2])\n  write_output_float_register(3, kin[3])\n"
        "  write_output_float_register(4, kin[4])\n  write_output_float_register(5, kin[5])\n"
        "end\n",
    )
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED)
    q = c.snapshot().output_double_registers[:6]
    assert np.allclose(fk_tcp(UR3E, q)[:3], goal[:3], atol=1e-9)


def test_register_writes_show_in_the_same_tick_snapshot() -> None:
    c = kinematic()
    load(
        c,
        "def r():\n  write_output_boolean_register(0, True)\n  write_output_integer_register(1, 42)\n  sync()\nend\n",
    )
    s = c.snapshot()
    assert s.output_bit_registers & 1
    assert s.output_int_registers[1] == 42


def test_new_program_replaces_the_running_one_and_its_motion_stops() -> None:
    c = kinematic()
    load(c, "def far():\n  movej([3.0, -1.57, 1.57, -1.57, -1.57, 0], a=1.4, v=1.05)\nend\n")
    c.run_for(0.5)
    assert c.snapshot().program_name == "far"
    load(c, "def other():\n  sleep(0.2)\nend\n")
    assert c.snapshot().program_name == "other"
    run_until(c, lambda s: max(abs(v) for v in s.target_qd) < 1e-9, timeout_s=2.0)
    assert c.snapshot().actual_q[0] < 1.5  # never reached the old target


def test_stopj_decelerates_the_arm_to_rest() -> None:
    c = kinematic()
    load(c, "def far():\n  movej([3.0, -1.57, 1.57, -1.57, -1.57, 0], a=1.4, v=1.05)\nend\n")
    c.run_for(1.0)
    assert abs(c.snapshot().target_qd[0]) > 0.9
    load(c, "stopj(2.0)")
    t = run_until(c, lambda s: max(abs(v) for v in s.target_qd) < 1e-9, timeout_s=2.0)
    assert t == pytest.approx(1.05 / 2.0, abs=0.05)


def test_movej_to_an_unreachable_pose_is_a_runtime_error_and_the_robot_does_not_move() -> None:
    c = kinematic()
    before = c.snapshot().actual_q
    seq = c.last_message_seq
    load(c, "def bad():\n  movej(p[2.0, 0, 0, 0, 3.14, 0], a=1.2, v=0.25)\nend\n")
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED, timeout_s=1.0)
    c.run_for(0.1)
    assert c.snapshot().actual_q == before
    errors = [m for m in c.drain_messages(seq) if m.kind is MessageKind.RUNTIME_EXCEPTION]
    assert errors and errors[0].line == 2
    assert c.snapshot().safety_mode is SafetyMode.NORMAL


def test_movel_to_an_unreachable_pose_is_a_protective_stop_with_a_warning_code() -> None:
    # URSim: movel(p[10,0,0,0,0,0]) "will trigger a warning and protective stop" (UR's client
    # library tests); the program ends and nothing after the move runs
    c = kinematic()
    before = c.snapshot().actual_q
    seq = c.last_message_seq
    load(c, 'def bad():\n  movel(p[2.0, 0, 0, 0, 3.14, 0], a=1.2, v=0.25)\n  textmsg("no")\nend\n')
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED, timeout_s=1.0)
    c.run_for(0.1)
    assert c.snapshot().actual_q == before
    assert c.snapshot().safety_mode is SafetyMode.PROTECTIVE_STOP
    msgs = c.drain_messages(seq)
    codes = [(m.code, m.level) for m in msgs if m.kind is MessageKind.ERROR_CODE]
    assert codes == [(153, 2)]
    assert not [m for m in msgs if m.kind in (MessageKind.RUNTIME_EXCEPTION, MessageKind.TEXT)]


def test_syntax_error_is_reported_with_line_and_column_and_nothing_runs() -> None:
    c = kinematic()
    seq = c.last_message_seq
    load(c, "def broken():\n  x = = 1\nend\n")
    msgs = [m for m in c.drain_messages(seq) if m.kind is MessageKind.RUNTIME_EXCEPTION]
    assert msgs and msgs[0].line == 2 and msgs[0].column > 0
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


def test_textmsg_is_published() -> None:
    c = kinematic()
    seq = c.last_message_seq
    load(c, 'textmsg("hello ", 42)')
    c.run_for(0.01)
    texts = [m.text for m in c.drain_messages(seq) if m.kind is MessageKind.TEXT]
    assert texts == ["hello 42"]


def test_programs_do_not_start_while_powered_off() -> None:
    c = kinematic(cold_boot=True)
    load(c, "def m():\n  movej([0.5, -1.57, 1.57, -1.57, -1.57, 0])\nend\n")
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


def test_power_on_and_brake_release_reach_running() -> None:
    c = kinematic(cold_boot=True)
    c.power_on()
    c.brake_release()
    t = run_until(c, lambda s: s.robot_mode is RobotMode.RUNNING, timeout_s=5.0)
    assert t > 0.5  # passes through POWER_ON and IDLE


def test_protective_stop_halts_program_and_unlock_waits_five_seconds() -> None:
    c = kinematic()
    load(c, "def far():\n  movej([3.0, -1.57, 1.57, -1.57, -1.57, 0], a=1.4, v=1.05)\nend\n")
    c.run_for(0.5)
    c.protective_stop("test stop")
    c.tick()
    s = c.snapshot()
    assert s.safety_mode is SafetyMode.PROTECTIVE_STOP
    assert s.safety_status_bits & SafetyStatusBit.STOPPED_DUE_TO_SAFETY
    assert s.runtime_state is RuntimeState.STOPPED
    run_until(c, lambda s: max(abs(v) for v in s.target_qd) < 1e-9, timeout_s=1.0)
    fut = c.unlock_protective_stop()
    c.tick()
    assert fut.result() is False
    c.run_for(5.0)
    fut = c.unlock_protective_stop()
    c.tick()
    assert fut.result() is True and c.snapshot().safety_mode is SafetyMode.NORMAL


def test_rtde_inputs_reach_script_registers_in_the_next_tick() -> None:
    c = kinematic()
    c.apply_rtde_inputs({"input_int_register_0": 7, "input_double_register_2": 1.5})
    c.tick()
    s = c.snapshot()
    assert s.input_int_registers[0] == 7 and s.input_double_registers[2] == 1.5


def test_speed_slider_scales_motion_time() -> None:
    def duration(frac: float) -> float:
        c = kinematic()
        c.apply_rtde_inputs({"speed_slider_mask": 1, "speed_slider_fraction": frac})
        load(c, "movej([1.0, -1.57, 1.57, -1.57, -1.57, 0], a=1.4, v=1.05)")
        return run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED)

    assert duration(0.5) == pytest.approx(2 * duration(1.0), rel=0.02)


def test_gripper_set_is_applied_before_the_future_resolves() -> None:
    c = kinematic()
    fut = c.gripper_set([("ACT", 1)])
    c.tick()
    fut.result()
    assert c.snapshot().gripper.sta == 1
    run_until(c, lambda s: s.gripper.sta == 3, timeout_s=3.0)


def test_a_script_sent_while_the_brakes_release_starts_once_the_arm_is_running() -> None:
    c = kinematic(cold_boot=True)
    c.brake_release()  # from POWER_OFF: powers on, then releases the brakes
    c.tick()
    assert c.snapshot().robot_mode is RobotMode.POWER_ON
    seq = c.last_message_seq
    load(c, 'textmsg("ran")\n')
    waited = run_until(c, lambda s: s.robot_mode is RobotMode.RUNNING, timeout_s=5.0)
    assert waited > 0.5
    c.run_for(0.1)
    msgs = c.drain_messages(seq)
    assert [m.text for m in msgs if m.kind is MessageKind.TEXT] == ["ran"]
    assert not [m for m in msgs if m.kind is MessageKind.RUNTIME_EXCEPTION]


def test_a_script_sent_to_a_powered_off_arm_is_refused() -> None:
    c = kinematic(cold_boot=True)
    seq = c.last_message_seq
    load(c, 'textmsg("ran")\n')
    c.run_for(0.1)
    msgs = c.drain_messages(seq)
    assert [m.kind for m in msgs] == [MessageKind.RUNTIME_EXCEPTION]
    assert "POWER_OFF" in msgs[0].text


def test_the_primary_interfaces_unlock_needs_no_five_second_wait() -> None:
    c = kinematic()
    c.protective_stop("test stop")
    c.run_for(0.1)
    early = c.unlock_protective_stop()  # the dashboard's rule
    c.tick()
    assert early.result(timeout=0) is False
    seq = c.last_message_seq
    fut = c.unlock_protective_stop(lockout=False)  # primary "set unlock protective stop"
    c.tick()
    assert fut.result(timeout=0) is True
    assert c.snapshot().safety_mode is SafetyMode.NORMAL
    msgs = c.drain_messages(seq)
    assert [(m.kind, m.code) for m in msgs] == [(MessageKind.SAFETY, int(SafetyMode.NORMAL))]
