"""Every arm of the table, as a user of that arm would notice it: kinematics, the model, what it
reports, where it reaches, how long its moves take, what its joints carry."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.kinematics import fk_flange, ik_all
from rtde_emu.physics.mujoco_plant import DEFAULT_SCENE, MujocoPlant
from rtde_emu.physics.robots import ARMS, RobotModel
from rtde_emu.protocol import primary
from rtde_emu.server.primary import robot_info
from rtde_emu.state import SafetyMode
from tests.support.controller import program_time

TICK = 0.002
IDS = [a.key for a in ARMS]

# What UR's client library expects each model to report as robotType on the primary interface
# (its RobotType enum; test_robot_type maps ur7e to UR5 and ur12e to UR10, "matching what the
# robot reports over primary").
UR_ROBOT_TYPE = {
    "ur3e": 3, "ur3": 3, "ur5e": 1, "ur7e": 1, "ur5": 1, "ur10e": 2, "ur12e": 2, "ur10": 2,
    "ur16e": 4, "ur18": 5, "ur8long": 6, "ur20": 7, "ur30": 8, "ur15": 9,
}  # fmt: skip


def ur_duration(d: float, a: float, v: float) -> float:
    """UR's trapezoid time for a leading-axis distance d."""
    return d / v + v / a if d > v * v / a else 2.0 * math.sqrt(d / a)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_ik_finds_every_configuration_fk_came_from(arm: RobotModel) -> None:
    rng = np.random.default_rng(17)
    for _ in range(40):
        q = rng.uniform(-math.pi, math.pi, 6)
        sols = ik_all(arm, fk_flange(arm, q))
        assert sols, q
        best = min(float(np.max(np.abs(np.angle(np.exp(1j * (s - q)))))) for s in sols)
        assert best < 1e-8, q
        for s in sols:
            assert np.allclose(fk_flange(arm, s), fk_flange(arm, q), atol=1e-9)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_primary_reports_the_arms_robot_type_and_dh_table(arm: RobotModel) -> None:
    snapshot = Controller(KinematicPlant(model=arm), model=arm).snapshot()
    (msg,) = primary.decode_all(primary.encode_state(snapshot, robot_info(arm)))
    assert isinstance(msg, primary.RobotStateMessage)
    config = msg.package(primary.PackageType.CONFIGURATION_DATA)
    kin = msg.package(primary.PackageType.KINEMATICS_INFO)
    assert config is not None and kin is not None
    assert config["robotType"] == UR_ROBOT_TYPE[arm.key]
    assert [kin[f"DHa[{i}]"] for i in range(6)] == pytest.approx(arm.dh_a)
    assert [kin[f"DHd[{i}]"] for i in range(6)] == pytest.approx(arm.dh_d)
    speeds = [config[f"jointMaxSpeed[{i}]"] for i in range(6)]
    assert speeds == pytest.approx(arm.qd_max)


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_a_pose_beyond_the_reach_is_refused_and_one_inside_is_reached(arm: RobotModel) -> None:
    c = Controller(KinematicPlant(model=arm, table_z=None), model=arm)
    z = arm.dh_d[0] + 0.2 * arm.reach_m  # tool pointing down, a little above the shoulder
    inside = [0.0, -0.7 * arm.reach_m, z, 0.0, math.pi, 0.0]
    program_time(c, f"movej(p{inside}, a=3, v=2)")
    s = c.snapshot()
    assert s.safety_mode is SafetyMode.NORMAL
    assert s.actual_TCP_pose[:3] == pytest.approx(inside[:3], abs=1e-4)

    beyond = [0.0, -1.2 * arm.reach_m, z, 0.0, math.pi, 0.0]
    program_time(c, f"movel(p{beyond}, a=1, v=0.5)")
    s = c.snapshot()
    assert s.safety_mode is SafetyMode.PROTECTIVE_STOP  # movel: as the controller, a stop
    assert s.actual_TCP_pose[:3] == pytest.approx(inside[:3], abs=1e-4)  # and it did not go


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_movej_takes_urs_time_with_the_arms_joint_speed_limit(arm: RobotModel) -> None:
    c = Controller(KinematicPlant(model=arm, table_z=None), model=arm)
    d, a, v = 3.0, 10.0, 3.0  # asks for more than the bigger arms' base joint gives
    goal = [HOME_Q[0] + d, *HOME_Q[1:]]
    measured = program_time(c, f"movej({goal}, a={a}, v={v})")
    expected = ur_duration(d, a, min(v, arm.qd_max[0]))
    assert measured == pytest.approx(expected, rel=0.02, abs=3 * TICK)
    assert max(abs(x) for x in c.snapshot().actual_qd) < 1e-9  # and it stopped there


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_mujoco_holding_torques_match_the_tables_masses(arm: RobotModel) -> None:
    """The MuJoCo model's gravity torques (masses and centres of mass placed in the generated
    bodies) agree with the analytic point-mass torques the kinematic plant computes from the
    table (DH-frame centres of mass) in a stretched pose, where the lever arms are longest."""
    q = [0.4, -0.3, 0.5, -1.2, 0.8, 0.3]
    mj = MujocoPlant(DEFAULT_SCENE, arm=arm)
    mj.reset(q)
    m, d = mj.model, mujoco.MjData(mj.model)
    qadr = [m.joint(n).qposadr[0] for n in (
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
        "wrist_2_joint", "wrist_3_joint")]  # fmt: skip
    d.qpos[qadr] = q
    mujoco.mj_forward(m, d)
    dofs = [m.jnt_dofadr[m.joint(n).id] for n in (
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
        "wrist_2_joint", "wrist_3_joint")]  # fmt: skip
    gravity_mj = np.array(d.qfrc_bias[dofs])  # at rest: gravity only
    kin = KinematicPlant(model=arm, table_z=None)
    kin.reset(q)
    gravity_kin = kin.joint_torques()
    scale = max(abs(gravity_kin[1]), 1.0)
    assert np.allclose(gravity_mj, gravity_kin, atol=0.02 * scale), (gravity_mj, gravity_kin)
    assert abs(gravity_kin[1]) > 2.0 * 9.81 * arm.link_masses[2] * 0.2 * abs(arm.dh_a[1])


