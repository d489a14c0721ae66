"""URScript settings and readings the controller shows elsewhere (RTDE, primary) or keeps."""

from __future__ import annotations

import math

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.protocol.primary import PackageType, RobotInfo, state_packages
from rtde_emu.protocol.rtde_fields import OUTPUT_FIELDS
from rtde_emu.state import RobotState
from tests.support.controller import run_to_end


def _rtde(s: RobotState, name: str) -> object:
    getter = OUTPUT_FIELDS[name].getter
    assert getter is not None
    return getter(s)


@pytest.fixture
def c() -> Controller:
    return Controller(KinematicPlant())


def test_tool_modes_and_domains_reach_rtde_and_primary(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        set_tool_output_mode(1)
        set_tool_digital_output_mode(0, 2)
        set_tool_digital_output_mode(1, 3)
        set_tool_analog_input_domain(1, 1)
        set_standard_analog_input_domain(0, 1)
        set_analog_outputdomain(1, 1)
        set_standard_analog_out(1, 0.5)
    """,
        )
        == []
    )
    s = c.snapshot()
    assert [_rtde(s, f) for f in ("tool_output_mode", "tool_digital_output0_mode",
                                  "tool_digital_output1_mode")] == [1, 2, 3]  # fmt: skip
    assert _rtde(s, "tool_analog_input_types") == 0b10
    assert _rtde(s, "analog_io_types") == 0b1001
    assert _rtde(s, "standard_analog_output1") == pytest.approx(5.0)  # 0-10 V domain
    info = RobotInfo(dh_a=(0.0,) * 6, dh_d=(0.0,) * 6, dh_alpha=(0.0,) * 6)
    tool_mode = {p.type: p.values for p in state_packages(s, info)}[PackageType.TOOL_MODE_INFO]
    assert tool_mode == (1, 2, 3)


def test_gravity_base_acceleration_payload_reach_rtde(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        set_gravity([0, 4.91, 8.504])
        set_base_acceleration([0.5, 0, 0])
        set_target_payload(1.2, [0, 0, 0.05], [0.01, 0.01, 0.02, 0, 0, 0])
        set_payload_cog([0.01, 0, 0.06])
        write_output_float_register(0, get_gravity()[1])
        write_output_float_register(1, get_base_acceleration()[0])
    """,
        )
        == []
    )
    s = c.snapshot()
    assert _rtde(s, "target_gravity") == pytest.approx((0, -4.91, -8.504))
    assert _rtde(s, "target_base_acceleration") == pytest.approx((0.5, 0, 0, 0, 0, 0))
    assert _rtde(s, "payload") == pytest.approx(1.2)
    assert _rtde(s, "payload_cog") == pytest.approx((0.01, 0, 0.06))
    assert _rtde(s, "payload_inertia") == pytest.approx((0.01, 0.01, 0.02, 0, 0, 0))
    assert s.output_double_registers[:2] == pytest.approx((4.91, 0.5))


def test_deprecated_io_names_map_onto_their_replacements(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        set_digital_out(2, True)
        set_digital_out(9, True)
        write_output_boolean_register(0, get_standard_digital_out(2))
        write_output_boolean_register(1, get_tool_digital_out(1))
        write_output_boolean_register(2, get_digital_out(9))
        set_analog_out(0, 1.0)
        write_output_float_register(0, get_analog_out(0))
        write_output_float_register(1, get_standard_analog_out(0))
        write_output_float_register(2, get_analog_in(2))
    """,
        )
        == []
    )
    s = c.snapshot()
    assert s.actual_digital_output_bits == (1 << 2) | (1 << 17)
    assert s.output_bit_registers & 0b111 == 0b111
    assert s.output_double_registers[:2] == pytest.approx((0.02, 0.02))  # 4-20 mA domain


def test_flags_keep_their_value_between_programs(c: Controller) -> None:
    assert run_to_end(c, "set_flag(31, True)\nset_flag(2, True)\nset_flag(2, False)\n") == []
    assert (
        run_to_end(
            c,
            """
        write_output_boolean_register(0, get_flag(31))
        write_output_boolean_register(1, get_flag(2))
    """,
        )
        == []
    )
    assert c.snapshot().output_bit_registers & 0b11 == 0b01
    assert run_to_end(c, "set_flag(32, True)\n") == ["flag 32 out of range 0..31"]


def test_runstate_outputs_follow_the_program_state(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        set_runstate_standard_digital_output_to_value(0, 3)
        set_runstate_standard_digital_output_to_value(1, 2)
        set_runstate_gp_boolean_output_to_value(5, 1)
        write_output_boolean_register(5, True)
    """,
        )
        == []
    )
    s = c.snapshot()  # stopped now: 0 low (3), 1 high (2), gp bit 5 low (1)
    assert s.actual_digital_output_bits & 0b11 == 0b10
    assert not s.output_bit_registers >> 5 & 1
    fut = c.load_script("sleep(10)\n")
    c.tick()
    c.tick()
    assert fut.result(timeout=0) is None
    assert c.snapshot().actual_digital_output_bits & 0b1 == 1  # running: high (3)
    c.stop_program()
    c.tick()
    c.tick()
    assert c.snapshot().actual_digital_output_bits & 0b1 == 0


