"""Primary (30001) and secondary (30002) client interfaces, PolyScope 5.x: sans-IO codec.

Theory of operation
-------------------
The controller writes binary messages; a client writes URScript text (handled by
:mod:`rtde_emu.protocol.script_intake`, re-exported here). Every message starts with a 5-byte
header, big-endian like everything else::

    int32  messageSize   (total length, these 4 bytes included)
    uint8  messageType   16 ROBOT_STATE, 20 ROBOT_MESSAGE, 25 PROGRAM_STATE_MESSAGE ...

A ROBOT_STATE message is a sequence of sub-packages, each with its own 5-byte header
(``int32 packageSize`` counting itself, ``uint8 packageType``). :data:`LAYOUTS` holds every
5.x sub-package as data: UR's field names and one precompiled ``struct.Struct`` each, so the
sizes are fixed by the table (RobotModeData 47 bytes, JointData 251, ... see
``PACKAGE_SIZES``). A ROBOT_MESSAGE carries ``uint64 timestamp, int8 source,
uint8 robotMessageType`` and then the sub-type's payload; strings at the end of a message run
to its end (no length prefix, no NUL).

Connection sequence on 30001/30002 (what :func:`encode_version` and :func:`encode_state`
serve): the version message first, then a ROBOT_STATE at 10 Hz. KINEMATICS_INFO and
CONFIGURATION_DATA go in the first state message of a connection (UR: "sent when leaving
initializing mode and/or if the kinematics configuration is changed"). Robot messages (text,
runtime exceptions, key, safety mode, popup, error code) go to 30001 only.

Invariants this module owns:

* every message it encodes is shorter than :data:`MAX_MESSAGE` (2000 bytes: python-urx drops
  longer ones and re-syncs on garbage); the whole first state message is 1393 bytes;
* the parser is the mirror of the encoder: :class:`PrimaryParser` turns bytes (whole, byte by
  byte, with trailing bytes) back into the same frozen dataclasses; incomplete input is
  ``NEED_DATA``, a size field below 5 or above :data:`MAX_PARSE` is a fatal
  :class:`~rtde_emu.protocol.errors.ProtocolError`;
* what a state message holds depends on the software version, and only through
  :func:`rtde_emu.versions.primary_layout` (one table for 3.0, 3.2, 5.0 and 5.9):
  a CB3 (3.x) sends the sub-packages 0-9 with the 46-byte RobotModeData (38 bytes before 3.2)
  and an 8-byte AdditionalInfo; ``urx_compat`` is the 5.x layout with the 46-byte
  RobotModeData for python-urx 0.11, which picks its layout by size and fails on 47.
  :data:`VARIANTS` holds the shorter sub-packages, keyed by (type, packageSize).

Sources: UR "Primary/Secondary Client Interface" (SW 5.9/5.10), URSim 5.8 and 5.24 captures
in ur_client_library's tests, a real 5.11 robot's bytes (UR forum).
"""

from __future__ import annotations

import enum
import math
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from rtde_emu.protocol._buffer import ReceiveBuffer
from rtde_emu.protocol.errors import ProtocolError
from rtde_emu.protocol.script_intake import (
    BareScript,
    ControlLine,
    ScriptProgram,
    ScriptReceiver,
)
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
    "HEADER",
    "LAYOUTS",
    "MAX_MESSAGE",
    "NEED_DATA",
    "PACKAGE_SIZES",
    "BareScript",
    "ControlLine",
    "ErrorCodeMessage",
    "KeyMessage",
    "MessageSource",
    "MessageType",
    "PackageLayout",
    "PackageType",
    "PopupMessage",
    "PrimaryParser",
    "ReportLevel",
    "RobotInfo",
    "RobotMessageType",
    "RobotStateMessage",
    "RuntimeExceptionMessage",
    "SafetyModeMessage",
    "ScriptProgram",
    "ScriptReceiver",
    "SubPackage",
    "TextMessage",
    "UnknownMessage",
    "UnknownRobotMessage",
    "VersionMessage",
    "encode",
    "encode_state",
    "encode_version",
    "from_robot_message",
    "state_packages",
]

MAX_MESSAGE = 2000
"""Every message the emulator sends is shorter than this (python-urx's limit)."""
MAX_PARSE = 1 << 16
"""Largest message size the parser accepts before it calls the stream corrupt."""