@pytest.mark.parametrize("arm", ARMS, ids=IDS)
def test_the_default_scene_at_home_touches_nothing_and_the_cube_is_within_reach(
    arm: RobotModel,
) -> None:
    plant = MujocoPlant(DEFAULT_SCENE, arm=arm)
    plant.reset(HOME_Q)
    plant.step_tick()
    assert plant.arm_collisions() == []
    cube = plant.body_poses()["cube"]
    assert 0.3 * arm.reach_m < math.hypot(cube[0], cube[1]) < 0.8 * arm.reach_m
    m, d = plant.model, plant.data
    touching = {
        tuple(sorted((m.geom(c.geom1).name, m.geom(c.geom2).name))) for c in d.contact[: d.ncon]
    }
    assert touching <= {("cube", "table_top")}


@pytest.mark.parametrize("key", ["ur3e", "ur5e", "ur20"])
def test_an_arm_folded_onto_itself_is_not_a_collision_as_on_urs_controller(key: str) -> None:
    """Neither URSim nor the controller models self-collision; the world still collides."""
    arm = next(a for a in ARMS if a.key == key)
    plant = MujocoPlant(DEFAULT_SCENE.parent / "bare.xml", arm=arm)
    folded = [0.0, -1.5708, 2.9, 2.6, 1.5708, 0.0]  # forearm and wrists back over the upper arm
    plant.reset(folded)
    plant.step_tick()
    assert plant.arm_collisions() == []
    table = MujocoPlant(DEFAULT_SCENE, arm=arm)
    table.reset([0.0, 0.4, 0.0, -1.5708, -1.5708, 0.0])  # the arm stretched down into the table
    table.step_tick()
    assert any(other == "table" for _, other in table.arm_collisions())
