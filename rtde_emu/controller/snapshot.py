"""Building the controller's per-tick snapshot, and computing its lazy fields on demand.

Theory of operation
-------------------
Every tick publishes one :class:`~rtde_emu.state.RobotState`. Most of its ~70 fields are
values the controller already holds (modes, registers, joints), copied by reference. A few
cost real work: the TCP pose and speed (forward kinematics and the Jacobian, actual and
target), the elbow, and the currents derived from the torques. Most ticks nobody reads them
(no client, or a recipe without them), so :func:`build_snapshot` leaves those fields empty and
hands the snapshot a :class:`SnapshotDerivation`; the first read computes them (state.py,
``LAZY_FIELDS``) from what the snapshot itself stores: its joints, joint speeds and TCP
offset, its torques and the previous tick's joints (:class:`Raw`). The values are those the
controller computed eagerly before, to the last bit or within 1e-15.

The derivation memoises its kinematics by input, so ten clients that read the same snapshot
pay once, and a robot at rest (the plant asleep: bit-identical joints tick after tick) pays
nothing after the first tick. The cache is bounded; any thread may use it (a race only
computes a value twice).
"""

from __future__ import annotations

import math

from rtde_emu.controller.force import ForceControl
from rtde_emu.controller.parts import RobotCore
from rtde_emu.controller.script_api import ScriptApi
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.robots import RobotModel
from rtde_emu.state import (
    TICK_S,
    ZERO3,
    ZERO6,
    JointMode,
    RobotMode,
    RobotState,
    RobotStatusBit,
    Vec6,
)

# Rough joint torque constants (Nm per A at the joint output) used to report currents from
# MuJoCo torques. UR publishes no figures; these give currents of the size a UR3e reports.
# Other arms scale them by their joint torque limit over the UR3e's (a bigger joint has a
# bigger gear and motor: the same current fraction at the same torque fraction).
TORQUE_PER_AMP = (11.0, 11.0, 11.0, 4.5, 4.5, 4.5)
_UR3E_TORQUE_MAX = (54.0, 54.0, 28.0, 9.0, 9.0, 9.0)


def torque_per_amp(torque_max: tuple[float, ...]) -> tuple[float, ...]:
    """The arm's torque constants (see :data:`TORQUE_PER_AMP`)."""
    return tuple(
        k * t / ref for k, t, ref in zip(TORQUE_PER_AMP, torque_max, _UR3E_TORQUE_MAX, strict=True)
    )


_CACHE_LIMIT = 64

_base_wrench_memo: tuple[object, Vec6] = (None, ZERO6)


def target_base_wrench(force_mode_params: tuple[object, ...] | None) -> Vec6:
    """RTDE ``target_base_wrench``: force_mode's target wrench expressed in the base frame.

    ``force_mode_params`` is what ``force_mode(frame, selection, wrench, type, limits)`` stored
    (None outside force mode: zero). Only the compliant axes carry a target (force_mode ignores
    the wrench of the others); force and torque are rotated from the task frame to the base.
    Types 1 and 3 re-orient the task frame as the TCP moves; this uses the frame as given (type
    2). Computed once per force_mode call: the parameters are a new tuple each call, and the
    last one's result is kept, so a tick pays an identity test.
    """
    global _base_wrench_memo
    if force_mode_params is None:
        return ZERO6
    memo = _base_wrench_memo
    if memo[0] is force_mode_params:
        return memo[1]
    frame, selection, wrench = force_mode_params[0], force_mode_params[1], force_mode_params[2]
    w = [float(v) if sel else 0.0 for v, sel in zip(wrench, selection, strict=False)]  # type: ignore[call-overload]
    rot = kin.rotvec_to_matrix(frame[3:6])  # type: ignore[index]
    f = rot @ w[:3]
    t = rot @ w[3:6]
    value: Vec6 = (float(f[0]), float(f[1]), float(f[2]), float(t[0]), float(t[1]), float(t[2]))
    _base_wrench_memo = (force_mode_params, value)
    return value