def test_ports_rtde_values_time_and_readings(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        write_port_register(130, 65535)
        write_port_bit(7, True)
        write_output_integer_register(0, read_port_register(130))
        write_output_boolean_register(0, read_port_bit(7))
        sync()
        write_output_float_register(0, get_rtde_value("actual_q")[1])
        write_output_boolean_register(1, get_rtde_value("output_bit_register_64") == False)
        write_output_integer_register(1, get_rtde_value("robot_mode"))
        t0 = time(0)
        sleep(0.5)
        t1 = time(0)
        write_output_float_register(1, (t1.sec - t0.sec) + (t1.nanosec - t0.nanosec) / 1000000000)
        write_output_float_register(2, get_joint_temp(5))
        write_output_float_register(3, get_controller_temp())
        write_output_float_register(4, norm(get_tool_accelerometer_reading()))
        write_output_float_register(5, get_tool_accelerometer_reading()[2])
        write_output_boolean_register(2, time(2).sec > 1700000000)
    """,
        )
        == []
    )
    s = c.snapshot()
    assert s.output_int_registers[:2] == (-1, 7)  # ports read back signed 16-bit
    assert s.output_bit_registers & 0b111 == 0b111
    assert s.output_double_registers[0] == pytest.approx(-1.5708, abs=1e-3)
    assert s.output_double_registers[1] == pytest.approx(0.5, abs=0.01)
    assert s.output_double_registers[2] == s.joint_temperatures[5]
    assert 20 < s.output_double_registers[3] < 60
    assert s.output_double_registers[4] == pytest.approx(9.82)
    # the boot pose has the tool pointing down: its z axis reads -g
    assert s.output_double_registers[5] == pytest.approx(-9.82, abs=1e-3)


def test_stored_settings_read_back_and_option_strings_are_case_insensitive(
    c: Controller,
) -> None:
    assert (
        run_to_end(
            c,
            """
        force_mode_set_damping(0.2)
        force_mode_set_gain_scaling(1.5)
        jerk_gain_scaling_set(0.5)
        motion_version_set(1)
        set_baselight_solid(255, 0, 10)
        high_holding_torque_disable()
        set_standard_digital_input_action(3, "FreeDrive")
        rtde_set_watchdog("input_int_register_0", 1, "PAUSE")
        rtde_set_watchdog("input_int_register_0", 0, "Ignore")
        write_output_float_register(0, force_mode_get_damping())
        write_output_float_register(1, force_mode_get_gain_scaling())
        write_output_float_register(2, jerk_gain_scaling_get())
        write_output_integer_register(0, motion_version_get())
    """,
        )
        == []
    )
    s = c.snapshot()
    assert s.output_double_registers[:3] == pytest.approx((0.2, 1.5, 0.5))
    assert s.output_int_registers[0] == 1
    api = c.api.devices
    assert api.settings["baselight"] == ("solid", 255, 0, 10)
    assert api.settings["high_holding_torque"] is False
    assert api.input_actions == {("standard", 3): "freedrive"}
    errors = run_to_end(c, 'rtde_set_watchdog("input_int_register_0", 1, "halt")\n')
    assert errors == ["rtde_set_watchdog: action must be one of ignore, pause, stop, got 'halt'"]


def test_set_pos_places_the_arm_and_powerdown_powers_off(c: Controller) -> None:
    q = [0.1, -1.2, 1.3, -1.4, -1.5, 0.6]
    assert run_to_end(c, f"set_pos({q})\n") == []
    assert c.snapshot().actual_q == pytest.approx(q)
    assert c.snapshot().target_q == pytest.approx(q)
    run_to_end(c, "powerdown()\nsleep(1)\n")
    c.tick()
    assert not c.snapshot().is_power_on
    assert math.isfinite(c.snapshot().actual_q[0])


def test_an_input_with_the_freedrive_action_holds_freedrive_while_high(c: Controller) -> None:
    assert run_to_end(c, 'set_configurable_digital_input_action(2, "freedrive")\n') == []
    assert c.api.devices.freedrive is None
    c.registers.digital_in = 1 << 10  # configurable input 2 wired high
    c.tick()
    assert c.api.devices.freedrive == (1, 1, 1, 1, 1, 1)
    c.registers.digital_in = 0
    c.tick()
    assert c.api.devices.freedrive is None
    assert run_to_end(c, "set_input_actions_to_default()\n") == []
    c.registers.digital_in = 1 << 10
    c.tick()
    assert c.api.devices.freedrive is None
