"""Controller snapshot -> primary messages: what the server sends on 30001/30002.

:func:`state_packages` / :func:`encode_state` build the ROBOT_STATE sub-packages of a
:class:`~rtde_emu.state.RobotState` in the layout of a software version
(:func:`rtde_emu.versions.primary_layout`); :func:`encode_version` is the first message of a
connection; :func:`from_robot_message` turns a controller message into its primary message,
its texts cut to fit :data:`~rtde_emu.protocol.primary.wire.MAX_MESSAGE`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from rtde_emu.protocol.primary.messages import (
    ErrorCodeMessage,
    KeyMessage,
    PopupMessage,
    PrimaryMessage,
    RobotStateMessage,
    RuntimeExceptionMessage,
    SafetyModeMessage,
    SubPackage,
    TextMessage,
    VersionMessage,
    encode,
    encode_text,
)
from rtde_emu.protocol.primary.wire import MAX_MESSAGE, MAX_TITLE, PACKAGE_SIZES, PackageType
from rtde_emu.state import (
    SOFTWARE_VERSION,
    MessageKind,
    RobotMessage,
    RobotState,
    RuntimeState,
    SafetyMode,
)
from rtde_emu.versions import PrimaryLayout, primary_layout

__all__ = [
    "RobotInfo",
    "encode_state",
    "encode_version",
    "from_robot_message",
    "state_packages",
]

_STATIC = (PackageType.KINEMATICS_INFO, PackageType.CONFIGURATION_DATA)
"""Sent in the first state message of a connection only."""


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotInfo:
    """What KINEMATICS_INFO and CONFIGURATION_DATA report: the arm's static description.

    The server fills it from the controller's robot model (this layer cannot import physics).
    DH convention: standard DH per joint, theta offsets in ``dh_theta``.
    """

    dh_a: tuple[float, ...]
    dh_d: tuple[float, ...]
    dh_alpha: tuple[float, ...]
    dh_theta: tuple[float, ...] = (0.0,) * 6
    q_min: tuple[float, ...] = (-2 * math.pi - 0.0523,) * 6
    q_max: tuple[float, ...] = (2 * math.pi + 0.0523,) * 6
    qd_max: tuple[float, ...] = (3.1416,) * 6
    qdd_max: tuple[float, ...] = (40.0,) * 6
    v_joint_default: float = 1.0472
    a_joint_default: float = 1.3963
    v_tool_default: float = 0.25
    a_tool_default: float = 1.2
    eq_radius: float = 0.25
    masterboard_version: int = 6
    controller_box_type: int = 4
    robot_type: int = 3
    robot_sub_type: int = 3


_EMERGENCY = (SafetyMode.SYSTEM_EMERGENCY_STOP, SafetyMode.ROBOT_EMERGENCY_STOP)
_PAUSED = (RuntimeState.PAUSED, RuntimeState.PAUSING)


def _timestamp_us(seconds: float) -> int:
    """Controller uptime in µs, on whole milliseconds (as the real controller reports it)."""
    return max(0, round(seconds * 1000.0)) * 1000


_DEFAULT_LAYOUT = primary_layout(SOFTWARE_VERSION)


def state_packages(
    s: RobotState,
    robot: RobotInfo,
    *,
    static: bool = True,
    urx_compat: bool = False,
    layout: PrimaryLayout | None = None,
) -> tuple[SubPackage, ...]:
    """The ROBOT_STATE sub-packages for one snapshot, in URSim's order.

    Args:
        s: the controller snapshot (the same one RTDE sends).
        robot: the arm's static description.
        static: include KINEMATICS_INFO and CONFIGURATION_DATA (first message of a connection).
        urx_compat: send the 46-byte RobotModeData python-urx 0.11 understands.
        layout: the software version's layout (``versions.primary_layout``); default 5.x.
    """
    if layout is None:
        layout = (
            primary_layout(SOFTWARE_VERSION, urx_compat=True) if urx_compat else _DEFAULT_LAYOUT
        )
    paused = s.runtime_state in _PAUSED
    running = s.is_program_running and not paused
    mode = (
        _timestamp_us(s.timestamp),
        True,
        True,
        s.is_power_on,
        s.safety_mode in _EMERGENCY,
        s.safety_mode == SafetyMode.PROTECTIVE_STOP,
        running,
        paused,
        int(s.robot_mode) & 0xFF,
        s.control_mode,
        s.target_speed_fraction,
        s.speed_scaling,
        1.0,
    )
    joints: list[float | int | bool] = []
    for i in range(6):
        joints += [
            s.actual_q[i],
            s.target_q[i],
            s.actual_qd[i],
            s.actual_current[i],
            s.actual_joint_voltage[i],
            s.joint_temperatures[i],
            0.0,
            s.joint_mode[i],
        ]
    aio = s.analog_io_types
    tai = s.tool_analog_input_types
    built: dict[int, tuple[float | int | bool, ...]] = {
        PackageType.ROBOT_MODE_DATA: _ROBOT_MODE_VALUES[layout.robot_mode_size](mode),
        PackageType.JOINT_DATA: tuple(joints),
        PackageType.TOOL_DATA: (
            tai & 1,
            (tai >> 1) & 1,
            s.tool_analog_input0,
            s.tool_analog_input1,
            s.actual_robot_voltage,
            s.tool_output_voltage,
            s.tool_output_current,
            s.tool_temperature,
            s.tool_mode,
        ),
        PackageType.MASTERBOARD_DATA: (
            s.actual_digital_input_bits & 0xFFFFFFFF,
            s.actual_digital_output_bits & 0xFFFFFFFF,
            aio & 1,
            (aio >> 1) & 1,
            s.standard_analog_input0,
            s.standard_analog_input1,
            (aio >> 2) & 1,
            (aio >> 3) & 1,
            s.standard_analog_output0,
            s.standard_analog_output1,
            24.0 if s.is_power_on else 22.0,
            s.actual_robot_voltage,
            s.actual_robot_current,
            s.io_current,
            int(s.safety_mode),
            int(s.safety_mode == SafetyMode.REDUCED),
            0,
            0,
            0,
            0,
            0,
        ),
        PackageType.CARTESIAN_INFO: (*s.actual_TCP_pose, *s.tcp_offset),
        PackageType.KINEMATICS_INFO: (
            *(0xFFFFFFFF,) * 6,
            *robot.dh_theta,
            *robot.dh_a,
            *robot.dh_d,
            *robot.dh_alpha,
            0,
        ),
        PackageType.CONFIGURATION_DATA: (
            *(v for i in range(6) for v in (robot.q_min[i], robot.q_max[i])),
            *(v for i in range(6) for v in (robot.qd_max[i], robot.qdd_max[i])),
            robot.v_joint_default,
            robot.a_joint_default,
            robot.v_tool_default,
            robot.a_tool_default,
            robot.eq_radius,
            *robot.dh_a,
            *robot.dh_d,
            *robot.dh_alpha,
            *robot.dh_theta,
            robot.masterboard_version,
            robot.controller_box_type,
            robot.robot_type,
            robot.robot_sub_type,
        ),
        PackageType.FORCE_MODE_DATA: (*s.actual_TCP_force, 0.0),
        PackageType.ADDITIONAL_INFO: (0, True, False, 1)[: layout.additional_info_size - 5],
        PackageType.CALIBRATION_DATA: (0.0,) * 6,
        PackageType.SAFETY_DATA: (0, 1, 1, 0.0, 0.0, 0.0, 0.0),
        PackageType.TOOL_COMM_INFO: (False, 115200, 0, 1, 1.5, 3.5),
        PackageType.TOOL_MODE_INFO: (
            s.tool_output_mode,
            s.tool_digital_output0_mode,
            s.tool_digital_output1_mode,
        ),
        PackageType.SINGULARITY_INFO: (0, 0),
    }
    variants: dict[int, int] = {
        PackageType.ROBOT_MODE_DATA: layout.robot_mode_size,
        PackageType.ADDITIONAL_INFO: layout.additional_info_size,
    }
    return tuple(
        SubPackage(
            type=t,
            values=built[t],
            variant=v if (v := variants.get(t, 0)) != PACKAGE_SIZES[t] else 0,
        )
        for t in layout.order
        if static or t not in _STATIC
    )


_ROBOT_MODE_VALUES: dict[
    int, Callable[[tuple[float | int | bool, ...]], tuple[float | int | bool, ...]]
] = {
    47: lambda mode: (*mode, 0),
    46: lambda mode: mode,
    38: lambda mode: mode[:-1],
}


def encode_state(
    s: RobotState,
    robot: RobotInfo,
    *,
    static: bool = True,
    urx_compat: bool = False,
    layout: PrimaryLayout | None = None,
) -> bytes:
    """One ROBOT_STATE message for a snapshot (see :func:`state_packages`)."""
    packages = state_packages(s, robot, static=static, urx_compat=urx_compat, layout=layout)
    return encode(RobotStateMessage(packages=packages))


def encode_version(
    timestamp_s: float = 0.0,
    version: tuple[int, int, int, int] = SOFTWARE_VERSION,
    build_date: str = "01-09-2025, 12:00:00",
) -> bytes:
    """The version message every 30001/30002 connection gets first (55 bytes with this date)."""
    major, minor, bugfix, build = version
    return encode(
        VersionMessage(
            timestamp=_timestamp_us(timestamp_s),
            major=major,
            minor=minor,
            bugfix=bugfix,
            build=build,
            build_date=build_date,
        )
    )


def _fit(text: str, budget: int) -> str:
    """Cut ``text`` so that its wire form has at most ``budget`` bytes."""
    raw = encode_text(text)
    if len(raw) <= budget:
        return text
    return raw[: max(budget, 0)].decode("utf-8", "ignore")


def from_robot_message(m: RobotMessage) -> PrimaryMessage:
    """The primary message for one controller message, its texts cut to fit :data:`MAX_MESSAGE`."""
    ts = _timestamp_us(m.timestamp)
    budget = MAX_MESSAGE - 100
    if m.kind is MessageKind.TEXT:
        return TextMessage(timestamp=ts, text=_fit(m.text, budget))
    if m.kind is MessageKind.RUNTIME_EXCEPTION:
        return RuntimeExceptionMessage(
            timestamp=ts, line=m.line, column=m.column, text=_fit(m.text, budget)
        )
    if m.kind is MessageKind.KEY:
        return KeyMessage(
            timestamp=ts,
            code=m.code,
            argument=m.argument,
            title=_fit(m.title, MAX_TITLE),
            text=_fit(m.text, budget - MAX_TITLE),
        )
    if m.kind is MessageKind.SAFETY:
        return SafetyModeMessage(
            timestamp=ts, code=0, argument=m.argument, safety_mode=m.code or SafetyMode.NORMAL
        )
    if m.kind is MessageKind.POPUP:
        return PopupMessage(
            timestamp=ts,
            warning=m.level == 2,
            error=m.level >= 3,
            title=_fit(m.title, MAX_TITLE),
            text=_fit(m.text, budget - MAX_TITLE),
        )
    return ErrorCodeMessage(
        timestamp=ts,
        code=m.code,
        argument=m.argument,
        report_level=m.level,
        text=_fit(m.text, budget),
    )
