"""``Controller.reset`` (dashboard ``emu reset``): every part of the robot back to its start state.

Each test changes a piece of state a client can see (snapshot fields, the gripper registers,
the plant's objects), resets, and compares with a controller that just booted the same way.
Ticks are stepped by hand: no test sleeps or measures time.
"""

from __future__ import annotations

import numpy as np
import pytest

from rtde_emu.config import SCENES_DIR
from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.controller.start_state import parse_installation, resolve_start
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.robots import UR3E
from rtde_emu.state import MessageKind, RobotMode, RuntimeState, SafetyMode
from tests.support.controller import do, kinematic

MOVE = "def far():\n  movej([1.0, -1.2, 1.0, -1.4, -1.5, 0.3], a=1.0, v=1.0)\nend\n"
SETTINGS = (
    "def settle():\n"
    "  write_output_integer_register(3, 42)\n"
    "  write_output_float_register(5, 1.5)\n"
    "  write_output_boolean_register(70, True)\n"
    "  set_standard_digital_out(2, True)\n"
    "  set_configurable_digital_out(1, True)\n"
    "  set_tool_digital_out(0, True)\n"
    "  set_standard_analog_out(0, 0.5)\n"
    "  set_tool_voltage(12)\n"
    "  set_tcp(p[0, 0, 0.2, 0, 0, 0])\n"
    "  set_payload(1.2, [0, 0, 0.05])\n"
    "  set_gravity([0, 9.82, 0])\n"
    "  set_flag(3, True)\n"
    "  sleep(10)\n"
    "end\n"
)


def reset(c: Controller) -> None:
    assert do(c, c.reset()) is None  # type: ignore[arg-type]
    c.tick()


# what a client reads and a reset must give back; the clock (step, timestamp) is not in it
FIELDS = (
    "actual_q", "target_q", "actual_qd", "target_qd", "robot_mode", "safety_mode",
    "safety_status_bits", "runtime_state", "robot_status_bits", "program_name",
    "remote_control", "target_speed_fraction", "speed_scaling", "actual_digital_output_bits",
    "standard_analog_output0", "standard_analog_output1", "analog_io_types",
    "input_bit_registers", "input_int_registers", "input_double_registers",
    "output_bit_registers", "output_int_registers", "output_double_registers",
    "tcp_offset", "payload", "payload_cog", "payload_inertia", "tool_output_voltage",
    "gripper", "target_gravity", "tool_output_mode", "tool_digital_output0_mode",
)  # fmt: skip


def visible(c: Controller) -> dict[str, object]:
    s = c.snapshot()
    return {name: getattr(s, name) for name in FIELDS}


def assert_as_booted(c: Controller, booted: dict[str, object]) -> None:
    now = visible(c)
    for name in FIELDS:
        a, b = now[name], booted[name]
        if isinstance(a, tuple) and a and isinstance(a[0], float):
            assert np.allclose(a, b, atol=1e-9), name  # type: ignore[arg-type]
        else:
            assert a == b, name


def test_a_moving_program_stops_and_the_arm_is_home_again_on_the_next_tick() -> None:
    c = kinematic()
    c.tick()
    booted = visible(c)
    c.load_script(MOVE)
    c.run_for(0.5)
    s = c.snapshot()
    assert s.runtime_state is RuntimeState.PLAYING and max(map(abs, s.actual_qd)) > 0.01
    reset(c)
    assert_as_booted(c, booted)
    assert c.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-12)
    assert not c.snapshot().is_program_running
    c.run_for(0.5)  # and it stays there: no motion left over
    assert c.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-12)
    keys = [m.title for m in c.drain_messages(0) if m.kind is MessageKind.KEY]
    assert keys[-1] == "PROGRAM_XXX_STOPPED"
    assert any("reset" in m.text for m in c.drain_messages(0) if m.kind is MessageKind.TEXT)


