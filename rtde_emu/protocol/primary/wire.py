"""Primary/secondary wire tables: type numbers, fixed headers and ROBOT_STATE layouts.

The enums name UR's messageType, packageType, robotMessageType, source and report level
numbers. :data:`LAYOUTS` holds every 5.x ROBOT_STATE sub-package as data (UR's field names
and one precompiled ``struct.Struct`` each); :data:`VARIANTS` the shorter layouts older
software sends, keyed by (type, packageSize). The ``*_HEAD`` structs are the fixed leading
fields of the robot-message payloads the encoder and the parser share.
"""

from __future__ import annotations

import enum
import struct
from collections.abc import Iterable
from dataclasses import dataclass

__all__ = [
    "ADDITIONAL_INFO_3X",
    "ERROR_CODE_HEAD",
    "EUROMAP_FLAG",
    "EUROMAP_FLAG_OFFSET",
    "HEADER",
    "KEY_HEAD",
    "LAYOUTS",
    "MASTERBOARD_EUROMAP",
    "MAX_MESSAGE",
    "MAX_TITLE",
    "PACKAGE_SIZES",
    "POPUP_HEAD",
    "ROBOT_MESSAGE_HEADER",
    "ROBOT_MODE_30",
    "ROBOT_MODE_COMPAT",
    "RUNTIME_EXCEPTION_HEAD",
    "SAFETY_MODE_HEAD",
    "VARIANTS",
    "VERSION_NAME_SIZE",
    "VERSION_NUMBERS",
    "MessageSource",
    "MessageType",
    "PackageLayout",
    "PackageType",
    "ReportLevel",
    "RobotMessageType",
]

MAX_MESSAGE = 2000
"""Every message the emulator sends is shorter than this (python-urx's limit)."""
MAX_TITLE = 255
"""Longest title in bytes of a key or popup message (its titleSize is a uint8)."""

HEADER = struct.Struct(">iB")
"""messageSize, messageType (and, for sub-packages, packageSize, packageType)."""
ROBOT_MESSAGE_HEADER = struct.Struct(">Qbb")
"""timestamp, source, robotMessageType: the start of every ROBOT_MESSAGE body."""

VERSION_NAME_SIZE = struct.Struct(">b")
"""VERSION: projectNameSize (the project name follows)."""
VERSION_NUMBERS = struct.Struct(">BBii")
"""VERSION, after the project name: major, minor, bugfix, build (the build date follows)."""
RUNTIME_EXCEPTION_HEAD = struct.Struct(">ii")
"""RUNTIME_EXCEPTION: line, column (the text follows)."""
KEY_HEAD = struct.Struct(">iiB")
"""KEY: code, argument, titleSize (the title, then the text follow)."""
SAFETY_MODE_HEAD = struct.Struct(">iiBII")
"""SAFETY_MODE: code, argument, safetyModeType, reportDataType, reportData (nothing follows)."""
POPUP_HEAD = struct.Struct(">II???B")
"""POPUP: requestId, requestedType, warning, error, blocking, titleSize (title, then text)."""
ERROR_CODE_HEAD = struct.Struct(">iiiII")
"""ROBOT_COMM: code, argument, reportLevel, dataType, data (the text follows)."""


class MessageType(enum.IntEnum):
    """Top-level messageType."""

    DISCONNECT = -1
    MODBUS_INFO_MESSAGE = 5
    ROBOT_STATE = 16
    ROBOT_MESSAGE = 20
    HMC_MESSAGE = 22
    SAFETY_SETUP_BROADCAST_MESSAGE = 23
    SAFETY_COMPLIANCE_TOLERANCES_MESSAGE = 24
    PROGRAM_STATE_MESSAGE = 25


class PackageType(enum.IntEnum):
    """ROBOT_STATE sub-package packageType."""

    ROBOT_MODE_DATA = 0
    JOINT_DATA = 1
    TOOL_DATA = 2
    MASTERBOARD_DATA = 3
    CARTESIAN_INFO = 4
    KINEMATICS_INFO = 5
    CONFIGURATION_DATA = 6
    FORCE_MODE_DATA = 7
    ADDITIONAL_INFO = 8
    CALIBRATION_DATA = 9
    SAFETY_DATA = 10
    TOOL_COMM_INFO = 11
    TOOL_MODE_INFO = 12
    SINGULARITY_INFO = 13


class RobotMessageType(enum.IntEnum):
    """ROBOT_MESSAGE robotMessageType."""

    TEXT = 0
    PROGRAM_LABEL = 1
    POPUP = 2
    VERSION = 3
    SAFETY_MODE = 5
    ROBOT_COMM = 6  # a.k.a. ERROR_CODE
    KEY = 7
    REQUEST_VALUE = 9
    RUNTIME_EXCEPTION = 10