class Raw:
    """What a snapshot's lazy fields are computed from, beyond its own public fields.

    ``qpos`` is the whole simulation state at the tick (float64 bytes; None for a plant
    without a MuJoCo scene): the camera renders it without asking the tick thread.
    """

    __slots__ = ("torques", "prev_q", "prev_qd", "prev_tcp", "qpos")

    def __init__(
        self,
        torques: tuple[float, ...],
        prev_q: tuple[float, ...] | None,
        prev_qd: tuple[float, ...] | None,
        prev_tcp: tuple[float, ...] | None,
        qpos: bytes | None = None,
    ) -> None:
        self.torques = torques
        self.prev_q = prev_q
        self.prev_qd = prev_qd
        self.prev_tcp = prev_tcp
        self.qpos = qpos


class SnapshotDerivation:
    """Computes the lazy fields of the controller's snapshots (see the module docstring)."""

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        self._per_amp = torque_per_amp(model.torque_max)
        self._readouts: dict[tuple[object, ...], tuple[Vec6, Vec6, tuple[float, float, float]]]
        self._readouts = {}
        self._tcp_parts: dict[tuple[float, ...], tuple[tuple[float, ...], tuple[float, ...]]]
        self._tcp_parts = {}

    def readout(
        self, q: tuple[float, ...], qd: tuple[float, ...], tcp: tuple[float, ...]
    ) -> tuple[Vec6, Vec6, tuple[float, float, float]]:
        """(TCP pose, TCP speed, elbow position) of one joint state, memoised by input."""
        key = (q, qd, tcp)
        hit = self._readouts.get(key)
        if hit is not None:
            return hit
        parts = self._tcp_parts.get(tcp)
        if parts is None:
            if len(self._tcp_parts) > _CACHE_LIMIT:
                self._tcp_parts.clear()
            parts = self._tcp_parts[tcp] = kin.tcp_parts(tcp)
        hit = kin.tcp_readout(self.model, q, qd, parts)
        if len(self._readouts) > _CACHE_LIMIT:
            self._readouts.clear()
        self._readouts[key] = hit
        return hit

    def derive(self, state: RobotState, name: str) -> object:
        if name in ("actual_TCP_pose", "actual_TCP_speed", "elbow_position"):
            pose, speed, elbow = self.readout(state.actual_q, state.actual_qd, state.tcp_offset)
            return {"actual_TCP_pose": pose, "actual_TCP_speed": speed, "elbow_position": elbow}[
                name
            ]
        if name in ("target_TCP_pose", "target_TCP_speed"):
            pose, speed, _ = self.readout(state.target_q, state.target_qd, state.tcp_offset)
            return pose if name == "target_TCP_pose" else speed
        raw: Raw = state.raw
        if name == "elbow_velocity":
            if raw.prev_q is None or raw.prev_qd is None or raw.prev_tcp is None:
                return ZERO3
            e1 = state.elbow_position
            e0 = self.readout(raw.prev_q, raw.prev_qd, raw.prev_tcp)[2]
            return (
                (e1[0] - e0[0]) / TICK_S,
                (e1[1] - e0[1]) / TICK_S,
                (e1[2] - e0[2]) / TICK_S,
            )
        if name == "target_moment":
            return raw.torques
        current = tuple(t / k for t, k in zip(raw.torques, self._per_amp, strict=True))
        if name in ("target_current", "actual_current", "joint_control_output"):
            return current
        if name == "actual_robot_current":
            if not state.robot_status_bits & RobotStatusBit.POWER_ON:
                return 0.0
            return 0.6 + 0.05 * sum(abs(c) for c in current)
        raise AttributeError(name)


_POWERED_JOINT_VOLTAGE = (47.8,) * 6
_UNPOWERED_JOINT_VOLTAGE = (0.0,) * 6
_CURRENT_WINDOW = (0.4, 0.4, 0.4, 0.2, 0.2, 0.2)
_POWER_ON = int(RobotStatusBit.POWER_ON)
_PROGRAM_RUNNING = int(RobotStatusBit.PROGRAM_RUNNING)
_JOINTS_RUNNING = (int(JointMode.RUNNING),) * 6
_JOINTS_IDLE = (int(JointMode.IDLE),) * 6
_JOINTS_POWER_OFF = (int(JointMode.POWER_OFF),) * 6


