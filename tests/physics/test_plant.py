from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest

from rtde_emu.physics import mujoco_plant as mujoco_plant_module
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.kinematics import fk_flange, matrix_to_rotvec
from rtde_emu.physics.mujoco_plant import DEFAULT_SCENE, MujocoPlant
from rtde_emu.physics.plant import HANDE_STROKE_M, HANDE_TCP_Z_M, JointValues, Plant
from rtde_emu.physics.robots import UR3E

HOME = np.array([0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0])
ZERO = np.zeros(6)
ONE_RAD_S = np.ones(6)
CUBE_XYZ = (0.0, -0.30, 0.015)  # the cube of models/scenes/default.xml
TICK = 0.002

PLANTS: dict[str, Callable[[], Plant]] = {
    "mujoco": lambda: MujocoPlant(DEFAULT_SCENE),
    "kinematic": KinematicPlant,
}


@pytest.fixture(params=sorted(PLANTS), ids=sorted(PLANTS))
def plant(request: pytest.FixtureRequest) -> Plant:
    p = PLANTS[request.param]()
    p.reset(HOME)
    return p


@pytest.fixture
def mujoco_plant() -> MujocoPlant:
    p = MujocoPlant(DEFAULT_SCENE)
    p.reset(HOME)
    return p


def _hold(plant: Plant, q: JointValues, ticks: int) -> None:
    for _ in range(ticks):
        plant.set_joint_target(q, ZERO, ZERO)
        plant.step_tick()