class MessageSource(enum.IntEnum):
    """ROBOT_MESSAGE source (int8); the values seen in captures."""

    ROBOTINTERFACE = -2
    RTMACHINE = -3
    SIMULATED_ROBOT = -4
    GUI = -5
    CONTROLLER = 7
    RTDE = 8


class ReportLevel(enum.IntEnum):
    DEBUG = 0
    INFO = 1
    WARNING = 2
    VIOLATION = 3
    FAULT = 4
    CRITICAL_FAULT = 5


# ---------------------------------------------------------------------- sub-package table


@dataclass(frozen=True, slots=True)
class PackageLayout:
    """One ROBOT_STATE sub-package: UR's field names and the payload's struct."""

    type: int
    fields: tuple[str, ...]
    struct: struct.Struct

    @property
    def size(self) -> int:
        """packageSize on the wire (the 5-byte header included)."""
        return HEADER.size + self.struct.size


def _layout(ptype: int, spec: Iterable[tuple[str, str]]) -> PackageLayout:
    items = list(spec)
    fmt = ">" + "".join(f for _, f in items)
    return PackageLayout(ptype, tuple(n for n, _ in items), struct.Struct(fmt))


def _six(names: Iterable[str], fmt: str) -> list[tuple[str, str]]:
    return [(f"{n}[{i}]", fmt) for n in names for i in range(6)]


_ROBOT_MODE = [
    ("timestamp", "Q"),
    ("isRealRobotConnected", "?"),
    ("isRealRobotEnabled", "?"),
    ("isRobotPowerOn", "?"),
    ("isEmergencyStopped", "?"),
    ("isProtectiveStopped", "?"),
    ("isProgramRunning", "?"),
    ("isProgramPaused", "?"),
    ("robotMode", "B"),
    ("controlMode", "B"),
    ("targetSpeedFraction", "d"),
    ("speedScaling", "d"),
    ("targetSpeedFractionLimit", "d"),
]
_JOINT = [
    ("q_actual", "d"),
    ("q_target", "d"),
    ("qd_actual", "d"),
    ("I_actual", "f"),
    ("V_actual", "f"),
    ("T_motor", "f"),
    ("T_micro", "f"),
    ("jointMode", "B"),
]
_MASTERBOARD_HEAD = [
    ("digitalInputBits", "I"),
    ("digitalOutputBits", "I"),
    ("analogInputRange0", "B"),
    ("analogInputRange1", "B"),
    ("analogInput0", "d"),
    ("analogInput1", "d"),
    ("analogOutputDomain0", "b"),
    ("analogOutputDomain1", "b"),
    ("analogOutput0", "d"),
    ("analogOutput1", "d"),
    ("masterBoardTemperature", "f"),
    ("robotVoltage48V", "f"),
    ("robotCurrent", "f"),
    ("masterIOCurrent", "f"),
    ("safetyMode", "B"),
    ("InReducedMode", "B"),
    ("euromap67InterfaceInstalled", "b"),
]
_EUROMAP = [
    ("euromapInputBits", "I"),
    ("euromapOutputBits", "I"),
    ("euromapVoltage24V", "f"),
    ("euromapCurrent", "f"),
]
_MASTERBOARD_TAIL = [
    ("reserved1", "I"),
    ("operationalModeSelectorInput", "B"),
    ("threePositionEnablingDeviceInput", "B"),
    ("reserved2", "B"),
]
_AXES = ("X", "Y", "Z", "Rx", "Ry", "Rz")

