from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.gripper import width_to_count
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.mujoco_plant import DEFAULT_SCENE, MujocoPlant
from rtde_emu.physics.robots import UR3E

SCENES = DEFAULT_SCENE.parent
TCP = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
HOME_NEAR = [1.1, -1.6, 1.8, -1.8, -1.57, -0.45]


def _grasp_pose(plant: MujocoPlant, x: float, y: float, z: float) -> np.ndarray:
    q = kin.ik_nearest(UR3E, [x, y, z, 0.0, np.pi, 0.0], np.array(HOME_NEAR), tcp=TCP)
    assert q is not None
    return np.asarray(q)


def _around(c: Controller, name: str, lift: float = 0.0) -> None:
    """Put the open hand around object ``name`` (fingertips 4 mm above the table)."""
    plant = c.plant
    assert isinstance(plant, MujocoPlant)
    x, y, _ = plant.body_poses()[name][:3]
    q = _grasp_pose(plant, x, y, 0.004 + lift)
    plant.reset(q)
    c.arm.target_q = q  # the arm holds here (test set-up: the controller's own setpoint)
    c.run_for(0.1)


def _lift(c: Controller, dz: float, seconds: float) -> None:
    plant = c.plant
    assert isinstance(plant, MujocoPlant)
    q0 = c.arm.target_q.copy()
    pose = kin.fk_tcp(UR3E, q0, TCP)
    q1 = np.asarray(kin.ik_nearest(UR3E, [*pose[:2], pose[2] + dz, *pose[3:]], q0, tcp=TCP))
    c.load_script(
        "def lift():\n  movej([" + ", ".join(f"{v:.9f}" for v in q1) + f"], t={seconds})\nend\n"
    )
    c.run_for(seconds + 0.3)


@pytest.mark.parametrize(
    ("name", "width"),
    [("cube_small", 0.020), ("cube", 0.030), ("cube_large", 0.040)],
    ids=["20mm", "30mm", "40mm"],
)
def test_closing_on_a_cube_reports_obj_2_and_its_width(name: str, width: float) -> None:
    c = Controller(MujocoPlant(SCENES / "pick_and_place.xml"), gripper_activated=True)
    _around(c, name)
    c.gripper_set([("FOR", 128), ("SPE", 255), ("POS", 255), ("GTO", 1)])
    c.run_for(1.0)
    g = c.snapshot().gripper
    assert g.obj == 2  # stopped by contact while closing
    # 0.2 mm per count; the rubber pads give about 0.5 mm per side under the squeeze
    assert g.pos == pytest.approx(width_to_count(width), abs=6)
    _lift(c, 0.08, 1.0)
    assert c.snapshot().safety_mode.name == "NORMAL"
    z = c.plant.body_poses()[name][2]
    assert z == pytest.approx(width / 2 + 0.08, abs=0.004)  # it moved with the gripper
    c.gripper_set([("POS", 0)])
    c.run_for(1.0)
    assert c.snapshot().gripper.obj == 3
    x_before = c.plant.body_poses()[name][:2]
    c.run_for(0.5)
    assert c.plant.body_poses()[name][2] == pytest.approx(width / 2, abs=0.001)  # dropped
    assert c.plant.body_poses()[name][:2] == pytest.approx(x_before, abs=0.01)  # and stays


SLIPPERY_SCENE = """<mujoco model="slippery">
  <worldbody>
    <geom name="table_top" type="box" size="0.7 0.7 0.02" pos="0 0 -0.02"/>
    <!-- a 0.8 kg polished steel block; priority makes its low friction the contact's -->
    <body name="block" pos="0 -0.30 0.02">
      <freejoint/>
      <geom type="box" size="0.02 0.02 0.02" mass="0.8" friction="0.15 0.005 0.0001"
            priority="1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def slippery(tmp_path: Path) -> Path:
    scene = tmp_path / "slippery.xml"
    scene.write_text(SLIPPERY_SCENE)
    return scene


@pytest.mark.parametrize(("force", "held"), [(0, False), (255, True)], ids=["FOR0", "FOR255"])
def test_grip_force_decides_whether_a_heavy_block_slips(
    slippery: Path, force: int, held: bool
) -> None:
    # holding 0.8 kg needs 2 * mu * F > m g: F > 26 N at mu = 0.15 (FOR 0 is 20 N, 255 is 185 N)
    c = Controller(MujocoPlant(slippery), gripper_activated=True)
    _around(c, "block")
    c.gripper_set([("FOR", force), ("SPE", 255), ("POS", 255), ("GTO", 1)])
    c.run_for(1.0)
    assert c.snapshot().gripper.obj == 2
    _lift(c, 0.06, 1.0)
    c.run_for(1.0)
    z = c.plant.body_poses()["block"][2]
    if held:
        assert z > 0.02 + 0.05  # lifted with the gripper (soft contacts creep a few mm)
    else:
        assert z < 0.02 + 0.02  # it slipped out of the fingers


def test_the_pick_scene_gives_the_boot_tcp_and_payload() -> None:
    s = Controller(MujocoPlant(SCENES / "pick_and_place.xml")).run_for(0.01)
    assert s.tcp_offset == (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    assert (s.payload, s.payload_cog) == (1.0, (0.0, 0.0, 0.065))
    flange_z = kin.fk_flange(UR3E, s.actual_q)[2, 3]
    assert s.actual_TCP_pose[2] == pytest.approx(flange_z - 0.15, abs=1e-9)  # tool points down
    default = Controller(MujocoPlant(DEFAULT_SCENE)).run_for(0.01)
    # the default scene boots with the fingertips as TCP and the Hand-E's own mass as payload
    assert default.tcp_offset == (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    assert default.payload == pytest.approx(1.0) and default.payload_cog[2] == pytest.approx(
        0.065, abs=1e-3
    )
    assert max(abs(f) for f in default.actual_TCP_force) < 1e-9  # the payload matches the tool