HEADER = struct.Struct(">iB")
"""messageSize, messageType (and, for sub-packages, packageSize, packageType)."""
_ROBOT_MESSAGE_HEADER = struct.Struct(">Qbb")
"""timestamp, source, robotMessageType."""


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


class Signal(enum.Enum):
    NEED_DATA = enum.auto()


NEED_DATA = Signal.NEED_DATA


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

PACKAGE_SIZES: dict[int, int] = {t: lay.size for t, lay in LAYOUTS.items()}
"""packageSize per sub-package type: 47, 251, 37, 75, 101, 225, 445, 61, 9, 53, 43, 26, 8, 7."""

assert PACKAGE_SIZES == {
    0: 47,
    1: 251,
    2: 37,
    3: 75,
    4: 101,
    5: 225,
    6: 445,
    7: 61,
    8: 9,
    9: 53,
    10: 43,
    11: 26,
    12: 8,
    13: 7,
}, PACKAGE_SIZES

STATE_ORDER: tuple[int, ...] = (0, 1, 4, 5, 9, 3, 2, 6, 7, 8, 10, 11, 12, 13)
"""Sub-package order of URSim's first state message (13, new in 5.9, last)."""
_STATIC = (PackageType.KINEMATICS_INFO, PackageType.CONFIGURATION_DATA)


@dataclass(frozen=True, slots=True, kw_only=True)
class SubPackage:
    """One ROBOT_STATE sub-package.

    ``values`` follow the layout's ``fields``. A type the table does not know keeps its raw
    payload in ``extra`` with no values; bytes a known package has beyond its layout (newer
    software) also land in ``extra``.
    """

    type: int
    values: tuple[float | int | bool, ...] = ()
    extra: bytes = b""
    variant: int = 0  # packageSize of a VARIANTS layout; 0: the 5.x layout

    def __post_init__(self) -> None:
        lay = self.layout
        if lay is not None and len(self.values) != len(lay.fields):
            raise ValueError(
                f"sub-package {self.type} needs {len(lay.fields)} values, got {len(self.values)}"
            )

    @property
    def compat(self) -> bool:
        """True for a pre-5.x (shorter) layout, e.g. the 46-byte RobotModeData."""
        return self.variant != 0

    @property
    def layout(self) -> PackageLayout | None:
        if self.variant:
            return VARIANTS[(self.type, self.variant)]
        if self.type == PackageType.MASTERBOARD_DATA and self.values and self.values[16]:
            return MASTERBOARD_EUROMAP
        if not self.values and self.type not in LAYOUTS:
            return None
        return LAYOUTS.get(self.type)

    def __getitem__(self, name: str) -> float | int | bool:
        lay = self.layout
        if lay is None:
            raise KeyError(name)
        return self.values[lay.fields.index(name)]

    def as_dict(self) -> dict[str, float | int | bool]:
        lay = self.layout
        return {} if lay is None else dict(zip(lay.fields, self.values, strict=True))

    def encode(self) -> bytes:
        lay = self.layout
        body = (lay.struct.pack(*self.values) if lay is not None else b"") + self.extra
        return HEADER.pack(HEADER.size + len(body), self.type) + body


# ---------------------------------------------------------------------- messages


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotStateMessage:
    """messageType 16: the sub-packages in wire order."""

    packages: tuple[SubPackage, ...]

    def package(self, ptype: int) -> SubPackage | None:
        for p in self.packages:
            if p.type == ptype:
                return p
        return None


@dataclass(frozen=True, slots=True, kw_only=True)
class VersionMessage:
    """robotMessageType 3::

    int8 projectNameSize, projectName, uint8 major, uint8 minor, int32 bugfix,
    int32 build, buildDate (rest)
    """

    timestamp: int = 0
    source: int = MessageSource.ROBOTINTERFACE
    project_name: str = "URControl"
    major: int = 5
    minor: int = 0
    bugfix: int = 0
    build: int = 0
    build_date: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class TextMessage:
    """robotMessageType 0: the text of ``textmsg(...)`` (rest of the message)."""

    timestamp: int = 0
    source: int = MessageSource.RTMACHINE
    text: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class RuntimeExceptionMessage:
    """robotMessageType 10: ``int32 line, int32 column, text`` (1-based script position)."""

    timestamp: int = 0
    source: int = MessageSource.RTMACHINE
    line: int = 0
    column: int = 0
    text: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class KeyMessage:
    """robotMessageType 7: ``int32 code, int32 argument, uint8 titleSize, title, text``."""

    timestamp: int = 0
    source: int = MessageSource.ROBOTINTERFACE
    code: int = 0
    argument: int = 0
    title: str = ""
    text: str = ""

    def __post_init__(self) -> None:
        if len(self.title.encode()) > 255:
            raise ValueError("key message title longer than 255 bytes")