def test_the_clock_goes_on() -> None:
    c = kinematic()
    c.run_for(1.0)
    before = c.snapshot()
    reset(c)
    after = c.snapshot()
    assert after.step == before.step + 2  # the reset's tick and one more
    assert after.timestamp > before.timestamp


def test_registers_io_and_script_settings_back_to_boot() -> None:
    c = kinematic()
    c.tick()
    booted = visible(c)
    c.apply_rtde_inputs({
        "input_int_register_24": 7, "input_double_register_25": 2.5,
        "input_bit_registers0_to_31": 0xF0, "speed_slider_mask": 1,
        "speed_slider_fraction": 0.3, "standard_digital_output_mask": 0xFF,
        "standard_digital_output": 0x81, "standard_analog_output_mask": 2,
        "standard_analog_output_type": 2, "standard_analog_output_1": 0.7,
    })  # fmt: skip
    c.load_script(SETTINGS)
    c.run_for(0.1)
    changed = visible(c)
    differ = {n for n in FIELDS if changed[n] != booted[n]}
    assert {
        "input_int_registers", "input_double_registers", "input_bit_registers",
        "output_int_registers", "output_double_registers", "output_bit_registers",
        "actual_digital_output_bits", "standard_analog_output0", "standard_analog_output1",
        "target_speed_fraction", "tool_output_voltage", "tcp_offset", "payload",
        "payload_cog", "target_gravity", "runtime_state",
    } <= differ  # fmt: skip
    reset(c)
    assert_as_booted(c, booted)
    assert c.api.devices.flags == 0  # flags survive a program, not a reset


def test_safety_and_robot_modes_as_at_boot() -> None:
    c = kinematic()
    do(c, c.protective_stop("test"))  # type: ignore[arg-type]
    assert c.snapshot().safety_mode is SafetyMode.PROTECTIVE_STOP
    reset(c)
    s = c.snapshot()
    assert (s.robot_mode, s.safety_mode) == (RobotMode.RUNNING, SafetyMode.NORMAL)
    do(c, c.emergency_stop())  # type: ignore[arg-type]
    assert c.snapshot().robot_mode is RobotMode.POWER_OFF
    reset(c)
    s = c.snapshot()
    assert (s.robot_mode, s.safety_mode) == (RobotMode.RUNNING, SafetyMode.NORMAL)
    do(c, c.safeguard_stop())  # type: ignore[arg-type]
    reset(c)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL


def test_a_cold_booted_robot_is_powered_off_again() -> None:
    c = kinematic(cold_boot=True)
    c.tick()
    booted = visible(c)
    do(c, c.brake_release())  # type: ignore[arg-type]
    c.run_for(2.0)
    assert c.snapshot().robot_mode is RobotMode.RUNNING
    reset(c)
    assert c.snapshot().robot_mode is RobotMode.POWER_OFF
    assert_as_booted(c, booted)
    c.run_for(2.0)  # no brake release left pending
    assert c.snapshot().robot_mode is RobotMode.POWER_OFF


def test_a_reset_while_the_brakes_release_forgets_the_waiting_program() -> None:
    c = kinematic(cold_boot=True)
    do(c, c.brake_release())  # type: ignore[arg-type]
    c.load_script(MOVE)
    c.tick()
    reset(c)
    do(c, c.brake_release())  # type: ignore[arg-type]
    c.run_for(2.0)
    assert c.snapshot().robot_mode is RobotMode.RUNNING
    assert not c.snapshot().is_program_running


def test_local_control_and_a_paused_program_as_at_boot() -> None:
    c = kinematic(remote_control=False)
    c.policy.remote_control = True
    c.load_script(MOVE)
    c.run_for(0.2)
    do(c, c.pause_program())  # type: ignore[arg-type]
    c.run_for(0.1)
    reset(c)
    s = c.snapshot()
    assert not s.remote_control and s.runtime_state is RuntimeState.STOPPED
    assert not c.slot.paused and c.slot.pause_scale == 1.0


