"""MuJoCo simulation of a UR arm (any of physics/robots.py) with its Robotiq Hand-E.

Theory of operation
-------------------
*Loading.* The scene (by default ``models/scenes/default.xml``) is composed with the arm's
generated model (physics/scene.py, physics/arm_model.py) and compiled once. Every name
the plant needs (the six UR joints and their motors, the two finger joints and their position
actuators, sites ``base`` and ``tool0``, free object bodies) is resolved to an index at load,
so a tick does no string look-ups. The controller period must be a whole number of physics
steps (``n_substeps = tick_s / timestep``), otherwise :class:`PhysicsError` at load.

*Arm control: computed torque at every physics step.* The joints are torque motors limited to
UR's joint torques. A setpoint ``(q_T, qd_T, qdd_T)`` is what the arm must be at when the tick
ends, at time ``T``; inside the tick the reference is the quadratic through it,
``q_r(t) = q_T + qd_T (t - T) + qdd_T (t - T)^2 / 2``. Before each physics step, with the
state-dependent terms of the current state (``mj_step1``), the plant applies::

    a   = qdd_r + kp (q_r - q) + kd (qd_r - qd)          # kp = w^2, kd = 2 w (critical)
    tau = M(q) a + qfrc_bias(q, qd) - qfrc_passive(q, qd)

then integrates (``mj_step2``). ``M a`` is the full mass matrix (armature and the attached
gripper included) times ``a`` on the arm joints; ``qfrc_bias`` is gravity plus Coriolis;
``qfrc_passive`` removes the joint damping. With an exact model the error dynamics is a
critically damped ``w = 250 rad/s`` loop running at 1 kHz: steady motion at 1 rad/s tracks to
better than 1e-8 rad, a 5 rad/s^2 acceleration phase to about 2e-5 rad. Contacts are not fed
forward: pushing into the table saturates the motors at their torque limit, as on the real
arm before its protective stop.

*Free space: one physics step per tick.* A tick whose starting state touches nothing
(``mj_step1`` found no contact), with the fingers still (at their set points, slower than
``FREE_STEP_FINGER_SPEED``), no push, no torque drive and no task that seeks contact (force
mode and freedrive call :meth:`seek_contact`) integrates the whole period in one step of
``n_substeps * timestep``; any other tick takes its ``n_substeps`` steps. A moving arm in the
default scene spends most ticks this way and each costs one step's collision, dynamics and
control less (bench/headroom.py, target 1, against a reference stepping twice). The loop is
then ``w h = 0.5`` at 500 Hz (the finger servos, ``w h = 2`` with their damping implicit, stay
stable while unsaturated, hence the still-finger condition): steady motion still tracks to
1e-10 rad and 1e-8 rad/s, a 5 rad/s^2 ramp to 4e-5 rad instead of 2e-5 (tests/physics/
test_plant.py). What it costs at a contact: the contact is seen at the next tick's start, so
a contact that begins in a one-step tick is up to one step deeper (0.25 m/s into the table:
first penetration 0.5 mm instead of 0.2 mm, the stop's peak tool force 317 N instead of 218
N, the protective stop one tick later); from then on every tick in contact takes full steps.
A force-mode press takes full steps all along (its first touch stays at ~106 N, under the
150 N tool force limit). ``FREE_SPACE_STEP = False`` turns this off.

*Gripper.* Each finger is a MuJoCo position servo (``kp``, ``kv`` in hande.xml) whose force
limit the plant sets to the requested grip force. The plant moves the servo set point towards
the requested closure at half the requested opening speed per finger (the opening changes at
the full speed) and feeds the set point's velocity forward. A finger that meets an object
stops there and squeezes with the force limit; the set point is kept within a little more
than ``force / kp`` of the finger, so the finger resumes at the commanded speed if the object
goes away. ``blocked`` means: a finger pushes at (nearly) its force limit and is more than
1 mm short of its goal, and the opening has (nearly) stopped changing.

*Rest: no work that cannot change the answer.* A robot at rest (no motion, fingers still,
objects settled) spends most of its life holding still, and stepping MuJoCo then only
reproduces the same state to within 1e-9. After every stepped tick the plant checks whether
every degree of freedom (arm, fingers and free objects) moves slower than ``SLEEP_SPEED`` and
the tick's inputs were a hold (setpoint unchanged, to within ``HOLD_TOLERANCE``, with zero
speed; finger set points unchanged); after ``SLEEP_AFTER_TICKS`` such ticks in a row it
*sleeps*: ``step_tick`` only
advances the simulated time, and every reading (joints, torques, contacts, the wrench) is the
state of the last stepped tick, computed once. Any new input wakes it before the next tick:
a different joint setpoint or one with speed, a different gripper target or force, a reset,
or :meth:`wake` (for code that writes ``data`` itself, such as MuJoCo's viewer). Asleep, a
tick costs a few microseconds instead of two physics steps.

*Objects at rest sleep while the arm moves.* The plant turns on MuJoCo's island sleeping
(``mjENBL_SLEEP``, at MuJoCo's default ``sleep_tolerance``): a free object that has come to
rest (the cube on the table) stops being integrated and collided until something wakes it:
a contact with an awake body (the fingers, the arm, another object), a force applied to it,
or its position written (a reset). The arm, being actuated, never sleeps this way. A moving
arm's physics steps then cost what its own contacts cost: about 40-130 us less per tick in
the default scene (bench/headroom.py, target 1). A cell's shared world (several arms) keeps
every tree awake: MuJoCo 4.0.1 stops with "mju_makeFrame: xaxis of contact frame undefined"
in the forward pass of such a world with sleeping on.

*Warnings are errors.* After each tick the plant reads MuJoCo's warning counters
(``data.warning[...].number``); any non-zero counter raises :class:`PhysicsError` naming it.
The plant stays broken until :meth:`MujocoPlant.reset`, which also clears the counters.

*Frames.* Poses are reported relative to the site ``base`` (UR's base frame). In the default
scene that site is the world origin; a scene may put the robot elsewhere and nothing changes
for the controller.

*External wrench and torque drive* (controller/force.py uses them). :meth:`set_push` applies a
wrench at the site ``tcp`` (MuJoCo's ``xfrc_applied`` on the tool's body, the torque moved to
the body's centre of mass every tick): a hand on the tool, or anything the world does that
the scene does not model; the flange sensor (:meth:`tcp_wrench`) measures it like a contact.
:meth:`set_joint_torque` replaces the computed-torque loop for one tick: the motors give the
commanded torques plus gravity and Coriolis compensation (``qfrc_bias``), within the motors'
torque limits. The joints' viscous damping (the drives' losses) stays in torque control, with
friction compensation too: the controller's friction compensation removes the Coulomb friction
of its model, which the emulated joints do not have, and no model removes a drive's losses
entirely. (Choice: UR's client library runs its direct_torque_control example, 2.5 Nm at
0.2 Hz on wrist 3 with full compensation, on URSim within the wrist's speed limit; with the
damping cancelled a simulated wrist is a free inertia and spins past it in 0.7 s.) A push or a
torque command keeps the plant awake.

*Scene defaults.* A scene may give the TCP offset and the payload the robot boots with, as
``<custom><numeric name="rtde_emu:tcp" data="x y z rx ry rz"/>`` and
``<numeric name="rtde_emu:payload" data="kg cx cy cz"/>`` (:attr:`scene_tcp`,
:attr:`scene_payload`); the payload is what the controller is told, the simulated bodies keep
their own masses.

*Where the parts live.* This module holds :class:`MujocoPlant` (loading, commands, the tick and
its control) and :func:`step_arms`. The joint, gripper, collision and body readings are its
base class :class:`~rtde_emu.physics.mujoco_readings.PlantReadings`
(physics/mujoco_readings.py), whose own base
:class:`~rtde_emu.physics.mujoco_sensing.ToolSensing` (physics/mujoco_sensing.py) holds the
readings of the tool (site poses, the flange sensor's wrench, the tool's gravity and frames);
the look-ups in the compiled scene at load (names to indices, scene numerics, geom classes)
are in physics/mujoco_lookup.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import mujoco
import numpy as np

from rtde_emu.physics.mujoco_lookup import (
    _actuator_of,
    _classify_geoms,
    _custom_numeric,
    _has_site,
    _index,
    _joint,
    _site,
    _substeps,
    _tool_geoms,
)
from rtde_emu.physics.mujoco_readings import PlantReadings
from rtde_emu.physics.mujoco_sensing import Vector
from rtde_emu.physics.plant import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    HANDE_FORCE_MIN_N,
    HANDE_STROKE_M,
    JointValues,
    PhysicsError,
    as_joint_vector,
)
from rtde_emu.physics.robots import UR3E, RobotModel
from rtde_emu.physics.scene import SceneError, scene_mjcf
from rtde_emu.state import TICK_S

__all__ = ["DEFAULT_SCENE", "MujocoPlant"]

DEFAULT_SCENE = Path(__file__).resolve().parents[1] / "models" / "scenes" / "default.xml"
"""The repository's default scene: the arm with its Hand-E on a table and one 30 mm cube."""