def _ik_flange(target: np.ndarray, q0: JointValues) -> np.ndarray:
    """Joint angles putting tool0 at ``target`` (Newton steps on UR's DH kinematics), each
    joint within half a turn of ``q0``: a joint-space line from ``q0`` then turns no joint
    the long way round (wrapped to (-pi, pi] instead, the shoulder of the grasp came out at
    2.81 rad and the one 100 mm above at -3.09 rad on one machine: the line between them swept
    the hand through the table)."""
    q = np.array(q0, dtype=float)
    for _ in range(100):
        t = fk_flange(UR3E, q)
        err = np.r_[target[:3, 3] - t[:3, 3], matrix_to_rotvec(target[:3, :3] @ t[:3, :3].T)]
        if np.abs(err).max() < 1e-12:
            break
        jac = np.zeros((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = 1e-7
            t2 = fk_flange(UR3E, q + dq)
            jac[:, j] = np.r_[t2[:3, 3] - t[:3, 3], matrix_to_rotvec(t2[:3, :3] @ t[:3, :3].T)]
        q = q + np.linalg.solve(jac / 1e-7, err)
    base = np.asarray(q0, dtype=float)
    return base + (q - base + math.pi) % (2 * math.pi) - math.pi


def _tool_down_at(x: float, y: float, tcp_z: float) -> np.ndarray:
    """Flange pose with the tool pointing down and the TCP at (x, y, tcp_z)."""
    t = np.eye(4)
    t[:3, :3] = np.diag([1.0, -1.0, -1.0])  # fingers close along base y
    t[:3, 3] = (x, y, tcp_z + HANDE_TCP_Z_M)
    return t


# ---------------------------------------------------------------------------- joints
def _ramp(
    plant: Plant, speed: np.ndarray, ticks: int, settle: int = 0, ramp_s: float = 0.2
) -> tuple[float, float, float, list[int]]:
    """A setpoint accelerating each joint to its ``speed`` (rad/s) in ``ramp_s``, then steady
    (the arm touches nothing on the way), after ``settle`` ticks holding still: the worst
    position error in the ramp (and 50 ticks after), the worst position and speed error once
    steady, and the physics steps of each tick (MuJoCo's own step counter; none for a plant
    without one)."""
    q0 = np.array([0.0, -1.3, 1.0, -1.3, -1.57, 0.0])
    plant.reset(q0)
    _hold(plant, q0, settle)
    q, qd = q0.copy(), np.zeros(6)
    accel = speed / ramp_s
    ramp_ticks = round(ramp_s / TICK)
    ramp_err, steady_err, speed_err, steps = 0.0, 0.0, 0.0, []
    timer = (
        plant.data.timer[mujoco.mjtTimer.mjTIMER_STEP] if isinstance(plant, MujocoPlant) else None
    )
    for i in range(ticks):
        qdd = accel if i < ramp_ticks else ZERO
        q = q + qd * TICK + 0.5 * qdd * TICK**2
        qd = qd + qdd * TICK
        before = 0 if timer is None else int(timer.number)
        plant.set_joint_target(q, qd, qdd)
        plant.step_tick()
        if timer is not None:
            steps.append(int(timer.number) - before)
        err = float(np.abs(plant.joint_positions() - q).max())
        if i < ramp_ticks + 50:
            ramp_err = max(ramp_err, err)
        else:
            steady_err = max(steady_err, err)
            speed_err = max(speed_err, float(np.abs(plant.joint_velocities() - qd).max()))
    return ramp_err, steady_err, speed_err, steps


def test_joints_track_a_ramp_setpoint_closely(plant: Plant) -> None:
    assert isinstance(plant, Plant)
    assert plant.tick_s == TICK
    speed = np.array([1.0, 0.3, -0.4, 1.0, 0.8, 1.0])  # rad/s once up to speed
    ramp_err, steady_err, steady_vel_err, _ = _ramp(plant, speed, 500)
    assert ramp_err < 1e-4
    assert steady_err < 1e-6  # the requirement is "well under 1e-3 rad"
    assert steady_vel_err < 1e-4
    assert plant.arm_collisions() == []


def test_a_free_space_tick_is_one_physics_step_and_tracks_as_the_docstring_states(
    mujoco_plant: MujocoPlant, monkeypatch: pytest.MonkeyPatch
) -> None:
    # 5 rad/s^2 to 1 rad/s; before it, 0.2 s holding: the cube, put back by the reset, rests
    ramp_err, steady_err, speed_err, steps = _ramp(mujoco_plant, ONE_RAD_S, 350, settle=100)
    assert set(steps) == {1}  # touching nothing, fingers still: one step a tick
    assert ramp_err < 5e-5  # 4e-5 rad in a 5 rad/s^2 ramp (mujoco_plant's docstring)
    assert steady_err < 1e-9 and speed_err < 1e-7
    monkeypatch.setattr(mujoco_plant_module, "FREE_SPACE_STEP", False)
    ramp_2, steady_2, speed_2, steps_2 = _ramp(mujoco_plant, ONE_RAD_S, 350, settle=100)
    assert set(steps_2) == {2}
    assert ramp_2 < 2.5e-5 < ramp_err  # two steps a tick: half the ramp's error
    assert steady_2 < 1e-9 and speed_2 < 1e-7


def test_moving_fingers_and_contacts_take_full_physics_steps(mujoco_plant: MujocoPlant) -> None:
    plant = mujoco_plant
    timer = plant.data.timer[mujoco.mjtTimer.mjTIMER_STEP]

    def steps(ticks: int, q: JointValues = HOME) -> list[int]:
        out = []
        for _ in range(ticks):
            before = int(timer.number)
            plant.set_joint_target(q, ZERO, ZERO)
            plant.step_tick()
            out.append(int(timer.number) - before)
        return out

    plant.set_gripper_target(0.0, 0.05, 20.0)
    assert set(steps(100)) == {2}  # the fingers close: full steps
    plant.reset(HOME)
    assert steps(1) == [1]  # fingers still, nothing touched
    plant.reset(HOME)
    plant.seek_contact()  # the same tick in force mode
    assert steps(1) == [2]
    plant.reset(HOME)
    q_grasp, _ = _cube_poses()
    plant.reset(q_grasp)
    plant.set_gripper_target(0.0, 0.15, 100.0)
    steps(400, q_grasp)  # closed on the cube: it is held, contacts every tick
    assert plant.gripper().blocked
    assert set(steps(50, q_grasp)) == {2}


def test_joints_hold_the_last_setpoint_when_no_new_one_arrives(plant: Plant) -> None:
    q = HOME.copy()
    qd = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])
    for _ in range(100):
        q = q + qd * TICK
        plant.set_joint_target(q, qd, ZERO)
        plant.step_tick()
    for _ in range(250):  # no more setpoints
        plant.step_tick()
    assert plant.joint_positions() == pytest.approx(q, abs=1e-4)
    assert plant.joint_velocities() == pytest.approx(ZERO, abs=1e-3)