def build_snapshot(
    c: RobotCore,
    api: ScriptApi,
    force: ForceControl,
    derivation: SnapshotDerivation,
    prev: RobotState | None,
) -> RobotState:
    """The snapshot of controller ``c`` after its current tick (costly fields left lazy);
    ``prev`` is the one before (None at boot)."""
    plant = c.plant
    arm = c.arm
    q, qd, torques = plant.joint_state()
    wrench = force.wrench()  # the flange sensor (controller/force.py)
    wx, wy, wz = wrench[0], wrench[1], wrench[2]
    # after a reset (arm.jumped) the previous tick is no neighbour: no elbow speed across it
    if arm.jumped:
        prev = None
    qpos_bytes = getattr(plant, "qpos_bytes", None)
    raw = Raw(
        torques,
        None if prev is None else prev.actual_q,
        None if prev is None else prev.actual_qd,
        None if prev is None else prev.tcp_offset,
        None if qpos_bytes is None else qpos_bytes(),
    )
    modes = c.modes
    powered = modes.powered
    status = _POWER_ON if powered else 0
    slot = c.slot
    interp = slot.interp
    if interp is not None:
        status |= _PROGRAM_RUNNING
    if modes.robot_mode is RobotMode.RUNNING:
        joint_modes = _JOINTS_RUNNING
    elif powered:
        joint_modes = _JOINTS_IDLE
    else:
        joint_modes = _JOINTS_POWER_OFF
    regs = c.registers
    slider = regs.speed_slider if regs.speed_slider is not None else 1.0
    line = interp.current_line if interp is not None else 0
    step = c.step_count
    return RobotState(
        step=step,
        timestamp=step / 500.0,
        target_q=tuple(arm.target_q.tolist()),
        target_qd=tuple(arm.target_qd.tolist()),
        target_qdd=tuple(arm.target_qdd.tolist()),
        actual_q=q,
        actual_qd=qd,
        actual_current_window=_CURRENT_WINDOW,
        joint_mode=joint_modes,
        actual_TCP_force=wrench,
        tcp_force_scalar=math.sqrt(wx * wx + wy * wy + wz * wz),
        tcp_offset=arm.tcp,
        robot_mode=modes.robot_mode,
        safety_mode=modes.safety_mode,
        safety_status=modes.safety_mode,
        runtime_state=slot.runtime,
        robot_status_bits=status,
        safety_status_bits=modes.safety_status_bits,
        remote_control=c.remote_control,
        speed_scaling=1.0 if modes.can_move else 0.0,
        target_speed_fraction=slider,
        program_name=slot.name,
        script_control_line=line,
        actual_robot_voltage=48.0 if powered else 0.0,
        actual_joint_voltage=_POWERED_JOINT_VOLTAGE if powered else _UNPOWERED_JOINT_VOLTAGE,
        actual_digital_input_bits=regs.digital_in,
        actual_digital_output_bits=regs.digital_out,
        analog_io_types=regs.analog_io_types,
        standard_analog_output0=regs.analog_out[0],
        standard_analog_output1=regs.analog_out[1],
        input_bit_registers=regs.input_bits,
        input_int_registers=tuple(regs.input_int),
        input_double_registers=tuple(regs.input_double),
        output_bit_registers=regs.output_bits,
        output_int_registers=tuple(regs.output_int),
        output_double_registers=tuple(regs.output_double),
        payload=arm.payload,
        payload_cog=arm.payload_cog,
        payload_inertia=api.payload_inertia,
        tool_output_voltage=c.tool_voltage,
        gripper=c.gripper.snapshot(),
        target_base_wrench=target_base_wrench(
            api.force_mode_params if interp is not None else None
        ),
        **api.devices.snapshot_fields(),
        _derive=derivation,
        _raw=raw,
    )