ARM_CONTACT_BIT = 2
"""contype of a lone arm's geoms: the world's geoms (1) touch it, its own do not (collide_as)."""
_TRACKING_OMEGA = 250.0  # rad/s, bandwidth of the computed-torque error dynamics
_FINGER_CLOSURE_MAX = HANDE_STROKE_M / 2.0
OBJECT_SLEEP = True
"""False: free objects never sleep in MuJoCo's islands (bench/headroom.py's reference)."""
FREE_SPACE_STEP = True
"""False: every tick takes its ``n_substeps`` physics steps, in free space too (module
docstring; bench/headroom.py's reference)."""
FREE_STEP_FINGER_SPEED = 1e-3
"""m/s: a finger slower than this is still (one physics step per tick allowed; module
docstring)."""
SLEEP_SPEED = 1e-6
"""rad/s and m/s: every degree of freedom slower than this counts as at rest."""
SLEEP_AFTER_TICKS = 25
_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)  # the held setpoint's speed and acceleration, shared

HOLD_TOLERANCE = (1e-12, 1e-9, 1e-6)
"""A setpoint within 1e-12 rad of the one held, with speeds below 1e-9 rad/s and accelerations
below 1e-6 rad/s^2 (each moves a joint by about 1e-12 rad in a tick), is a hold.

A program that holds the arm by commanding its own measured joints (a servo loop fed with
``get_actual_joint_positions()``, as a driver's script does between commands) moves its
setpoint by the simulation's last bits every tick; without a tolerance the arm would never
come to rest and ``actual_q`` would jitter at 1e-17 instead of standing still."""
"""Ticks at rest in a row (50 ms) before the plant stops stepping (see the module docstring)."""
_WARNING_NAMES = tuple(mujoco.mjtWarning(i).name for i in range(int(mujoco.mjtWarning.mjNWARNING)))