def test_flange_pose_is_the_forward_kinematics_of_the_actual_joints(plant: Plant) -> None:
    q = np.array([0.4, -1.1, 0.7, -1.2, -1.4, 0.3])
    plant.reset(q)
    _hold(plant, q, 5)
    assert plant.flange_pose() == pytest.approx(fk_flange(UR3E, plant.joint_positions()), abs=1e-9)


def test_both_plants_report_the_same_static_gravity_torques() -> None:
    mj, kin = MujocoPlant(DEFAULT_SCENE), KinematicPlant()
    for q in ([0.0, -1.0, 0.5, -1.0, 0.5, 0.0], [1.0, -0.4, 0.3, -2.0, -1.57, 1.0], HOME):
        mj.reset(q)
        kin.reset(q)
        _hold(mj, q, 50)
        _hold(kin, q, 1)
        assert mj.joint_torques() == pytest.approx(kin.joint_torques(), abs=0.01)
    mj.reset([0.0, -0.3, 0.0, -1.57, 0.0, 0.0])  # upper arm and forearm nearly horizontal
    _hold(mj, [0.0, -0.3, 0.0, -1.57, 0.0, 0.0], 50)
    assert abs(mj.joint_torques()[1]) > 10.0  # the shoulder carries the stretched arm


def test_bad_setpoints_are_rejected(plant: Plant) -> None:
    with pytest.raises(ValueError, match="6 joint values"):
        plant.set_joint_target([0.0] * 5, ZERO, ZERO)
    with pytest.raises(ValueError, match="not finite"):
        plant.set_joint_target([0.0, math.nan, 0, 0, 0, 0], ZERO, ZERO)
    with pytest.raises(ValueError, match="bad gripper target"):
        plant.set_gripper_target(0.02, -0.1, 50.0)


# ---------------------------------------------------------------------------- gripper
def test_empty_gripper_closes_at_the_commanded_speed_and_opens_to_50_mm(plant: Plant) -> None:
    assert plant.gripper().width_m == pytest.approx(HANDE_STROKE_M)
    plant.set_gripper_target(0.0, 0.05, 20.0)
    _hold(plant, HOME, 250)  # 0.5 s at 50 mm/s
    g = plant.gripper()
    assert g.width_m == pytest.approx(0.025, abs=0.0015)
    assert g.velocity_m_s == pytest.approx(-0.05, abs=0.002)
    assert not g.blocked
    _hold(plant, HOME, 350)
    g = plant.gripper()
    assert g.width_m < 0.0005
    assert not g.blocked  # closed on nothing: at the target, no object
    plant.set_gripper_target(HANDE_STROKE_M, 0.15, 20.0)
    _hold(plant, HOME, 250)
    g = plant.gripper()
    assert g.width_m == pytest.approx(HANDE_STROKE_M, abs=2e-4)
    assert g.velocity_m_s == pytest.approx(0.0, abs=1e-3)
    assert not g.blocked


def test_the_same_gripper_target_after_a_reset_closes_the_fingers_again(plant: Plant) -> None:
    # the controller sends its gripper target every tick; a reset opens the hand, and the
    # target it sent before must act again when it comes again
    plant.set_gripper_target(0.0, 0.15, 20.0)
    _hold(plant, HOME, 250)
    assert plant.gripper().width_m < 0.0005
    plant.reset(HOME)
    assert plant.gripper().width_m == pytest.approx(HANDE_STROKE_M)
    plant.set_gripper_target(0.0, 0.15, 20.0)
    _hold(plant, HOME, 250)
    assert plant.gripper().width_m < 0.0005