@dataclass(frozen=True, slots=True, kw_only=True)
class SafetyModeMessage:
    """robotMessageType 5: ``int32 code, int32 argument, uint8 safetyModeType,
    uint32 reportDataType, uint32 reportData``."""

    timestamp: int = 0
    source: int = MessageSource.RTMACHINE
    code: int = 0
    argument: int = 0
    safety_mode: int = SafetyMode.NORMAL
    report_data_type: int = 0
    report_data: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class PopupMessage:
    """robotMessageType 2: ``uint32 requestId, uint32 requestedType, bool warning,
    bool error, bool blocking, uint8 titleSize, title, text``. requestedType 8 = plain popup."""

    timestamp: int = 0
    source: int = MessageSource.RTMACHINE
    request_id: int = 0
    requested_type: int = 8
    warning: bool = False
    error: bool = False
    blocking: bool = False
    title: str = ""
    text: str = ""

    def __post_init__(self) -> None:
        if len(self.title.encode()) > 255:
            raise ValueError("popup title longer than 255 bytes")


@dataclass(frozen=True, slots=True, kw_only=True)
class ErrorCodeMessage:
    """robotMessageType 6 (ROBOT_COMM): ``int32 code, int32 argument, int32 reportLevel,
    uint32 dataType, uint32 data, text``; clients print it as ``C<code>A<argument>``."""

    timestamp: int = 0
    source: int = MessageSource.CONTROLLER
    code: int = 0
    argument: int = 0
    report_level: int = ReportLevel.INFO
    data_type: int = 0
    data: int = 0
    text: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class UnknownRobotMessage:
    """A robot message sub-type this codec does not decode (e.g. the undocumented 12)."""

    timestamp: int = 0
    source: int = 0
    robot_message_type: int = 0
    payload: bytes = b""


@dataclass(frozen=True, slots=True, kw_only=True)
class UnknownMessage:
    """A top-level message type this codec does not decode (22-25, 5 ...)."""

    message_type: int
    payload: bytes = b""


PrimaryMessage = (
    RobotStateMessage
    | VersionMessage
    | TextMessage
    | RuntimeExceptionMessage
    | KeyMessage
    | SafetyModeMessage
    | PopupMessage
    | ErrorCodeMessage
    | UnknownRobotMessage
    | UnknownMessage
)

_KEY = struct.Struct(">iiB")
_RUNTIME = struct.Struct(">ii")
_SAFETY = struct.Struct(">iiBII")
_POPUP = struct.Struct(">II???B")
_ERROR = struct.Struct(">iiiII")
_VERSION_NUMBERS = struct.Struct(">BBii")


def _b(text: str) -> bytes:
    return text.encode("utf-8", "replace")


def _frame(mtype: int, body: bytes) -> bytes:
    return HEADER.pack(HEADER.size + len(body), mtype) + body


def _robot_message(msg: PrimaryMessage, rtype: int, payload: bytes) -> bytes:
    head = _ROBOT_MESSAGE_HEADER.pack(msg.timestamp, msg.source, rtype)  # type: ignore[union-attr]
    return _frame(MessageType.ROBOT_MESSAGE, head + payload)


