"""URScript Modbus signals against a real Modbus TCP unit (pymodbus) on loopback."""

from __future__ import annotations

import time

import pytest

from rtde_emu.controller.modbus_client import (
    parse_response,
    read_write_request,
    unpack_bits,
    write_request,
)
from tests.support.polling import until

from .netservers import modbus_unit, run_real_time, start_program

pytestmark = pytest.mark.timeout(60)


def test_inputs_outputs_and_registers_round_trip_through_a_real_unit() -> None:
    with modbus_unit() as unit:
        unit.set(2, 0, [True, False, False, True])  # discrete inputs
        unit.set(4, 10, [1234, 65535])  # input registers
        c = start_program(
            f"""
            modbus_add_signal("{unit.host}", 255, 0, 0, "DIN", True, 4)
            modbus_add_signal("{unit.host}", 255, 10, 2, "AIN", False, 2)
            modbus_add_signal("{unit.host}", 255, 3, 1, "DOUT")
            modbus_add_signal("{unit.host}", 255, 20, 3, "HOLD")
            modbus_set_signal_update_frequency("DIN", 50)
            while modbus_get_error("DIN") != 0 or modbus_get_error("AIN") != 0:
              sleep(0.02)
            end
            sleep(0.1)
            din = modbus_get_signal_status("DIN", False)
            ain = modbus_get_signal_status("AIN")
            write_output_boolean_register(0, din[0])
            write_output_boolean_register(1, din[1])
            write_output_boolean_register(2, din[3])
            write_output_integer_register(0, ain[0])
            write_output_integer_register(1, ain[1])
            modbus_set_output_signal("DOUT", True, False)
            modbus_set_output_register("HOLD", 4321, False)
            n = 0
            while modbus_get_signal_status("HOLD") != 4321 and n < 250:
              sleep(0.02)
              n = n + 1
            end
            write_output_integer_register(2, modbus_get_signal_status("HOLD"))
            """,
            modbus_port=unit.port,
        )
        assert run_real_time(c) == []
        s = c.snapshot()
        assert s.output_bit_registers & 0b111 == 0b101
        assert s.output_int_registers[:3] == (1234, 65535, 4321)
        assert unit.coils(3, 1) == [True]
        assert unit.registers(20, 1) == [4321]


def test_rw_signal_reads_then_writes_with_function_23() -> None:
    with modbus_unit() as unit:
        unit.set(3, 100, [7, 8, 9])
        c = start_program(
            f"""
            modbus_add_rw_signal("{unit.host}", 255, 100, 3, 0, 2, "servo", True)
            modbus_set_signal_update_frequency("servo", 20)
            while modbus_get_error("servo") != 0:
              sleep(0.02)
            end
            sleep(0.1)
            st = modbus_get_signal_status("servo", False)
            write_output_integer_register(0, st[0] + st[1] + st[2])
            modbus_set_output_register("servo", [1086, 16384], False)
            sleep(0.3)
            """,
            modbus_port=unit.port,
        )
        assert run_real_time(c) == []
        assert c.snapshot().output_int_registers[0] == 24
        assert unit.registers(0, 2) == [1086, 16384]


def test_device_errors_are_reported_and_an_unreachable_unit_trips_the_watchdog() -> None:
    with modbus_unit() as unit:
        c = start_program(
            f"""
            modbus_add_signal("{unit.host}", 255, 60000, 2, "FAR", False, 100)
            modbus_set_signal_watchdog("FAR", 30)
            i = 0
            while modbus_get_error("FAR", 2) == 4 and i < 250:  # no answer yet
              sleep(0.02)
              i = i + 1
            end
            write_output_integer_register(0, modbus_get_error("FAR"))
            write_output_integer_register(1, modbus_get_error("FAR", 2))
            """,
            modbus_port=unit.port,
        )
        assert run_real_time(c) == []
        assert c.snapshot().output_int_registers[:2] == (2, 0)  # illegal data address
        port = unit.port
    c = start_program(
        """
        modbus_add_signal("127.0.0.1", 255, 0, 0, "GONE")
        modbus_set_signal_watchdog("GONE", 0.2)
        while modbus_get_error("GONE", 2) == 4:  # not tried yet
          sync()
        end
        write_output_integer_register(0, modbus_get_error("GONE", 2))
        sleep(2)
        write_output_integer_register(1, 1)
        """,
        modbus_port=port,
    )
    errors = run_real_time(c)
    assert len(errors) == 1 and errors[0].startswith("Modbus signal GONE: no valid answer")
    assert c.snapshot().output_int_registers[:2] == (1, 0)  # connection error, stopped early