def _cube_poses() -> tuple[np.ndarray, np.ndarray]:
    """The open hand around the cube (fingertips 4 mm above the table), and 100 mm above."""
    x, y, _ = CUBE_XYZ
    start = [-math.pi / 2, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0]
    q_grasp = _ik_flange(_tool_down_at(x, y, 0.004), start)
    return q_grasp, _ik_flange(_tool_down_at(x, y, 0.104), q_grasp)


def _travel(plant: Plant, q_from: np.ndarray, q_to: np.ndarray) -> None:
    """From ``q_from`` to ``q_to`` along the joint-space line in 1 s, moving all along."""
    for i in range(1, 501):
        s = i / 500
        plant.set_joint_target(q_from + s * (q_to - q_from), (q_to - q_from), ZERO)
        plant.step_tick()


def test_gripper_stops_on_the_cube_holds_it_while_lifting_and_releases_it(
    mujoco_plant: MujocoPlant,
) -> None:
    plant = mujoco_plant
    x, y, z = CUBE_XYZ
    q_grasp, q_lift = _cube_poses()
    plant.reset(q_grasp)  # open hand around the cube
    assert plant.body_poses()["cube"] == pytest.approx((x, y, z, 1.0, 0.0, 0.0, 0.0), abs=1e-9)
    assert plant.arm_collisions() == []

    plant.set_gripper_target(0.0, 0.05, 50.0)
    _hold(plant, q_grasp, 400)
    g = plant.gripper()
    assert g.blocked
    assert g.width_m == pytest.approx(0.030, abs=0.002)
    assert g.force_n == pytest.approx(50.0, rel=0.05)
    assert plant.arm_collisions() == []  # pads on the cube are a grasp, not a collision

    _travel(plant, q_grasp, q_lift)  # lift 100 mm in 1 s
    _hold(plant, q_lift, 100)
    cube = plant.body_poses()["cube"]
    assert cube[2] == pytest.approx(z + 0.100, abs=0.003)
    assert cube[:2] == pytest.approx((x, y), abs=0.002)
    assert plant.gripper().blocked

    plant.set_gripper_target(HANDE_STROKE_M, 0.15, 20.0)
    _hold(plant, q_lift, 500)
    assert plant.gripper().width_m == pytest.approx(HANDE_STROKE_M, abs=2e-4)
    assert not plant.gripper().blocked
    assert plant.body_poses()["cube"][2] == pytest.approx(z, abs=0.001)  # back on the table


def test_a_cube_that_came_to_rest_while_the_arm_moved_is_still_grasped_and_lifted(
    mujoco_plant: MujocoPlant,
) -> None:
    # While the arm moves, the resting cube sleeps in MuJoCo's islands (no integration, no
    # collision of its own); the fingers' contact must wake it as if it had never slept.
    plant = mujoco_plant
    z = CUBE_XYZ[2]
    q_grasp, q_above = _cube_poses()
    plant.reset(q_above)
    _travel(plant, q_above, q_grasp)  # down 100 mm around the cube: the arm moves all along
    d = plant._d  # the state the test is about
    assert d.ntree_awake < plant._m.ntree, "the resting cube did not sleep"
    plant.set_gripper_target(0.0, 0.05, 50.0)
    _hold(plant, q_grasp, 400)
    assert plant.gripper().blocked
    assert plant.gripper().width_m == pytest.approx(0.030, abs=0.002)
    _travel(plant, q_grasp, q_above)
    _hold(plant, q_above, 100)
    assert plant.body_poses()["cube"][2] == pytest.approx(z + 0.100, abs=0.003)


def test_kinematic_plant_has_no_objects_and_never_blocks() -> None:
    plant = KinematicPlant()
    plant.reset(HOME, gripper_width_m=0.03)
    plant.set_gripper_target(0.0, 0.02, 185.0)
    _hold(plant, HOME, 1000)
    assert plant.gripper().width_m == 0.0
    assert not plant.gripper().blocked
    assert plant.body_poses() == {}


