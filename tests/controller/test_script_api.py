"""The script API on a real controller: streaming motions, kill, watchdog, dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.state import MessageKind, RuntimeState, SafetyMode
from tests.support.controller import errors, kinematic, messages, start


def test_speedj_ramps_holds_and_stops_when_not_renewed() -> None:
    c = start(kinematic(), "def p():\n  speedj([0.5, 0, 0, 0, 0, -0.5], a=1.0, t=1.0)\nend\n")
    c.run_for(0.2)
    assert c.snapshot().target_qd[0] == pytest.approx(0.2, abs=0.01)  # ramping at 1 rad/s^2
    c.run_for(0.6)
    assert c.snapshot().target_qd[0] == pytest.approx(0.5)
    assert c.snapshot().target_qd[5] == pytest.approx(-0.5)
    c.run_for(1.0)  # t ran out and the program ended: the arm decelerates to rest
    snap = c.snapshot()
    assert snap.runtime_state is RuntimeState.STOPPED
    assert max(abs(v) for v in snap.target_qd) == 0.0
    assert snap.actual_q[0] == pytest.approx(0.125 + 0.5 * 0.5 + 0.125, abs=0.05)


def test_speedl_moves_the_tool_in_a_straight_line() -> None:
    c = start(
        kinematic(), "def p():\n  speedl([0, 0, 0.05, 0, 0, 0], a=0.5, t=0.6)\n  stopl(0.5)\nend\n"
    )
    begin = c.snapshot().actual_TCP_pose
    c.run_for(1.0)
    end = c.snapshot().actual_TCP_pose
    assert end[2] - begin[2] == pytest.approx(0.0275, abs=0.003)  # 0.05 m/s, ramps of 0.1 s
    assert abs(end[0] - begin[0]) < 1e-4 and abs(end[1] - begin[1]) < 1e-4
    assert errors(c) == []


def test_speedl_at_a_wrist_singularity_is_a_protective_stop_and_the_arm_stays() -> None:
    # wrist 2 at zero: wrists 1 and 3 line up, the Jacobian loses a rank
    singular = (0.0, -1.57, 1.57, -1.57, 0.0, 0.0)
    c = start(
        kinematic(),
        f"def p():\n  movej({list(singular)}, a=3, v=3)\n"
        "  speedl([0.05, 0, 0, 0, 0, 0], a=0.5, t=0.5)\nend\n",
    )
    c.run_for(3.0)
    snap = c.snapshot()
    assert snap.safety_mode is SafetyMode.PROTECTIVE_STOP
    assert "speedl: the robot is at a singularity" in messages(c, MessageKind.SAFETY)
    assert snap.target_q == pytest.approx(singular, abs=1e-9)


def test_servoj_stream_is_followed_and_settles_on_the_last_target() -> None:
    c = start(
        kinematic(),
        "def p():\n  q = get_actual_joint_positions()\n  i = 0\n"
        "  while i < 250:\n    q[0] = q[0] + 0.002\n"
        "    servoj(q, t=0.002, lookahead_time=0.05, gain=600)\n    i = i + 1\n  end\n"
        "  write_output_float_register(0, q[0])\nend\n",
    )
    c.run_for(0.3)
    streamed = 0.002 * 150
    assert streamed - 0.05 < c.snapshot().target_q[0] < streamed  # following, with a lag
    peak = 0.0
    for _ in range(400):
        peak = max(peak, c.tick().target_q[0])
    assert c.snapshot().target_q[0] == pytest.approx(0.5, abs=1e-4)
    assert peak < 0.5 + 2e-3  # settles on the last target without a real overshoot


def test_kill_stops_the_motion_the_thread_owned() -> None:
    c = start(
        kinematic(),
        "def p():\n  thread mover():\n"
        "    movej([2.0, -1.5708, 1.5708, -1.5708, -1.5708, 0], a=1, v=1)\n  end\n"
        "  h = run mover()\n  sleep(0.5)\n  kill h\n  sleep(1.0)\nend\n",
    )
    c.run_for(1.2)
    snap = c.snapshot()
    assert snap.runtime_state is RuntimeState.PLAYING  # the main thread still sleeps
    assert max(abs(v) for v in snap.target_qd) == 0.0
    assert 0.1 < snap.actual_q[0] < 0.5  # stopped on the way, far from 2.0


def test_runaway_thread_stops_the_program_with_a_protective_stop() -> None:
    c = start(kinematic(), "def p():\n  while True:\n    x = 1\n  end\nend\n")
    c.run_for(0.5)  # 100,000 instructions without waiting: 200 slices
    snap = c.snapshot()
    assert snap.runtime_state is RuntimeState.STOPPED
    assert snap.safety_mode is SafetyMode.PROTECTIVE_STOP
    assert any(e == "Runtime too much behind" for e in errors(c))


def test_rtde_watchdog_stops_the_program_when_inputs_stop() -> None:
    c = start(
        kinematic(),
        'def p():\n  rtde_set_watchdog("input_int_register_0", 50, "stop")\n'
        "  while True:\n    sync()\n  end\nend\n",
    )
    for _ in range(100):  # 0.2 s of inputs at 500 Hz keep it alive
        c.apply_rtde_inputs({"input_int_register_0": 0})
        c.tick()
    assert c.snapshot().runtime_state is RuntimeState.PLAYING
    c.run_for(0.05)  # 50 Hz allows 20 ms without an update
    assert c.snapshot().runtime_state is RuntimeState.STOPPED
    assert any("watchdog" in e for e in errors(c))


def test_joint_history_payload_and_io() -> None:
    c = start(
        kinematic(),
        "def p():\n  movej([0.2, -1.5708, 1.5708, -1.5708, -1.5708, 0])\n"
        "  old = get_actual_joint_positions_history(100)\n"
        "  write_output_float_register(0, old[0])\n"
        "  set_target_payload(1.2, [0, 0, 0.04], [0.01, 0.01, 0.01, 0, 0, 0])\n"
        "  write_output_float_register(1, get_target_payload())\n"
        "  set_standard_digital_out(1, True)\n  set_tool_digital_out(1, True)\nend\n",
    )
    c.run_for(2.0)
    snap = c.snapshot()
    assert 0.0 < snap.output_double_registers[0] < 0.2  # where the base was 0.2 s before
    assert snap.output_double_registers[1] == pytest.approx(1.2)
    assert snap.payload == pytest.approx(1.2)
    assert snap.actual_digital_output_bits == (1 << 1) | (1 << 17)


def test_dynamics_come_from_the_mujoco_model() -> None:
    from rtde_emu.physics.mujoco_plant import MujocoPlant

    c = start(
        Controller(MujocoPlant()),
        "def p():\n  speedj([0.8, 0.5, 0, 0, 0, 0], a=4, t=0.5)\n"
        "  m = get_mass_matrix()\n  cc = get_coriolis_and_centrifugal_torques()\n"
        "  j = get_jacobian()\n  i = 0\n  while i < 6:\n"
        "    write_output_float_register(i, m[i, i])\n"
        "    write_output_float_register(6 + i, cc[i])\n"
        "    write_output_float_register(12 + i, j[2, i])\n    i = i + 1\n  end\n"
        "  write_output_float_register(18, m[0, 1] - m[1, 0])\nend\n",
    )
    c.run_for(0.6)
    regs = c.snapshot().output_double_registers
    assert errors(c) == []
    assert all(0.0 < regs[i] < 5.0 for i in range(6))  # kg m^2 on each joint
    assert regs[0] > regs[5]
    assert regs[18] == pytest.approx(0.0, abs=1e-12)  # symmetric
    assert max(abs(regs[6 + i]) for i in range(6)) > 1e-3  # moving: Coriolis is not zero
    q = np.array(c.snapshot().actual_q)
    expected = kin.jacobian(c.model, q)[2]
    assert np.allclose(regs[12:18], expected, atol=0.05)


def test_rtde_watchdog_pause_pauses_the_program() -> None:
    c = Controller(KinematicPlant())
    c.load_script(
        'rtde_set_watchdog("input_int_register_0", 50, "PAUSE")\n'
        "while True:\n  write_output_integer_register(0, read_output_integer_register(0) + 1)\n"
        "  sync()\nend\n"
    )
    for _ in range(100):
        c.tick()
    s = c.snapshot()
    assert s.runtime_state in (RuntimeState.PAUSED, RuntimeState.PAUSING)
    count = s.output_int_registers[0]
    for _ in range(50):
        c.tick()
    assert c.snapshot().output_int_registers[0] == count  # no longer stepping
    texts = [m.text for m in c.drain_messages(0) if m.kind is MessageKind.TEXT]
    assert any("RTDE input watchdog: input_int_register_0" in t for t in texts)
    play = c.play_program()  # fresh inputs keep the watchdog quiet: play resumes
    for _ in range(400):
        c.apply_rtde_inputs({"input_int_register_0": 1})
        c.tick()
    assert play.result(timeout=0) is True
    assert c.snapshot().runtime_state is RuntimeState.PLAYING
    assert c.snapshot().output_int_registers[0] > count


def test_the_script_api_answers_every_robot_api_method_once() -> None:
    """The script API is assembled from its parts (devices, tracking): every method of the
    interpreter's ``RobotApi`` must be there, and none answered by two of them."""
    import inspect

    from rtde_emu.script.api import RobotApi

    api = Controller(KinematicPlant()).api
    wanted = {n for n, v in vars(RobotApi).items() if inspect.isfunction(v) and n[0] != "_"}
    missing = sorted(n for n in wanted if not callable(getattr(api, n, None)))
    assert missing == []
    own = {n for n, v in vars(type(api)).items() if inspect.isfunction(v)}
    devices, tracking = set(api.devices.SCRIPT_API), set(api.tracking.SCRIPT_API)
    assert devices & tracking == set() and (devices | tracking) & own == set()
    assert (devices | tracking) <= wanted  # a part names only what RobotApi asks for