def test_a_signal_without_cyclic_updates_is_not_watched_between_requests() -> None:
    with modbus_unit() as unit:
        unit.set(3, 12000, [3])
        c = start_program(
            f"""
            modbus_add_signal("{unit.host}", 255, 12000, 3, "NMOD")
            modbus_set_signal_update_frequency("NMOD", 0)
            modbus_set_signal_watchdog("NMOD", 0.3)
            while modbus_get_error("NMOD") != 0:
              sleep(0.02)
            end
            write_output_integer_register(0, modbus_get_signal_status("NMOD"))
            sleep(1.0)
            write_output_integer_register(1, 1)
            """,
            modbus_port=unit.port,
        )
        assert run_real_time(c) == []  # read once, then nothing awaited: no watchdog stop
        assert c.snapshot().output_int_registers[:2] == (3, 1)


def test_remote_units_are_refused_with_a_runtime_error() -> None:
    c = start_program('modbus_add_signal("192.0.2.10", 255, 0, 0, "X")\n')
    errors = run_real_time(c)
    assert len(errors) == 1
    assert "192.0.2.10" in errors[0] and "loopback" in errors[0]


def test_signal_errors_stop_the_program_with_the_reason() -> None:
    c = start_program('x = modbus_get_signal_status("nothing", False)\n')
    assert run_real_time(c) == ["no Modbus signal named 'nothing'"]
    c = start_program('modbus_add_signal("127.0.0.1", 255, 0, 0, "this_name_is_too_long_")\n')
    errors = run_real_time(c)
    assert errors and "longer than 20 characters" in errors[0]


# --- codec: byte sequences as the Modbus specification gives them ------------------------------


def test_request_frames_match_the_specification() -> None:
    assert write_request(5, 0xAC, [True]) == bytes.fromhex("0500acff00")
    assert write_request(6, 1, [3]) == bytes.fromhex("0600010003")
    bits = [True, False, True, True, False, False, True, True, True, False]
    assert write_request(15, 19, bits) == bytes.fromhex("0f0013000a02cd01")
    assert write_request(16, 1, [10, 258]) == bytes.fromhex("100001000204000a0102")
    assert read_write_request(3, 6, 14, [0xFF, 0xFF, 0xFF]) == bytes.fromhex(
        "1700030006000e00030600ff00ff00ff"
    )


def test_responses_and_exceptions_parse() -> None:
    assert parse_response(1, bytes.fromhex("0103cd6b05"), 19)[:8] == unpack_bits(b"\xcd", 8)
    assert parse_response(3, bytes.fromhex("0306022b00000064"), 3) == [555, 0, 100]
    with pytest.raises(Exception) as err:
        parse_response(3, bytes.fromhex("8302"), 1)
    assert getattr(err.value, "code", None) == 2


def test_runstate_choices_set_digital_outputs_while_running_and_when_stopped() -> None:
    with modbus_unit() as unit:
        unit.set(1, 0, [False, True])
        c = start_program(
            f"""
            modbus_add_signal("{unit.host}", 255, 0, 1, "RUNNING")
            modbus_add_signal("{unit.host}", 255, 1, 1, "STOPPED_LOW")
            modbus_set_runstate_dependent_choice("RUNNING", 3)
            modbus_set_runstate_dependent_choice("STOPPED_LOW", 1)
            sleep(0.3)
            write_output_boolean_register(0, modbus_get_signal_status("RUNNING"))
            """,
            modbus_port=unit.port,
        )
        assert run_real_time(c) == []
        assert c.snapshot().output_bit_registers & 1  # high while running
        deadline = time.monotonic() + 5.0  # the stopped values are written off the tick
        while unit.coils(0, 2) != [False, False] and time.monotonic() < deadline:
            c.tick()
            time.sleep(0.01)
        assert unit.coils(0, 2) == [False, False]
        assert len(c.api.devices.modbus) == 0


def test_a_write_that_is_the_programs_last_statement_still_reaches_the_unit() -> None:
    # the program ends in the tick that asks for the write: the signals go with it, but the
    # write it asked for goes out first (nothing the program sent vanishes); a signal the
    # program only read goes without another exchange
    with modbus_unit() as unit:
        unit.set(3, 30, [5])
        c = start_program(
            f"""
            modbus_add_signal("{unit.host}", 255, 20, 3, "HOLD")
            modbus_add_signal("{unit.host}", 255, 30, 3, "READ")
            modbus_set_signal_update_frequency("HOLD", 0)
            while modbus_get_error("HOLD") != 0 or modbus_get_error("READ") != 0:
              sleep(0.02)
            end
            modbus_set_output_register("HOLD", 4321, False)
            """,
            modbus_port=unit.port,
        )
        assert run_real_time(c) == []
        c.tick()  # at once: the tick after the end lets the signals go
        assert until(lambda: unit.registers(20, 1) == [4321], 10.0), unit.registers(20, 1)
        assert until(lambda: len(c.api.devices.modbus) == 0, 10.0)  # then every signal went