def encode(msg: PrimaryMessage) -> bytes:
    """One message as it goes on the wire (header included)."""
    if isinstance(msg, RobotStateMessage):
        return _frame(MessageType.ROBOT_STATE, b"".join(p.encode() for p in msg.packages))
    if isinstance(msg, VersionMessage):
        name = _b(msg.project_name)
        payload = (
            struct.pack(">b", len(name))
            + name
            + _VERSION_NUMBERS.pack(msg.major, msg.minor, msg.bugfix, msg.build)
            + _b(msg.build_date)
        )
        return _robot_message(msg, RobotMessageType.VERSION, payload)
    if isinstance(msg, TextMessage):
        return _robot_message(msg, RobotMessageType.TEXT, _b(msg.text))
    if isinstance(msg, RuntimeExceptionMessage):
        payload = _RUNTIME.pack(msg.line, msg.column) + _b(msg.text)
        return _robot_message(msg, RobotMessageType.RUNTIME_EXCEPTION, payload)
    if isinstance(msg, KeyMessage):
        title = _b(msg.title)
        payload = _KEY.pack(msg.code, msg.argument, len(title)) + title + _b(msg.text)
        return _robot_message(msg, RobotMessageType.KEY, payload)
    if isinstance(msg, SafetyModeMessage):
        payload = _SAFETY.pack(
            msg.code, msg.argument, msg.safety_mode, msg.report_data_type, msg.report_data
        )
        return _robot_message(msg, RobotMessageType.SAFETY_MODE, payload)
    if isinstance(msg, PopupMessage):
        title = _b(msg.title)
        payload = (
            _POPUP.pack(
                msg.request_id, msg.requested_type, msg.warning, msg.error, msg.blocking, len(title)
            )
            + title
            + _b(msg.text)
        )
        return _robot_message(msg, RobotMessageType.POPUP, payload)
    if isinstance(msg, ErrorCodeMessage):
        payload = _ERROR.pack(
            msg.code, msg.argument, msg.report_level, msg.data_type, msg.data
        ) + _b(msg.text)
        return _robot_message(msg, RobotMessageType.ROBOT_COMM, payload)
    if isinstance(msg, UnknownRobotMessage):
        return _robot_message(msg, msg.robot_message_type, msg.payload)
    return _frame(msg.message_type, msg.payload)


def _fit(text: str, budget: int) -> str:
    """Cut ``text`` so that its UTF-8 form has at most ``budget`` bytes."""
    raw = _b(text)
    if len(raw) <= budget:
        return text
    return raw[: max(budget, 0)].decode("utf-8", "ignore")


# ---------------------------------------------------------------------- from the snapshot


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
            title=_fit(m.title, 255),
            text=_fit(m.text, budget - 255),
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
            title=_fit(m.title, 255),
            text=_fit(m.text, budget - 255),
        )
    return ErrorCodeMessage(
        timestamp=ts,
        code=m.code,
        argument=m.argument,
        report_level=m.level,
        text=_fit(m.text, budget),
    )


# ---------------------------------------------------------------------- parser


def _text(raw: bytes) -> str:
    return raw.decode("utf-8", "replace")


def _decode_packages(body: bytes) -> tuple[SubPackage, ...]:
    out: list[SubPackage] = []
    pos = 0
    while pos < len(body):
        if len(body) - pos < HEADER.size:
            raise ProtocolError("truncated sub-package header in ROBOT_STATE", fatal=True)
        size, ptype = HEADER.unpack_from(body, pos)
        if size < HEADER.size or pos + size > len(body):
            raise ProtocolError(f"sub-package {ptype} claims {size} bytes", fatal=True)
        payload = body[pos + HEADER.size : pos + size]
        pos += size
        lay = LAYOUTS.get(ptype)
        variant = 0
        if (ptype, size) in VARIANTS:
            lay, variant = VARIANTS[(ptype, size)], size
        elif ptype == PackageType.MASTERBOARD_DATA and len(payload) > 62 and payload[62] == 1:
            lay = MASTERBOARD_EUROMAP
        if lay is None:
            out.append(SubPackage(type=ptype, extra=payload))
            continue
        if len(payload) < lay.struct.size:
            raise ProtocolError(
                f"sub-package {ptype} is {len(payload)} bytes, needs {lay.struct.size}", fatal=True
            )
        values = lay.struct.unpack_from(payload)
        out.append(
            SubPackage(type=ptype, values=values, extra=payload[lay.struct.size :], variant=variant)
        )
    return tuple(out)


def _need(payload: bytes, n: int, what: str) -> None:
    if len(payload) < n:
        raise ProtocolError(f"{what} message too short ({len(payload)} bytes)", fatal=True)