class MujocoPlant(PlantReadings):
    """A UR arm + Hand-E scene stepped by MuJoCo, one 2 ms controller tick at a time.

    Args:
        scene_path: MJCF scene (physics/scene.py): the world the arm stands in, or a scene
            with its own arm (joints, motors and sites named as physics/arm_model.py names
            them). Defaults to :data:`DEFAULT_SCENE`.
        arm: the arm put into the scene (ignored by a scene with its own arm).
        tick_s: controller period; must be a whole number of the scene's physics steps.
        prefix: the arm's name prefix in a world of several arms (``"left/"``).
        shared: ``(model, data, step_world)`` of a cell's world (physics/cell.py): the plant
            is then one arm of it; ``scene_path`` is not read, a tick steps the whole world
            and a reset puts back this arm and the world's objects only.

    Raises:
        PhysicsError: the scene does not compile, lacks a required element, or its timestep
            does not divide ``tick_s``.
    """

    def __init__(
        self,
        scene_path: Path | str = DEFAULT_SCENE,
        *,
        tick_s: float = TICK_S,
        arm: RobotModel = UR3E,
        prefix: str = "",
        shared: tuple[mujoco.MjModel, mujoco.MjData, Callable[[], None]] | None = None,
    ) -> None:
        path = Path(scene_path).resolve()  # MuJoCo 4.0.1 mis-joins nested relative paths
        self._world_step: Callable[[], None] | None = None
        if shared is not None:
            model, data, self._world_step = shared
        else:
            try:
                xml = scene_mjcf(path, arm)
                if xml is None:
                    model = mujoco.MjModel.from_xml_path(str(path))
                else:
                    model = mujoco.MjModel.from_xml_string(xml)
            except (ValueError, SceneError) as exc:
                raise PhysicsError(f"cannot load scene {path}: {exc}") from exc
            data = mujoco.MjData(model)
        self.scene_path = path
        self.arm = arm
        self.prefix = prefix
        self.tick_s = float(tick_s)
        self.n_substeps = _substeps(self.tick_s, float(model.opt.timestep))
        if model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise PhysicsError("the RK4 integrator cannot be split into mj_step1/mj_step2")
        self._m = model
        self._d = data
        # MuJoCo's warning counters, a view of this MjData's own memory (read after every tick)
        self._warnings = data.warning.number
        self._h = float(model.opt.timestep)
        if shared is None and OBJECT_SLEEP:  # module docstring; a cell's world stays awake
            model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
        joint_names = [prefix + n for n in ARM_JOINT_NAMES]
        finger_names = [prefix + n for n in FINGER_JOINT_NAMES]

        self._aq = _index([_joint(model, n, "qpos") for n in joint_names])
        self._av = _index([_joint(model, n, "dof") for n in joint_names])
        self._aa = _index([_actuator_of(model, n) for n in joint_names])
        if not all(isinstance(ix, slice) for ix in (self._aq, self._av, self._aa)):
            # step_tick works on views of the arm's part of MjData's vectors
            raise PhysicsError(
                "the six UR joints and their motors must be consecutive in the scene"
            )
        self._fq = tuple(_joint(model, n, "qpos") for n in finger_names)
        self._fv = tuple(_joint(model, n, "dof") for n in finger_names)
        self._fa = tuple(_actuator_of(model, n) for n in finger_names)
        self._fin_kp = tuple(float(model.actuator_gainprm[a, 0]) for a in self._fa)
        self._fin_kv = tuple(-float(model.actuator_biasprm[a, 2]) for a in self._fa)
        if min(self._fin_kp) <= 0.0:
            raise PhysicsError("the finger actuators must be position servos (kp > 0)")
        arm_joints = [model.joint(n).id for n in joint_names]
        self._q_lo = np.array(
            [model.jnt_range[j, 0] if model.jnt_limited[j] else -np.inf for j in arm_joints]
        )
        self._q_hi = np.array(
            [model.jnt_range[j, 1] if model.jnt_limited[j] else np.inf for j in arm_joints]
        )
        self._site_base = _site(model, prefix + "base")
        self._site_tool0 = _site(model, prefix + "tool0")
        self._kp = _TRACKING_OMEGA**2
        self._kd = 2.0 * _TRACKING_OMEGA

        self._geom_class, self._geom_body_name = _classify_geoms(
            model, self._site_tool0, finger_names
        )
        if self._world_step is None:
            self.collide_as(ARM_CONTACT_BIT, 1)
        self._site_tcp = (
            _site(model, prefix + "tcp") if _has_site(model, prefix + "tcp") else self._site_tool0
        )
        self._tool_geom = _tool_geoms(model, self._site_tool0)
        self.scene_tcp = _custom_numeric(model, "rtde_emu:tcp", 6)
        """TCP offset the robot boots with (``<numeric name="rtde_emu:tcp">``), or None."""
        self.scene_payload = _custom_numeric(model, "rtde_emu:payload", 4)
        """Payload mass and centre of gravity (``rtde_emu:payload``: kg, x, y, z), or None."""
        self._force6 = np.zeros(6)
        flange_body = int(model.site_bodyid[self._site_tool0])
        self._tool_roots = [
            b for b in range(1, model.nbody) if int(model.body_parentid[b]) == flange_body
        ]
        # the tool's mass and each root body's share of it: constants of the model
        self._tool_mass = float(sum(model.body_subtreemass[b] for b in self._tool_roots))
        self._tool_weights = (
            np.array([model.body_subtreemass[b] for b in self._tool_roots]) / self._tool_mass
            if self._tool_mass > 0.0
            else np.zeros(len(self._tool_roots))
        )
        self._push_body = int(model.site_bodyid[self._site_tcp])
        self._push: Vector | None = None  # (F, T) in the world frame, at the site tcp
        self._tau_cmd: Vector | None = None  # torque drive for the next tick
        self._tau_lo = np.array(model.actuator_ctrlrange[self._aa, 0])
        self._tau_hi = np.array(model.actuator_ctrlrange[self._aa, 1])
        self._free_bodies = [
            (model.body(model.jnt_bodyid[j]).name, int(model.jnt_qposadr[j]))
            for j in range(model.njnt)
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
        ]

        # scratch vectors, reused every physics step
        self._acc = np.zeros(model.nv)
        self._macc = np.zeros(model.nv)
        # (k - n) * h: the start of physics step k, relative to the tick's end
        self._substep_dt = tuple((k - self.n_substeps) * self._h for k in range(self.n_substeps))
        # views into MjData (fixed buffers): the arm's part of each vector, made once
        av = self._av
        self._arm_views = (
            data.qpos[self._aq], data.qvel[av], data.ctrl[self._aa], self._acc[av],
            self._macc[av], data.qfrc_bias[av], data.qfrc_passive[av],
        )  # fmt: skip
        # and what the readings take every tick: a view made once costs a third of an index
        # into MjData's attribute each time (0.18 against 0.55 us on this machine)
        self._state_views = (data.qpos, data.qvel, data.actuator_force, data.ctrl)
        self._joint_views = (*self._arm_views[:2], data.actuator_force[self._aa])
        roots = self._tool_roots
        self._tool_views = (
            data.subtree_com[roots[0]] if len(roots) == 1 else None,
            data.site_xmat[self._site_tool0], data.site_xpos[self._site_tcp],
            data.site_xpos[self._site_tool0], model.opt.gravity,
        )  # fmt: skip
        # finger servos: set point velocity feed-forward kv / kp per step
        self._fin_ff = tuple(
            kv / (kp_f * self._h) for kv, kp_f in zip(self._fin_kv, self._fin_kp, strict=True)
        )
        self._one_step = False  # this tick may be one physics step in free space (_begin_tick)
        self._seeking = False  # the coming tick seeks contact (seek_contact)
        self._a_ref: tuple[Vector, Vector, Vector, list[Vector | None]] | None = (
            None  # (setpoint, reference per step as made) memo
        )

        self._q_t = np.zeros(6)
        self._qd_t = np.zeros(6)
        self._qdd_t = np.zeros(6)
        self._fin_set = [0.0, 0.0]
        self._fin_goal = 0.0
        self._fin_speed = 0.0
        self._force = HANDE_FORCE_MIN_N
        self._gripper_set = False
        self._gripper_args: tuple[float, float, float] | None = None  # the last target set
        self._quiet_ticks = 0
        self._asleep = False
        self._hold_input = True  # the inputs of the coming tick are a hold (no new command)
        self._generation = 0  # counts stepped ticks: cached readings belong to one generation
        self._cache: dict[str, tuple[int, object]] = {}
        self._base_is_world = False  # set by reset (_base_at_world_origin)
        self._jp = np.zeros((3, model.nv))  # flange_frame's Jacobian buffers
        self._jr = np.zeros((3, model.nv))
        self.reset([0.0] * 6)

    def collide_as(self, bit: int, affinity: int) -> None:
        """Contact bits of this arm's geoms (arm and tool): ``contype = bit``, ``conaffinity =
        affinity``. The world's geoms keep MuJoCo's default 1/1, so an arm with ``(2, 1)``
        touches the world and its objects but not itself; a cell gives each arm its own bit and
        the others' in its affinity, so arms touch each other (physics/cell.py).

        The arm's own links never collide with each other: neither URSim nor the controller
        models self-collision (URSim has no physics), and the primitive geoms of a folded big
        arm would overlap where the real castings do not. Geoms that collide with nothing
        (``contype = conaffinity = 0``) stay so."""
        m = self._m
        root = int(m.body_rootid[m.site_bodyid[self._site_tool0]])
        for g in range(m.ngeom):
            if int(m.body_rootid[m.geom_bodyid[g]]) != root:
                continue
            if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
                continue
            m.geom_contype[g] = bit
            m.geom_conaffinity[g] = affinity

    # ------------------------------------------------------------------ properties
    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model (read it; the plant changes finger force limits at run time)."""
        return self._m

    @property
    def data(self) -> mujoco.MjData:
        """The live simulation state. Only the plant may write it, between ticks."""
        return self._d

    @property
    def time_s(self) -> float:
        """Simulated time since the last reset."""
        return float(self._d.time)

    @property
    def asleep(self) -> bool:
        """True while the plant holds still without stepping (see the module docstring)."""
        return self._asleep

    def wake(self) -> None:
        """Step again from the next tick on (call after writing ``data`` directly)."""
        self._asleep = False
        self._quiet_ticks = 0
        self._hold_input = False
        self._generation += 1

    # ------------------------------------------------------------------ commands
    def reset(self, q: JointValues, *, gripper_width_m: float | None = None) -> None:
        """Arm at rest at ``q``, fingers at ``gripper_width_m`` (None: open), objects back home.

        Also clears MuJoCo's warning counters and the simulated time. An arm of a cell puts
        back its own joints and fingers and the world's free objects; the other arms and the
        world's time go on.

        Raises:
            ValueError: ``q`` is not six finite values within the joint ranges.
        """
        qv = as_joint_vector(q, "reset q")
        if np.any(qv < self._q_lo - 1e-9) or np.any(qv > self._q_hi + 1e-9):
            raise ValueError(f"reset q outside the joint ranges: {qv.tolist()}")
        m, d = self._m, self._d
        if self._world_step is None:
            mujoco.mj_resetData(m, d)
        else:
            for dofs in (self._av, *self._fv):
                d.qvel[dofs] = 0.0
            d.qacc_warmstart[self._av] = 0.0
            for _name, adr in self._free_bodies:  # the shared objects back where the scene put them
                d.qpos[adr : adr + 7] = m.qpos0[adr : adr + 7]
            for j in range(m.njnt):
                if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                    v = int(m.jnt_dofadr[j])
                    d.qvel[v : v + 6] = 0.0
            d.xfrc_applied[self._push_body] = 0.0
        d.qpos[self._aq] = qv
        width = HANDE_STROKE_M if gripper_width_m is None else float(gripper_width_m)
        closure = _clip((HANDE_STROKE_M - width) / 2.0, 0.0, _FINGER_CLOSURE_MAX)
        for i in range(2):
            d.qpos[self._fq[i]] = closure
            d.ctrl[self._fa[i]] = closure
        self._fin_set = [closure, closure]
        self._fin_goal = closure
        self._fin_speed = 0.0
        self._gripper_set = False
        self._q_t = qv
        self._qd_t = np.zeros(6)
        self._qdd_t = np.zeros(6)
        self._tau_cmd = None
        if getattr(self, "_push", None) is not None:
            self._push = None  # mj_resetData cleared xfrc_applied
        mujoco.mj_forward(m, d)
        self._base_is_world = self._base_at_world_origin()
        self.wake()

    def _base_at_world_origin(self) -> bool:
        """True when the site ``base`` is the world frame for good (welded to the world, at
        its origin, unrotated: the default scene); then the readings skip their transform
        into the base frame, which would multiply by an identity. Checked at every reset."""
        m, d, s = self._m, self._d, self._site_base
        return (
            int(m.body_weldid[m.site_bodyid[s]]) == 0
            and d.site_xpos[s].tolist() == [0.0, 0.0, 0.0]
            and d.site_xmat[s].tolist() == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        )

    def set_joint_target(self, q: JointValues, qd: JointValues, qdd: JointValues) -> None:
        """Setpoint the joints must reach at the end of the next tick.

        Raises:
            ValueError: a vector does not have six finite values.
        """
        q_t = as_joint_vector(q, "target q")
        qd_t = as_joint_vector(qd, "target qd")
        qdd_t = as_joint_vector(qdd, "target qdd")
        q_tol, qd_tol, qdd_tol = HOLD_TOLERANCE
        # in floats: this runs every tick of a motion, and a numpy reduction costs ~1 us
        if (
            max(map(abs, qd_t.tolist())) <= qd_tol
            and max(map(abs, qdd_t.tolist())) <= qdd_tol
            and max(abs(a - b) for a, b in zip(q_t.tolist(), self._q_t.tolist(), strict=True))
            <= q_tol
        ):
            return  # a hold: the setpoint held so far stays (see the module docstring)
        self._hold_input = False
        self._asleep = False
        self._q_t, self._qd_t, self._qdd_t = q_t, qd_t, qdd_t

    def seek_contact(self) -> None:
        """The coming tick seeks contact: it takes its ``n_substeps`` physics steps even in free
        space (module docstring)."""
        self._seeking = True

    def set_push(self, wrench: JointValues | None) -> None:
        """Apply ``(Fx, Fy, Fz, Tx, Ty, Tz)`` (base frame, N and Nm) at the site ``tcp``; None
        takes it away. It stays until replaced (see the module docstring)."""
        if wrench is None:
            if self._push is None:
                return
            self._push = None
            self._d.xfrc_applied[self._push_body] = 0.0
        else:
            w = as_joint_vector(wrench, "push wrench")
            r = self._d.site_xmat[self._site_base].reshape(3, 3)
            self._push = np.concatenate((r @ w[:3], r @ w[3:]))
        self.wake()

    @property
    def push(self) -> Vector | None:
        """The wrench :meth:`set_push` applies (world frame), or None."""
        return self._push

    def set_joint_torque(self, tau: JointValues, *, friction_comp: bool = True) -> None:
        """Drive the motors with ``tau`` (Nm, gravity compensation added) for the next tick only.

        ``friction_comp`` changes nothing: the emulated joints have no Coulomb friction to
        compensate, and their damping stays (module docstring).

        Raises:
            ValueError: not six finite values.
        """
        del friction_comp
        self._tau_cmd = as_joint_vector(tau, "joint torque")
        self._hold_input = False
        self._asleep = False

    def set_gripper_target(self, width_m: float, speed_m_s: float, force_n: float) -> None:
        """Fingers towards opening ``width_m`` (clamped to 0..50 mm) at ``speed_m_s``.

        ``force_n`` is the largest force each finger presses with.

        Raises:
            ValueError: an argument is not finite, or speed or force is negative.
        """
        args = (width_m, speed_m_s, force_n)
        if self._gripper_set and args == self._gripper_args:
            return  # the same target again: the controller repeats it every tick
        width, speed, force = float(width_m), float(speed_m_s), float(force_n)
        if not all(math.isfinite(v) for v in (width, speed, force)) or speed < 0 or force < 0:
            raise ValueError(f"bad gripper target {width_m!r}, {speed_m_s!r}, {force_n!r}")
        goal = _clip((HANDE_STROKE_M - width) / 2.0, 0.0, _FINGER_CLOSURE_MAX)
        same = self._gripper_set and (goal, speed / 2.0, force) == (
            self._fin_goal,
            self._fin_speed,
            self._force,
        )
        self._gripper_args = args
        if same:
            return  # another width beyond the stroke: the same target
        self._gripper_set = True
        self._fin_goal = goal
        self._fin_speed = speed / 2.0
        self._force = force
        for a in self._fa:
            self._m.actuator_forcerange[a] = (-force, force)
        self._hold_input = False
        self._asleep = False

    def step_tick(self) -> None:
        """Advance one controller period (``n_substeps`` physics steps).

        An arm of a cell steps the whole shared world (every arm in it, :func:`step_arms`).

        Raises:
            PhysicsError: MuJoCo raised a warning during the tick.
        """
        if self._world_step is not None:
            self._world_step()
        else:
            step_arms((self,))

    def _begin_tick(self) -> Callable[[int], None]:
        """This arm's part of a stepped tick: the control to apply before physics step k."""
        d, h = self._d, self._h
        self._generation += 1
        if self._push is not None:
            self._apply_push()
        tau_cmd = self._tau_cmd
        if tau_cmd is not None:
            self._tau_cmd = None
            self._q_t = np.array(d.qpos[self._aq])  # what the arm holds after the torque tick
            self._qd_t = np.zeros(6)
            self._qdd_t = np.zeros(6)
        self._tau_ticked = tau_cmd is not None
        m = self._m
        kp, kd = self._kp, self._kd
        fs = self._fin_set
        self._fin_before = (fs[0], fs[1])
        # reference and its feed-forward for the start of each physics step of this tick, made
        # when that step comes (a one-step tick needs only the first); a held setpoint keeps
        # them from the tick before
        q_t, qd_t, qdd_t = self._q_t, self._qd_t, self._qdd_t
        memo = self._a_ref
        if memo is None or memo[0] is not q_t or memo[1] is not qd_t or memo[2] is not qdd_t:
            memo = self._a_ref = (q_t, qd_t, qdd_t, [None] * self.n_substeps)
        a_ref = memo[3]
        reference = self._reference
        qpos, qvel, _force, ctrl = self._state_views
        acc, macc = self._acc, self._macc
        q_arm, v_arm, ctrl_arm, acc_arm, macc_arm, bias_arm, passive_arm = self._arm_views
        # finger set points: rate-limited towards the goal, never far ahead of the finger
        fq, fa = self._fq, self._fa
        goal, step = self._fin_goal, self._fin_speed * h
        lead = 1.2 * self._force / min(self._fin_kp) + 0.001
        ff = self._fin_ff
        # set points at their goal and fingers near them: the update below would change nothing
        # during this tick (a finger cannot move lead/2 in one tick while its servo holds it)
        fingers_idle = (
            fs[0] == goal
            and fs[1] == goal
            and abs(qpos.item(fq[0]) - goal) < 0.5 * lead
            and abs(qpos.item(fq[1]) - goal) < 0.5 * lead
        )
        # one physics step allowed for this arm (step_arms decides with the contacts): the
        # computed-torque loop, no push, no task seeking contact, fingers still at their set
        # points (module docstring)
        one_step = fingers_idle and tau_cmd is None and self._push is None and not self._seeking
        if one_step:
            fv = self._fv
            one_step = (
                abs(qvel.item(fv[0])) < FREE_STEP_FINGER_SPEED
                and abs(qvel.item(fv[1])) < FREE_STEP_FINGER_SPEED
            )
        self._one_step = one_step
        mul_m = mujoco.mj_mulM
        tau_lo, tau_hi = self._tau_lo, self._tau_hi

        def control(k: int) -> None:
            if tau_cmd is None:
                ref = a_ref[k]
                if ref is None:
                    ref = a_ref[k] = reference(q_t, qd_t, qdd_t, k)
                np.multiply(q_arm, -kp, out=acc_arm)  # a = a_ref - kp q - kd qd
                np.subtract(acc_arm, kd * v_arm, out=acc_arm)
                np.add(acc_arm, ref, out=acc_arm)
                mul_m(m, d, macc, acc)
                np.add(macc_arm, bias_arm, out=ctrl_arm)  # tau = M a + bias - passive
                np.subtract(ctrl_arm, passive_arm, out=ctrl_arm)
            else:  # torque drive: the command plus gravity (and Coriolis) compensation
                np.add(tau_cmd, bias_arm, out=ctrl_arm)
                np.clip(ctrl_arm, tau_lo, tau_hi, out=ctrl_arm)
            if not fingers_idle:
                for i in (0, 1):
                    q_f = qpos.item(fq[i])
                    old = fs[i]
                    new = old + min(max(goal - old, -step), step)
                    new = min(max(new, q_f - lead), q_f + lead)
                    fs[i] = new
                    ctrl[fa[i]] = new + ff[i] * (new - old)  # set point + kv/kp * its velocity

        return control

    def _reference(self, q_t: Vector, qd_t: Vector, qdd_t: Vector, k: int) -> Vector:
        """``qdd_r + kp q_r + kd qd_r`` at the start of physics step ``k`` (module docstring:
        ``a = a_ref - kp q - kd qd``), in floats: the same operations in the same order as
        numpy's, so the same bits, at a fraction of the calls."""
        kp, kd, dt = self._kp, self._kd, self._substep_dt[k]
        return np.array(
            [
                qdd + kp * (q + dt * (qd + 0.5 * dt * qdd)) + kd * (qd + dt * qdd)
                for q, qd, qdd in zip(q_t.tolist(), qd_t.tolist(), qdd_t.tolist(), strict=True)
            ]
        )

    def _end_tick(self) -> None:
        self._seeking = False
        # the setpoint was for this tick only: hold it until a new one arrives
        if self._qd_t is not _ZERO6 or self._qdd_t is not _ZERO6:
            self._qd_t = _ZERO6
            self._qdd_t = _ZERO6
        if self._tau_ticked:
            self._q_t = np.array(self._d.qpos[self._aq])
        # at rest? (module docstring): a hold, finger set points still, every DOF slow
        fs = self._fin_set
        if (
            self._hold_input
            and self._push is None
            and (fs[0], fs[1]) == self._fin_before
            and max(map(abs, self._state_views[1].tolist())) < SLEEP_SPEED
        ):
            self._quiet_ticks += 1
            self._asleep = self._quiet_ticks >= SLEEP_AFTER_TICKS
        else:
            self._quiet_ticks = 0
        self._hold_input = True

    def _apply_push(self) -> None:
        d, b = self._d, self._push_body
        push = self._push
        assert push is not None
        lever = d.site_xpos[self._site_tcp] - d.xipos[b]
        d.xfrc_applied[b, :3] = push[:3]
        d.xfrc_applied[b, 3:] = push[3:] + np.cross(lever, push[:3])

    # ------------------------------------------------------------------ internals
    def _check_warnings(self) -> None:
        counts = self._warnings  # any() of its list: 0.4 us, against 4.5 us for numpy's
        if any(counts.tolist()):
            hit = [f"{_WARNING_NAMES[i]} (x{int(c)})" for i, c in enumerate(counts) if c]
            raise PhysicsError(f"MuJoCo warning at t={self._d.time:.4f} s: {', '.join(hit)}")


