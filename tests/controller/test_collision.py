from __future__ import annotations

from collections.abc import Callable

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.world import CollisionWatch
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.mujoco_plant import MujocoPlant
from rtde_emu.physics.plant import Plant
from rtde_emu.state import MessageKind, RuntimeState, SafetyMode, SafetyStatusBit
from tests.support.controller import run_until

# from home, the shoulder lift lowers the whole arm until the hand hits the table
INTO_TABLE = "movej([0.0, -0.2, 1.5708, -1.5708, -1.5708, 0.0], a=1.4, v=1.0)\n"
CLEAR = "movej([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], a=1.4, v=1.0)\n"

PLANTS: dict[str, Callable[[], Plant]] = {"mujoco": MujocoPlant, "kinematic": KinematicPlant}


@pytest.fixture(params=sorted(PLANTS), ids=sorted(PLANTS))
def controller(request: pytest.FixtureRequest) -> Controller:
    return Controller(PLANTS[request.param]())


def test_moving_into_the_table_raises_a_protective_stop_and_unlock_clears_it(
    controller: Controller,
) -> None:
    c = controller
    c.run_for(0.05)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL
    seq = c.last_message_seq
    assert c.load_script(f"def go():\n  {INTO_TABLE}end\n") is not None
    run_until(c, lambda s: s.is_protective_stopped, 4.0)
    s = c.snapshot()
    assert s.safety_status_bits & SafetyStatusBit.PROTECTIVE_STOPPED
    assert not s.safety_status_bits & SafetyStatusBit.NORMAL_MODE
    assert s.runtime_state is RuntimeState.STOPPED
    assert not s.is_program_running
    safety = [m for m in c.drain_messages(seq) if m.kind is MessageKind.SAFETY]
    assert safety and "collision" in safety[0].text
    c.run_for(0.5)
    halted = c.snapshot()
    assert max(abs(v) for v in halted.actual_qd) < 0.01  # the arm has halted
    assert halted.target_q == pytest.approx(c.run_for(0.2).target_q, abs=1e-9)

    early = c.unlock_protective_stop()
    c.tick()
    assert early.result() is False  # UR refuses the unlock for the first 5 s
    c.run_for(5.0)
    fut = c.unlock_protective_stop()
    c.tick()
    assert fut.result() is True
    c.run_for(0.05)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL  # the contact it rests on is tolerated
    c.load_script(f"def back():\n  {CLEAR}end\n")
    run_until(c, lambda s: s.runtime_state is RuntimeState.PLAYING, 0.1)
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED, 5.0)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL
    assert c.snapshot().actual_q[1] == pytest.approx(-1.5708, abs=1e-3)


def test_holding_the_cube_is_not_a_collision() -> None:
    c = Controller(MujocoPlant())
    c.gripper_set([("ACT", 1), ("GTO", 1)])
    c.run_for(1.0)
    # hover over the cube, descend, close, lift: only the pads touch it
    poses = ["p[0.0, -0.3, 0.10, 0.0, 3.14159, 0.0]", "p[0.0, -0.3, 0.019, 0.0, 3.14159, 0.0]"]
    prog = (
        "def pick():\n  set_tcp(p[0, 0, 0.15, 0, 0, 0])\n"
        f"  movej(get_inverse_kin({poses[0]}), a=1.4, v=1.0)\n"
        f"  movel({poses[1]}, a=0.5, v=0.1)\nend\n"
    )
    c.load_script(prog)
    run_until(c, lambda s: s.runtime_state is RuntimeState.PLAYING, 0.1)
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED, 8.0)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL
    c.gripper_set([("FOR", 100), ("SPE", 128), ("POS", 255)])
    run_until(c, lambda s: s.gripper.obj == 2, 2.0)
    lift = f"def lift():\n  set_tcp(p[0, 0, 0.15, 0, 0, 0])\n  movel({poses[0]}, a=0.5, v=0.1)\n"
    lift += "end\n"
    c.load_script(lift)
    c.run_for(0.1)
    run_until(c, lambda s: s.runtime_state is RuntimeState.STOPPED, 8.0)
    assert c.snapshot().safety_mode is SafetyMode.NORMAL
    assert c.snapshot().gripper.obj == 2
    assert c.plant.body_poses()["cube"][2] == pytest.approx(0.015 + 0.081, abs=0.003)


def test_a_contact_present_while_stopped_is_tolerated_until_it_separates() -> None:
    w = CollisionWatch()
    hand = ("hande_left_finger", "table")
    assert w.check([hand], armed=False) is None
    assert w.check([hand], armed=True) is None  # leaning on the table after the unlock
    assert w.check([], armed=True) is None
    assert w.check([hand], armed=True) == hand  # touching it again is a new collision
    assert w.check([hand, ("forearm_link", "table")], armed=True) == ("forearm_link", "table")
