"""Force mode, freedrive, direct torque, the push and the payload model (controller/force.py)
on the MuJoCo plant in the default scene, ticked (no sleeping)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.mujoco_plant import MujocoPlant
from rtde_emu.physics.robots import UR3E, UR5E, RobotModel
from rtde_emu.state import MessageKind

PRESS = """def press():
  p0 = get_actual_tcp_pose()
  movel(p[p0[0], p0[1], 0.01, p0[3], p0[4], p0[5]], a=0.5, v=0.2)
  while True:
    force_mode(p[0,0,0,0,0,0], [0,0,1,0,0,0], [0,0,-10,0,0,0], 2, [0.1,0.1,0.1,1,1,1])
    sync()
  end
end
"""


def _controller() -> Controller:
    c = Controller(MujocoPlant())
    c.run_for(0.1)
    return c


def _safety(c: Controller, seq: int = 0) -> list[str]:
    return [m.text for m in c.drain_messages(seq) if m.kind is MessageKind.SAFETY]


def test_the_default_tcp_is_the_fingertips_and_5_cm_above_the_table_touches_nothing() -> None:
    c = _controller()
    assert c.snapshot().tcp_offset == (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    c.load_script(
        "def down():\n  p0 = get_actual_tcp_pose()\n"
        "  movel(p[p0[0], p0[1], 0.05, p0[3], p0[4], p0[5]], a=0.5, v=0.2)\nend\n"
    )
    c.run_for(2.0)
    s = c.snapshot()
    assert s.actual_TCP_pose[2] == pytest.approx(0.05, abs=1e-4)
    assert not s.is_protective_stopped and not _safety(c)
    assert max(abs(f) for f in s.actual_TCP_force) < 1e-6


def test_force_mode_presses_the_table_with_10_n_and_holds_it() -> None:
    c = _controller()
    c.load_script(PRESS)
    c.run_for(1.0)  # the movel down to 1 cm
    readings = []
    for _ in range(1000):
        readings.append(c.tick().actual_TCP_force[2])
    s = c.snapshot()
    assert not s.is_protective_stopped and not _safety(c)  # a press is contact, no collision
    settled = readings[500:]
    assert min(settled) > 9.5 and max(settled) < 10.5
    assert s.tcp_force_scalar == pytest.approx(10.0, abs=0.5)
    assert s.actual_TCP_pose[2] == pytest.approx(0.0, abs=1e-3)  # the fingertips on the table


def test_force_mode_takes_the_type_as_a_whole_float_as_ur_external_control_computes_it() -> None:
    # UR's External Control script: force_type = raw_command[20] / MULT_jointstate (2.0)
    c = _controller()
    c.load_script(PRESS.replace("0,0,0], 2, [0.1", "0,0,0], 4000000 / 2000000, [0.1"))
    c.run_for(2.0)
    s = c.snapshot()
    assert c.force.mode is not None and not s.is_protective_stopped
    assert s.tcp_force_scalar == pytest.approx(10.0, abs=0.5)
    c = _controller()
    c.load_script(PRESS.replace("0,0,0], 2, [0.1", "0,0,0], 2.5, [0.1"))
    c.run_for(2.0)
    errors = [m for m in c.drain_messages(0) if m.kind is MessageKind.RUNTIME_EXCEPTION]
    assert errors and "type must be an int" in errors[0].text and errors[0].line == 5


def test_end_force_mode_holds_where_the_arm_is_and_the_contact_stays_tolerated() -> None:
    c = _controller()
    c.load_script(
        PRESS.replace("while True:", "t = 0\n  while t < 750:")
        .replace("sync()", "sync()\n    t = t + 1")
        .replace("  end\nend", "  end\n  end_force_mode()\n  sleep(0.5)\nend")
    )
    c.run_for(4.0)
    s = c.snapshot()
    assert not s.is_protective_stopped and not _safety(c)
    assert c.force.mode is None
    assert s.actual_TCP_pose[2] == pytest.approx(0.0, abs=1e-3)


def test_a_force_beyond_the_limit_is_a_protective_stop() -> None:
    c = _controller()
    c.push([0.0, 0.0, 200.0, 0.0, 0.0, 0.0])
    c.run_for(0.05)
    assert c.snapshot().is_protective_stopped
    assert any("force limit" in t for t in _safety(c))


def test_freedrive_moves_along_the_free_axes_only() -> None:
    c = _controller()
    p0 = np.array(c.snapshot().actual_TCP_pose)
    c.load_script(
        "def fd():\n  freedrive_mode(freeAxes=[1,1,0,0,0,0], feature=p[0,0,0,0,0,0])\n"
        "  while True:\n    sync()\n  end\nend\n"
    )
    c.run_for(0.1)
    c.push([20.0, 0.0, 5.0, 0.0, 0.0, 0.0], 0.5)  # z is held, x is free
    c.run_for(1.0)
    d = np.array(c.snapshot().actual_TCP_pose) - p0
    assert d[0] > 0.03
    assert abs(d[1]) < 1e-4 and abs(d[2]) < 1e-4 and max(abs(d[3:])) < 1e-3
    assert c.force.mode is not None and c.plant.push is None  # the push ended after 0.5 s


def test_teach_mode_follows_a_push_and_ends_with_the_program() -> None:
    c = _controller()
    p0 = np.array(c.snapshot().actual_TCP_pose)
    c.load_script("def t():\n  teach_mode()\n  sleep(1.0)\n  end_teach_mode()\nend\n")
    c.run_for(0.1)
    c.push([0.0, -10.0, 0.0, 0.0, 0.0, 0.0], 0.5)
    c.run_for(1.5)
    d = np.array(c.snapshot().actual_TCP_pose) - p0
    assert d[1] < -0.01
    assert c.force.mode is None


def test_direct_torque_with_zero_torque_holds_and_a_torque_turns_the_wrist() -> None:
    c = _controller()
    p0 = np.array(c.snapshot().actual_TCP_pose)
    q0 = np.array(c.snapshot().actual_q)
    c.load_script(
        "def z():\n  while True:\n    direct_torque([0,0,0,0,0,0], friction_comp=True)\n"
        "  end\nend\n"
    )
    c.run_for(2.0)
    s = c.snapshot()
    assert c.force.torque_active
    assert np.max(np.abs(np.array(s.actual_TCP_pose[:3]) - p0[:3])) < 1e-3
    c.load_script(
        "def w():\n  t = 0\n  while t < 100:\n"
        "    direct_torque([0,0,0,0,0,0.5], friction_comp=True)\n    t = t + 1\n  end\nend\n"
    )
    c.run_for(0.5)
    s = c.snapshot()
    assert s.actual_q[5] - q0[5] > 0.05
    assert not c.force.torque_active  # back in position control, holding where it is
    q_hold = s.actual_q[5]
    c.run_for(0.3)
    assert c.snapshot().actual_q[5] == pytest.approx(q_hold, abs=2e-3)


def test_direct_torque_beyond_the_speed_limit_is_a_protective_stop() -> None:
    c = _controller()
    c.load_script(
        "def fast():\n  while True:\n    direct_torque([0,0,0,0,0,9], friction_comp=True)\n"
        "  end\nend\n"
    )
    c.run_for(3.0)
    assert c.snapshot().is_protective_stopped
    assert any("speed" in t for t in _safety(c))


@pytest.mark.parametrize("arm", [UR3E, UR5E], ids=["UR3e", "UR5e"])
def test_a_torque_turns_wrist_3_beyond_a_turn_where_it_has_no_limit(arm: RobotModel) -> None:
    # UR's direct_torque_control example turns wrist 3 back and forth with 2.5 Nm: on a UR3e
    # (wrist 3 without end stops) that is no position limit, on a UR5e (+-360 deg) it is
    c = Controller(MujocoPlant(arm=arm), model=arm)
    c.run_for(0.1)
    c.load_script(
        "def w():\n  while True:\n    direct_torque([0,0,0,0,0,1.5], friction_comp=True)\n"
        "  end\nend\n"
    )
    c.run_for(8.0)
    s = c.snapshot()
    if arm.wrist3_unlimited:
        assert s.actual_q[5] > 2 * math.pi and not s.is_protective_stopped
    else:
        assert s.is_protective_stopped
        assert any("joint 5 position limit" in t for t in _safety(c))


def test_a_declared_payload_1_kg_too_light_reads_9_8_n() -> None:
    c = _controller()
    assert max(abs(f) for f in c.snapshot().actual_TCP_force) < 1e-9
    c.load_script("def pl():\n  set_target_payload(0.0, [0, 0, 0.065])\nend\n")
    c.run_for(0.1)
    s = c.snapshot()
    assert s.actual_TCP_force[2] == pytest.approx(-9.81, abs=0.05)
    assert s.tcp_force_scalar == pytest.approx(9.81, abs=0.05)
    c.load_script("def z():\n  zero_ftsensor()\n  textmsg(get_tcp_force())\nend\n")
    c.run_for(0.1)
    assert max(abs(f) for f in c.snapshot().actual_TCP_force) < 1e-6


def test_get_joint_torques_shows_a_push() -> None:
    c = _controller()
    c.push([0.0, 0.0, 20.0, 0.0, 0.0, 0.0])
    c.run_for(0.02)
    tau = np.array(c.api.get_joint_torques())
    assert np.max(np.abs(tau)) > 2.0
