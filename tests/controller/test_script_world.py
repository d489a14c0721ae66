"""The 5.x world model, encoders and the tracking functions on a real controller."""

from __future__ import annotations

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from tests.support.controller import run_to_end, start


def _until(c: Controller, reg: int, value: int, ticks: int = 3000) -> None:
    for _ in range(ticks):
        if c.snapshot().output_int_registers[reg] == value:
            return
        c.tick()
    raise AssertionError(f"int register {reg} never became {value}")


@pytest.fixture
def c() -> Controller:
    return Controller(KinematicPlant())


def test_frames_attached_to_the_tcp_follow_it(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        start = get_actual_tcp_pose()
        add_frame("part", p[0.1, 0.2, 0.05, 0, 0, 0])
        add_frame("fixture", p[0, 0, 0.1, 0, 0, 0], "part")
        attach_frame("part", "tcp")
        before = get_pose("part")
        movel(pose_add(start, p[0.05, 0, -0.03, 0, 0, 0]))
        after = get_pose("part")
        write_output_float_register(0, after[0] - before[0])
        write_output_float_register(1, after[2] - before[2])
        write_output_float_register(2, get_pose("fixture")[2])
        in_tool = get_pose("part", "tcp")
        again = convert_pose(in_tool, "tcp", "base")
        write_output_float_register(3, point_dist(again, after))
        write_output_boolean_register(0, is_frame("part") and not is_frame("nope"))
        write_output_boolean_register(1, get_frame_parent("part") == "tcp")
        write_output_boolean_register(2, get_children("tcp") == ["part"])
        write_output_integer_register(0, 1)
    """,
        )
        == []
    )
    s = c.snapshot()
    assert s.output_double_registers[:2] == pytest.approx((0.05, -0.03), abs=1e-4)
    assert s.output_double_registers[2] == pytest.approx(0.15)  # fixture stays in the world
    assert s.output_double_registers[3] == pytest.approx(0.0, abs=1e-6)
    assert s.output_bit_registers & 0b111 == 0b111
    assert c.api.tracking.world.frames == {}  # the world model ends with the program


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('add_frame("a", p[0,0,0,0,0,0])\nadd_frame("a", p[0,0,0,0,0,0])\n', "exists already"),
        ('add_frame("tcp", p[0,0,0,0,0,0])\n', "exists already"),
        ('move_frame("ghost", p[0,0,0,0,0,0])\n', "no frame named 'ghost'"),
        ('x = get_pose("ghost")\n', "no object named 'ghost'"),
        ('attach_frame("base", "tcp")\n', "built-in frame"),
        (
            'add_frame("a", p[0,0,0,0,0,0])\nadd_frame("b", p[0,0,0,0,0,0])\n'
            'attach_frame("b", "a")\nattach_frame("a", "b")\n',
            "a cycle",
        ),
    ],
)
def test_world_model_errors_stop_the_program(c: Controller, text: str, message: str) -> None:
    errors = run_to_end(c, text)
    assert len(errors) == 1 and message in errors[0], errors


def test_payload_from_attached_frames(c: Controller) -> None:
    assert (
        run_to_end(
            c,
            """
        add_frame("gripper", p[0, 0, 0, 0, 0, 0], "flange")
        attach_frame("gripper", "flange")
        set_mass_properties("gripper", 1.0, [0, 0, 0.05], [0.001, 0.001, 0.001, 0, 0, 0])
        add_frame("part", p[0, 0, 0.15, 0, 0, 0], "flange")
        attach_frame("part", "gripper")
        set_mass_properties("part", 0.5, [0, 0, 0], [0, 0, 0, 0, 0, 0])
        add_frame("table", p[0.5, 0, 0, 0, 0, 0])
        set_mass_properties("table", 30, [0, 0, 0], [1, 1, 1, 0, 0, 0])
        set_payload_from_attached_frames()
    """,
        )
        == []
    )
    s = c.snapshot()
    assert s.payload == pytest.approx(1.5)
    assert s.payload_cog == pytest.approx((0, 0, (0.05 + 0.5 * 0.15) / 1.5))
    # parallel axis: Ixx = 0.001 + 1.0 * d1^2 + 0.5 * d2^2 about the common centre
    com = (0.05 + 0.075) / 1.5
    ixx = 0.001 + 1.0 * (0.05 - com) ** 2 + 0.5 * (0.15 - com) ** 2
    assert s.payload_inertia[0] == pytest.approx(ixx)
    assert s.payload_inertia[2] == pytest.approx(0.001)


def test_a_linear_conveyor_moves_the_tcp_along_its_direction(c: Controller) -> None:
    y0 = c.snapshot().actual_TCP_pose[1]
    start(
        c,
        """
        encoder_enable_set_tick_count(0, 0)
        track_conveyor_linear(p[0, 1, 0, 0, 0, 0], 1000)
        encoder_set_tick_count(0, 40)
        write_output_integer_register(0, 1)
        sleep(0.5)
        write_output_float_register(0, get_target_tcp_pose_along_path()[1])
        write_output_float_register(1, get_actual_tcp_pose()[1])
        stop_conveyor_tracking()
        sleep(0.2)
        write_output_float_register(2, get_actual_tcp_pose()[1])
        write_output_float_register(3, encoder_get_tick_count(0))
        write_output_integer_register(0, 2)
        sleep(10)
    """,
    )
    _until(c, 0, 2)
    s = c.snapshot()
    assert s.output_double_registers[0] == pytest.approx(y0, abs=1e-6)  # the programmed path
    assert s.output_double_registers[1] == pytest.approx(y0 + 0.04, abs=1e-4)
    assert s.output_double_registers[2] == pytest.approx(y0 + 0.04, abs=1e-4)  # stays there
    assert s.output_double_registers[3] == 40.0
    assert s.encoder0_raw == 40
    c.stop_program()


def test_a_pulse_decoder_counts_input_edges(c: Controller) -> None:
    start(c, "encoder_enable_pulse_decode(1, 3, 8, 9)\nsleep(10)\n")
    for level in [1, 0, 1, 0, 1, 0, 0, 1]:
        c.registers.digital_in = level << 8  # configurable input 0 = pin 8
        c.tick()
    assert c.snapshot().encoder1_raw == 4  # rising edges
    assert run_to_end(c, "x = encoder_unwind_delta_tick_count(1, 2147483647 + 2147483643)\n"
                   "write_output_integer_register(0, floor(x))\n") == []  # fmt: skip
    assert c.snapshot().output_int_registers[0] == -6


def test_path_offset_in_base_and_tcp_frames(c: Controller) -> None:
    z0 = c.snapshot().actual_TCP_pose[2]
    start(
        c,
        """
        path_offset_enable()
        path_offset_set(p[0, 0, 0.02, 0, 0, 0], 1)
        sleep(0.2)
        write_output_float_register(0, get_actual_tcp_pose()[2])
        write_output_float_register(1, path_offset_get(1)[2])
        path_offset_set(p[0, 0, 0.01, 0, 0, 0], 2)
        sleep(0.2)
        write_output_float_register(2, get_actual_tcp_pose()[2])
        path_offset_disable()
        write_output_integer_register(0, 1)
        sleep(10)
    """,
    )
    _until(c, 0, 1)
    s = c.snapshot()
    assert s.output_double_registers[0] == pytest.approx(z0 + 0.02, abs=1e-4)
    assert s.output_double_registers[1] == pytest.approx(0.02)
    # the boot tool points down: +0.01 along the TCP z axis is -0.01 in base z
    assert s.output_double_registers[2] == pytest.approx(z0 - 0.01, abs=1e-4)
    c.stop_program()
    assert run_to_end(c, "path_offset_set(p[0,0,0.01,0,0,0], 1)\n") == [
        "path_offset_set: call path_offset_enable() first"
    ]


def test_frame_tracking_follows_a_moving_frame(c: Controller) -> None:
    y0 = c.snapshot().actual_TCP_pose[1]
    start(
        c,
        """
        add_frame("belt", p[0.3, 0, 0, 0, 0, 0])
        frame_tracking_enable("belt")
        move_frame("belt", p[0.3, 0.03, 0, 0, 0, 0])
        sleep(0.2)
        write_output_float_register(0, get_actual_tcp_pose()[1])
        frame_tracking_disable()
        write_output_integer_register(0, 1)
        sleep(10)
    """,
    )
    _until(c, 0, 1)
    assert c.snapshot().output_double_registers[0] == pytest.approx(y0 + 0.03, abs=1e-4)
    c.stop_program()


def test_a_tracking_ends_with_its_program_and_the_arm_stays_put(c: Controller) -> None:
    y0 = c.snapshot().actual_TCP_pose[1]
    start(
        c,
        """
        path_offset_enable()
        path_offset_set(p[0, 0.02, 0, 0, 0, 0], 1)
        sleep(10)
    """,
    )
    for _ in range(50):
        c.tick()
    c.stop_program()
    for _ in range(50):
        c.tick()
    s = c.snapshot()
    assert not c.api.tracking.tracking_active
    assert s.actual_TCP_pose[1] == pytest.approx(y0 + 0.02, abs=1e-4)
    assert s.target_TCP_pose[1] == pytest.approx(y0 + 0.02, abs=1e-4)