@pytest.mark.parametrize("activated", [False, True])
def test_the_gripper_as_at_boot(activated: bool) -> None:
    c = kinematic(gripper_activated=activated)
    c.tick()
    c.tick()
    booted = c.snapshot().gripper
    width = c.plant.gripper().width_m
    if activated:
        do(c, c.gripper_set([("POS", 255), ("GTO", 1)]))  # type: ignore[arg-type]
    else:
        do(c, c.gripper_set([("ACT", 1)]))  # type: ignore[arg-type]
        c.run_for(2.0)
        do(c, c.gripper_set([("POS", 255), ("GTO", 1)]))  # type: ignore[arg-type]
    c.run_for(1.0)
    assert c.snapshot().gripper != booted
    reset(c)
    assert c.snapshot().gripper == booted
    assert c.snapshot().gripper.sta == (3 if activated else 0)
    assert c.plant.gripper().width_m == pytest.approx(width, abs=1e-9)


def test_a_loaded_program_is_unloaded(tmp_path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "p.script").write_text(MOVE)
    c = kinematic(programs_dir=tmp_path)
    fut = c.load_program("p.script")
    c.tick()
    fut.result(timeout=0)
    assert c.loaded_program is not None
    reset(c)
    assert c.loaded_program is None


def test_the_start_state_of_an_installation_and_start_q_is_what_a_reset_returns_to() -> None:
    inst = parse_installation(
        b'<Installation toolOutputVoltage="12"><TCPSettings activePose="G" toolPayload="0.9">'
        b'<availablePoses><tcp name="G" offset="0, 0, 0.16, 0, 0, 0"/></availablePoses>'
        b'</TCPSettings><GeomFeatures><WorldtoMarshal baseAngle="0" '
        b'tiltAngle="3.141592653589793"/></GeomFeatures></Installation>'
    )
    q0 = (0.3, -1.4, 1.2, -1.3, -1.6, 0.2)
    start = resolve_start(UR3E, HOME_Q, start_q=q0, installation=inst)
    c = Controller(KinematicPlant(), start=start)  # type: ignore[arg-type]
    c.tick()
    s = c.snapshot()
    assert s.actual_q == pytest.approx(q0) and s.target_q == pytest.approx(q0)
    assert s.tcp_offset == (0.0, 0.0, 0.16, 0.0, 0.0, 0.0)
    assert s.payload == 0.9 and s.tool_output_voltage == 12
    assert s.target_gravity == pytest.approx((0.0, 0.0, 9.82))  # ceiling: -(0, 0, -9.82)
    booted = visible(c)
    c.load_script(SETTINGS.replace("sleep(10)", "movej([1.0, -1.2, 1.0, -1.4, -1.5, 0.3])"))
    c.run_for(0.5)
    reset(c)
    assert_as_booted(c, booted)


def test_mujoco_objects_go_back_where_the_scene_put_them_in_the_same_model() -> None:
    from rtde_emu.physics.mujoco_plant import MujocoPlant

    plant = MujocoPlant(SCENES_DIR / "pick_and_place.xml")
    c = Controller(plant)
    c.run_for(0.5)  # objects settle on the table
    model, data = plant.model, plant.data
    settled = plant.body_poses()
    assert settled
    name = next(iter(settled))
    adr = next(a for n, a in plant._free_bodies if n == name)
    data.qpos[adr] += 0.05  # a push, as MuJoCo's viewer would
    data.qpos[adr + 2] += 0.03
    plant.wake()
    c.load_script(MOVE)
    c.run_for(0.5)
    assert plant.body_poses()[name] != pytest.approx(settled[name], abs=1e-3)
    reset(c)
    c.run_for(0.5)
    assert plant.model is model and plant.data is data  # reset in place, no new model
    after = plant.body_poses()
    for n, pose in settled.items():
        assert after[n] == pytest.approx(pose, abs=1e-4), n
    assert c.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-4)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL  # boot contacts are no collision
