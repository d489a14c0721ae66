"""Builtins and rules UR's External Control script (ur_client_library, ROS drivers) relies on."""

from __future__ import annotations

import socket
import threading

import pytest

from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.state import RuntimeState
from tests.support.controller import errors


def _run(c: Controller, text: str, seconds: float) -> None:
    c.load_script(text)
    c.run_for(seconds)


def test_optimovej_scales_fractions_of_the_arm_maximum_and_reaches_the_target() -> None:
    c = Controller(KinematicPlant())
    goal = [HOME_Q[0] + 0.5, *HOME_Q[1:]]
    _run(c, f"def o():\n  optimovej({goal}, a=0.5, v=0.5)\nend\n", 2.0)
    assert errors(c) == []
    assert c.snapshot().actual_q[0] == pytest.approx(goal[0], abs=1e-6)
    bad = Controller(KinematicPlant())
    _run(bad, f"def o():\n  optimovej({goal}, a=1.5, v=0.5)\nend\n", 0.1)
    assert any("fraction" in e for e in errors(bad))


def test_set_tool_voltage_is_reported_and_direct_torque_holds_the_arm() -> None:
    c = Controller(KinematicPlant())
    _run(
        c,
        "def t():\n  set_tool_voltage(12)\n  direct_torque([0, 1, 0, 0, 0, 0], friction_comp=True)\n"
        "  set_target_payload(0.5, [0, 0, 0.05], [0, 0, 0, 0, 0, 0], 0.2)\nend\n",
        0.2,
    )
    assert errors(c) == []
    s = c.snapshot()
    assert s.tool_output_voltage == 12
    assert s.actual_q == pytest.approx(HOME_Q, abs=1e-9)
    assert s.payload == pytest.approx(0.5)


def test_integer_arguments_handed_on_as_whole_floats_are_taken() -> None:
    # the External Control script: tool_voltage = raw_command[2] / MULT_jointstate (24.0)
    c = Controller(KinematicPlant())
    _run(c, "def t():\n  set_tool_voltage(24000000 / 1000000)\nend\n", 0.1)
    assert errors(c) == [] and c.snapshot().tool_output_voltage == 24
    bad = Controller(KinematicPlant())
    _run(bad, "def t():\n  set_tool_voltage(12.5)\nend\n", 0.1)
    assert any("voltage must be an int" in e for e in errors(bad))


def test_join_of_a_thread_variable_never_started_returns_at_once() -> None:
    c = Controller(KinematicPlant())
    _run(c, "def j():\n  t = 0\n  join t\n  write_output_integer_register(0, 7)\nend\n", 0.05)
    assert errors(c) == []
    assert c.snapshot().output_int_registers[0] == 7


def test_socket_read_with_timeout_zero_waits_without_timing_out() -> None:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    port = srv.getsockname()[1]
    conns: list[socket.socket] = []
    threading.Thread(target=lambda: conns.append(srv.accept()[0]), daemon=True).start()
    c = Controller(KinematicPlant())
    c.load_script(
        f'def r():\n  socket_open("127.0.0.1", {port}, "s")\n'
        '  v = socket_read_binary_integer(1, "s", 0)\n'
        "  write_output_integer_register(0, v[1])\nend\n"
    )
    c.run_for(3.0)  # longer than the 2 s default timeout: still waiting
    assert c.snapshot().runtime_state is RuntimeState.PLAYING
    conns[0].sendall((42).to_bytes(4, "big"))
    c.run_for(0.1)
    assert c.snapshot().output_int_registers[0] == 42
    conns[0].close()
    srv.close()