def step_arms(arms: Sequence[MujocoPlant]) -> None:
    """One controller period of a world and every arm in it (one arm, or a cell's arms).

    Asleep (every arm at rest, see the module docstring) only the time advances. Otherwise each
    arm computes its references once (``_begin_tick``) and applies its control before each
    physics step, so all the arms of a cell act on the same instants of one simulation.
    """
    first = arms[0]
    m, d, h, n = first._m, first._d, first._h, first.n_substeps
    if all(a._asleep for a in arms):
        d.time += n * h
        return
    controls = [a._begin_tick() for a in arms]
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    k0 = 0
    if n > 1 and FREE_SPACE_STEP and all(a._one_step for a in arms):
        step1(m, d)  # the contacts of the tick's starting state (collision runs in step 1)
        for control in controls:
            control(0)
        if d.ncon == 0:  # free space: the whole tick in one step (module docstring)
            opt = m.opt
            opt.timestep = n * h
            try:
                step2(m, d)
            finally:
                opt.timestep = h
            k0 = n
        else:
            step2(m, d)
            k0 = 1
    if len(controls) == 1:
        control = controls[0]
        for k in range(k0, n):
            step1(m, d)
            control(k)
            step2(m, d)
    else:
        for k in range(k0, n):
            step1(m, d)
            for control in controls:
                control(k)
            step2(m, d)
    first._check_warnings()
    for a in arms:
        a._end_tick()


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x
