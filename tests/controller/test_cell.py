"""Cells: several arms in one MuJoCo world, each with its own controller, stepped together."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtde_emu.config import SCENES_DIR
from rtde_emu.controller.cell import Cell
from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.physics.cell import CellWorld
from rtde_emu.physics.plant import PhysicsError
from rtde_emu.physics.robots import robot_model
from rtde_emu.physics.scene import CellArm

UR5E = robot_model("ur5e")
HANDOVER = SCENES_DIR / "handover.xml"


def _cell(*arms: CellArm) -> tuple[CellWorld, Cell, list[Controller]]:
    world = CellWorld(HANDOVER, list(arms))
    cell = Cell(world.step)
    ctrls = [Controller(p, model=a.arm) for a, p in zip(world.arms, world.plants, strict=True)]
    for c in ctrls:
        cell.add(c)
    return world, cell, ctrls


def _pair() -> tuple[CellWorld, Cell, list[Controller]]:
    return _cell(
        CellArm(UR5E, "left", (-0.45, 0.0, 0.0), 0.0),
        CellArm(robot_model("ur3e"), "right", (0.45, 0.0, 0.0), math.pi),
    )


def test_each_arm_sees_the_shared_cube_in_its_own_base_frame() -> None:
    world, cell, (left, right) = _pair()
    cell.run_for(0.2)
    cube_l = world.plants[0].body_poses()["cube"][:3]
    cube_r = world.plants[1].body_poses()["cube"][:3]
    # the scene puts the cube at (-0.15, -0.35) in the world
    assert cube_l == pytest.approx((0.30, -0.35, 0.015), abs=1e-4)  # left base at x = -0.45
    assert cube_r == pytest.approx((0.60, 0.35, 0.015), abs=1e-4)  # right base turned by pi
    # each controller has its own arm: the models differ, the clocks do not
    assert left.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-6)
    assert right.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-6)
    assert left.snapshot().timestamp == right.snapshot().timestamp
    assert world.plants[0].arm.key == "ur5e" and world.plants[1].arm.key == "ur3e"


def test_one_arm_moving_does_not_move_the_other() -> None:
    _world, cell, (left, right) = _pair()
    right.load_script(
        "def m():\n  movej([0.5, -1.5708, 1.5708, -1.5708, -1.5708, 0], t=0.5)\nend\n"
    )
    cell.run_for(1.0)
    assert right.snapshot().actual_q[0] == pytest.approx(0.5, abs=1e-4)
    assert left.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-6)


def test_an_arm_swung_into_the_other_is_a_protective_stop_naming_the_other_arm() -> None:
    _world, cell, (left, right) = _cell(
        CellArm(UR5E, "left", (-0.45, 0.0, 0.0), 0.0),
        CellArm(UR5E, "right", (0.45, 0.0, 0.0), math.pi),
    )
    # turn the right arm towards the left one, stretched: its hand sweeps into the left arm
    right.load_script(
        "def m():\n  movej([3.1416, -0.6, 0.6, -1.5708, -1.5708, 0], a=1.4, v=1.0)\nend\n"
    )
    for _ in range(3000):
        _, r = cell.tick()
        if r.safety_mode.name != "NORMAL":
            break
    assert right.snapshot().safety_mode.name == "PROTECTIVE_STOP"
    hit = [m.text for m in right.drain_messages(-1) if "collision detected" in m.text]
    assert hit and "left/" in hit[-1] and "right/" in hit[-1]  # the other arm's link, by name
    assert right.snapshot().actual_q[0] < 3.0  # halted on the way, short of its target


def test_a_reset_of_one_arm_puts_the_objects_back_and_leaves_the_other_arm() -> None:
    world, cell, (left, right) = _pair()
    right.load_script(
        "def m():\n  movej([0.5, -1.5708, 1.5708, -1.5708, -1.5708, 0], t=0.5)\nend\n"
    )
    cell.run_for(1.0)
    world.data.qpos[world.model.joint("cube_free").qposadr[0]] += 0.05  # nudge the cube
    world.plants[0].wake()
    left.reset()
    cell.run_for(0.1)
    assert world.plants[0].body_poses()["cube"][:3] == pytest.approx((0.30, -0.35, 0.015), abs=1e-3)
    assert right.snapshot().actual_q[0] == pytest.approx(0.5, abs=1e-4)  # untouched
    assert left.snapshot().actual_q == pytest.approx(HOME_Q, abs=1e-6)


def test_a_cell_refuses_arms_with_the_same_name_and_a_scene_with_its_own_arm(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(PhysicsError, match="distinct names"):
        CellWorld(HANDOVER, [CellArm(UR5E, "a"), CellArm(UR5E, "a", (1.0, 0.0, 0.0))])
    with pytest.raises(PhysicsError, match="letters, digits"):
        CellWorld(HANDOVER, [CellArm(UR5E, "a/b")])
    np.testing.assert_equal(len(CellWorld(HANDOVER, [CellArm(UR5E, "solo")]).plants), 1)


def test_each_arms_flange_sensor_weighs_its_tool_in_its_own_base_frame() -> None:
    # the right arm's base is turned by pi: its sensor's readings are in that base frame,
    # as a lone arm's are in its own. With the declared payload at zero, each sensor reads
    # its tool's weight straight down its base z (the tool hangs below the flange at home)
    world, cell, (left, right) = _pair()
    cell.run_for(0.2)
    for c in (left, right):
        assert max(abs(f) for f in c.snapshot().actual_TCP_force) < 1e-6  # payload matched
    for c in (left, right):
        c.arm.payload = 0.0
    cell.run_for(0.01)
    for c, plant in zip((left, right), world.plants, strict=True):
        mass = plant.tool_gravity()[0]
        fx, fy, fz = c.snapshot().actual_TCP_force[:3]
        assert (fx, fy, fz) == pytest.approx((0.0, 0.0, -9.81 * mass), abs=1e-6)
        floats = plant.tool_gravity_floats()
        arrays = plant.tool_gravity()
        assert floats[0] == arrays[0]
        for got, want in zip(floats[1:4], arrays[1:4], strict=True):
            assert got == want.tolist()
        assert (
            list(floats[4]) == arrays[4][:3, :3].tolist() and floats[5] == arrays[4][:3, 3].tolist()
        )