LAYOUTS: dict[int, PackageLayout] = {
    lay.type: lay
    for lay in (
        _layout(PackageType.ROBOT_MODE_DATA, [*_ROBOT_MODE, ("reserved", "B")]),
        _layout(
            PackageType.JOINT_DATA,
            [(f"{n}[{i}]", f) for i in range(6) for n, f in _JOINT],
        ),
        _layout(
            PackageType.TOOL_DATA,
            [
                ("analogInputRange0", "B"),
                ("analogInputRange1", "B"),
                ("analogInput0", "d"),
                ("analogInput1", "d"),
                ("toolVoltage48V", "f"),
                ("toolOutputVoltage", "B"),
                ("toolCurrent", "f"),
                ("toolTemperature", "f"),
                ("toolMode", "B"),
            ],
        ),
        _layout(PackageType.MASTERBOARD_DATA, [*_MASTERBOARD_HEAD, *_MASTERBOARD_TAIL]),
        _layout(
            PackageType.CARTESIAN_INFO,
            [(a, "d") for a in _AXES] + [(f"TCPOffset{a}", "d") for a in _AXES],
        ),
        _layout(
            PackageType.KINEMATICS_INFO,
            _six(["checksum"], "I")
            + _six(["DHtheta", "DHa", "DHd", "DHalpha"], "d")
            + [("calibration_status", "I")],
        ),
        _layout(
            PackageType.CONFIGURATION_DATA,
            [(f"{n}[{i}]", "d") for i in range(6) for n in ("jointMinLimit", "jointMaxLimit")]
            + [
                (f"{n}[{i}]", "d")
                for i in range(6)
                for n in ("jointMaxSpeed", "jointMaxAcceleration")
            ]
            + [
                ("vJointDefault", "d"),
                ("aJointDefault", "d"),
                ("vToolDefault", "d"),
                ("aToolDefault", "d"),
                ("eqRadius", "d"),
            ]
            + _six(["DHa", "DHd", "DHalpha", "DHtheta"], "d")
            + [
                ("masterboardVersion", "i"),
                ("controllerBoxType", "i"),
                ("robotType", "i"),
                ("robotSubType", "i"),
            ],
        ),
        _layout(
            PackageType.FORCE_MODE_DATA,
            [(n, "d") for n in ("Fx", "Fy", "Fz", "Frx", "Fry", "Frz", "robotDexterity")],
        ),
        _layout(
            PackageType.ADDITIONAL_INFO,
            [
                ("tpButtonState", "B"),
                ("freedriveButtonEnabled", "?"),
                ("IOEnabledFreedrive", "?"),
                ("reserved", "B"),
            ],
        ),
        _layout(
            PackageType.CALIBRATION_DATA,
            [(n, "d") for n in ("Fx", "Fy", "Fz", "Frx", "Fry", "Frz")],
        ),
        _layout(
            PackageType.SAFETY_DATA,
            [("internal", "I"), ("internal1", "B"), ("internal2", "B")]
            + [(f"internal_d{i}", "d") for i in range(4)],
        ),
        _layout(
            PackageType.TOOL_COMM_INFO,
            [
                ("toolCommunicationIsEnabled", "?"),
                ("baudRate", "i"),
                ("parity", "i"),
                ("stopBits", "i"),
                ("RxIdleChars", "f"),
                ("TxIdleChars", "f"),
            ],
        ),
        _layout(
            PackageType.TOOL_MODE_INFO,
            [
                ("outputMode", "B"),
                ("digitalOutputModeOutput0", "B"),
                ("digitalOutputModeOutput1", "B"),
            ],
        ),
        _layout(
            PackageType.SINGULARITY_INFO, [("singularitySeverity", "B"), ("singularityType", "B")]
        ),
    )
}
"""packageType -> layout, PolyScope 5.9/5.10 (Client Interface document)."""

ROBOT_MODE_COMPAT = _layout(PackageType.ROBOT_MODE_DATA, _ROBOT_MODE)
"""The 46-byte (3.2 .. 3.x) RobotModeData: the 5.x layout without its trailing reserved byte."""
ROBOT_MODE_30 = _layout(PackageType.ROBOT_MODE_DATA, _ROBOT_MODE[:-1])
"""The 38-byte (3.0, 3.1) RobotModeData: no targetSpeedFractionLimit (python-urx's 3.0 layout)."""
ADDITIONAL_INFO_3X = _layout(
    PackageType.ADDITIONAL_INFO,
    [("tpButtonState", "B"), ("freedriveButtonEnabled", "?"), ("IOEnabledFreedrive", "?")],
)
"""The 8-byte 3.x AdditionalInfo: the 5.x layout without its trailing reserved byte."""
VARIANTS: dict[tuple[int, int], PackageLayout] = {
    (lay.type, lay.size): lay for lay in (ROBOT_MODE_COMPAT, ROBOT_MODE_30, ADDITIONAL_INFO_3X)
}
"""(packageType, packageSize) -> an older software's shorter layout of that sub-package."""
MASTERBOARD_EUROMAP = _layout(
    PackageType.MASTERBOARD_DATA, [*_MASTERBOARD_HEAD, *_EUROMAP, *_MASTERBOARD_TAIL]
)
"""MasterboardData with the euromap67 block (installed flag = 1): 91 bytes."""

EUROMAP_FLAG = LAYOUTS[PackageType.MASTERBOARD_DATA].fields.index("euromap67InterfaceInstalled")
"""Index of MasterboardData's euromap67InterfaceInstalled among its values (16)."""
EUROMAP_FLAG_OFFSET = struct.calcsize(
    # the format is ">" and one character per field: here the fields before the flag
    LAYOUTS[PackageType.MASTERBOARD_DATA].struct.format[: 1 + EUROMAP_FLAG]
)
"""Byte offset of that flag in the MasterboardData payload (62)."""

PACKAGE_SIZES: dict[int, int] = {t: lay.size for t, lay in LAYOUTS.items()}
"""packageSize per sub-package type: 47, 251, 37, 75, 101, 225, 445, 61, 9, 53, 43, 26, 8, 7."""