# ---------------------------------------------------------------------------- collisions
def test_no_arm_collisions_in_the_home_pose(plant: Plant) -> None:
    _hold(plant, HOME, 50)
    assert plant.arm_collisions() == []


def test_forearm_pushed_into_the_table_is_reported(plant: Plant) -> None:
    # upper arm and forearm slope down towards -x, wrist 2 axis up, hand pointing sideways
    q0 = np.array([0.0, 0.1, 0.1, math.pi - 0.2, 0.0, 0.0])
    plant.reset(q0)
    _hold(plant, q0, 5)
    assert plant.arm_collisions() == []
    seen: set[tuple[str, str]] = set()
    qd = np.array([0.0, 0.25, 0.0, 0.0, 0.0, 0.0])  # shoulder lift lowers the arm
    for i in range(1, 501):
        plant.set_joint_target(q0 + qd * i * TICK, qd, ZERO)
        plant.step_tick()
        seen.update(plant.arm_collisions())
    assert ("forearm_link", "table") in seen
    assert all(robot != "table" for robot, _ in seen)


def test_reset_outside_the_joint_ranges_is_rejected(plant: Plant) -> None:
    with pytest.raises(ValueError, match="outside the joint ranges"):
        plant.reset([0.0, 7.0, 0.0, 0.0, 0.0, 0.0])
    plant.reset([0.0, -1.57, 0.0, -1.57, 0.0, 20.0])  # wrist 3 turns without limit
    assert plant.joint_positions()[5] == pytest.approx(20.0)


def test_both_plants_agree_on_which_links_touch_the_table() -> None:
    mj, kin = MujocoPlant(DEFAULT_SCENE), KinematicPlant()
    model, data = mj.model, mj.data
    base = model.body("base").id
    robot_geoms = [g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == base]
    rng = np.random.default_rng(11)
    compared = touching = 0
    for _ in range(5000):
        if compared == 300:
            break
        q, width = rng.uniform(-math.pi, math.pi, 6), rng.uniform(0.0, HANDE_STROKE_M)
        mj.reset(q, gripper_width_m=width)
        centres = data.geom_xpos[robot_geoms]
        if centres[:, 2].min() < -0.01 or np.abs(centres[:, :2]).max() > 0.65:
            continue  # deep under the table top, or beyond its edge: the plants differ there
        kin.reset(q, gripper_width_m=width)
        on_table = [pair for pair in mj.arm_collisions() if pair[1] == "table"]
        assert on_table == kin.arm_collisions(), q.tolist()
        compared += 1
        touching += bool(on_table)
    assert compared == 300
    assert touching > 30  # the sample does exercise contacts


def test_a_robot_mounted_off_the_scene_origin_reports_poses_in_its_base_frame(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs a notice about the empty prefix to ./MUJOCO_LOG.TXT
    scene = tmp_path / "mounted.xml"
    scene.write_text(
        f"""<mujoco>
          <compiler angle="radian"/>
          <option timestep="0.0005" integrator="implicitfast" impratio="10"/>
          <worldbody>
            <frame name="arm_mount" pos="0.5 0.2 0.1" euler="0 0 {math.pi / 2}"/>
            <body name="box" pos="0.5 -0.1 0.12">
              <freejoint/><geom type="box" size="0.02 0.02 0.02"/>
            </body>
          </worldbody>
        </mujoco>"""
    )
    plant = MujocoPlant(scene)
    q = [0.3, -1.2, 0.8, -1.0, 0.5, 0.2]
    plant.reset(q)
    assert plant.flange_pose() == pytest.approx(fk_flange(UR3E, q), abs=1e-12)
    half = math.sqrt(0.5)  # the box is turned by -90 degrees about z, seen from the base
    assert plant.body_poses()["box"] == pytest.approx(
        (-0.3, 0.0, 0.02, half, 0.0, 0.0, -half), abs=1e-12
    )