def _decode_robot_message(body: bytes) -> PrimaryMessage:
    _need(body, _ROBOT_MESSAGE_HEADER.size, "robot")
    ts, source, rtype = _ROBOT_MESSAGE_HEADER.unpack_from(body)
    p = body[_ROBOT_MESSAGE_HEADER.size :]
    rtype &= 0xFF
    common = {"timestamp": ts, "source": source}
    if rtype == RobotMessageType.VERSION:
        _need(p, 1, "version")
        n = struct.unpack_from(">b", p)[0]
        _need(p, 1 + n + _VERSION_NUMBERS.size, "version")
        major, minor, bugfix, build = _VERSION_NUMBERS.unpack_from(p, 1 + n)
        return VersionMessage(
            **common,
            project_name=_text(p[1 : 1 + n]),
            major=major,
            minor=minor,
            bugfix=bugfix,
            build=build,
            build_date=_text(p[1 + n + _VERSION_NUMBERS.size :]),
        )
    if rtype == RobotMessageType.TEXT:
        return TextMessage(**common, text=_text(p))
    if rtype == RobotMessageType.RUNTIME_EXCEPTION:
        _need(p, _RUNTIME.size, "runtime exception")
        line, column = _RUNTIME.unpack_from(p)
        return RuntimeExceptionMessage(
            **common,
            line=line,
            column=column,
            text=_text(p[_RUNTIME.size :]),
        )
    if rtype == RobotMessageType.KEY:
        _need(p, _KEY.size, "key")
        code, arg, n = _KEY.unpack_from(p)
        _need(p, _KEY.size + n, "key")
        return KeyMessage(
            **common,
            code=code,
            argument=arg,
            title=_text(p[_KEY.size : _KEY.size + n]),
            text=_text(p[_KEY.size + n :]),
        )
    if rtype == RobotMessageType.SAFETY_MODE:
        _need(p, _SAFETY.size, "safety mode")
        code, arg, mode, dtype, data = _SAFETY.unpack_from(p)
        return SafetyModeMessage(
            **common,
            code=code,
            argument=arg,
            safety_mode=mode,
            report_data_type=dtype,
            report_data=data,
        )
    if rtype == RobotMessageType.POPUP:
        _need(p, _POPUP.size, "popup")
        rid, rtyp, warning, error, blocking, n = _POPUP.unpack_from(p)
        _need(p, _POPUP.size + n, "popup")
        return PopupMessage(
            **common,
            request_id=rid,
            requested_type=rtyp,
            warning=warning,
            error=error,
            blocking=blocking,
            title=_text(p[_POPUP.size : _POPUP.size + n]),
            text=_text(p[_POPUP.size + n :]),
        )
    if rtype == RobotMessageType.ROBOT_COMM:
        _need(p, _ERROR.size, "error code")
        code, arg, level, dtype, data = _ERROR.unpack_from(p)
        return ErrorCodeMessage(
            **common,
            code=code,
            argument=arg,
            report_level=level,
            data_type=dtype,
            data=data,
            text=_text(p[_ERROR.size :]),
        )
    return UnknownRobotMessage(**common, robot_message_type=rtype, payload=p)


@dataclass
class PrimaryParser:
    """Sans-IO reader of the controller's side of 30001/30002 (used by tests and tools).

    Feed bytes with :meth:`receive_data`; :meth:`next_event` returns one message or
    ``NEED_DATA``.
    """

    _buffer: ReceiveBuffer = field(default_factory=lambda: ReceiveBuffer(MAX_PARSE * 4))

    def receive_data(self, data: bytes) -> None:
        self._buffer.feed(data)

    def next_event(self) -> PrimaryMessage | Signal:
        """The next whole message, or ``NEED_DATA``.

        Raises:
            ProtocolError: (fatal) for an impossible size field or a malformed message.
        """
        head = self._buffer.peek(HEADER.size)
        if head is None:
            return NEED_DATA
        size, mtype = HEADER.unpack(head)
        if size < HEADER.size or size > MAX_PARSE:
            raise ProtocolError(f"primary message size {size} out of range", fatal=True)
        raw = self._buffer.consume(size)
        if raw is None:
            return NEED_DATA
        body = bytes(raw[HEADER.size :])
        if mtype == MessageType.ROBOT_STATE:
            return RobotStateMessage(packages=_decode_packages(body))
        if mtype == MessageType.ROBOT_MESSAGE:
            return _decode_robot_message(body)
        return UnknownMessage(message_type=mtype, payload=body)


def decode_all(data: bytes) -> list[PrimaryMessage]:
    """Every whole message in ``data`` (a trailing partial message is ignored)."""
    parser = PrimaryParser()
    parser.receive_data(data)
    out: list[PrimaryMessage] = []
    while True:
        ev = parser.next_event()
        if ev is NEED_DATA:
            return out
        out.append(ev)
