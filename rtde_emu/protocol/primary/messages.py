"""Primary/secondary messages as frozen dataclasses, and :func:`encode`, their wire form.

A :class:`RobotStateMessage` holds :class:`SubPackage` values laid out by the tables of
:mod:`~rtde_emu.protocol.primary.wire`; the robot messages (version, text, runtime exception,
key, safety mode, popup, error code) each have their class; types this codec does not know
stay raw in :class:`UnknownRobotMessage` and :class:`UnknownMessage`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from rtde_emu.protocol.primary.wire import (
    ERROR_CODE_HEAD,
    EUROMAP_FLAG,
    HEADER,
    KEY_HEAD,
    LAYOUTS,
    MASTERBOARD_EUROMAP,
    MAX_TITLE,
    POPUP_HEAD,
    ROBOT_MESSAGE_HEADER,
    RUNTIME_EXCEPTION_HEAD,
    SAFETY_MODE_HEAD,
    VARIANTS,
    VERSION_NAME_SIZE,
    VERSION_NUMBERS,
    MessageSource,
    MessageType,
    PackageLayout,
    PackageType,
    ReportLevel,
    RobotMessageType,
)
from rtde_emu.state import SafetyMode

__all__ = [
    "ErrorCodeMessage",
    "KeyMessage",
    "PopupMessage",
    "PrimaryMessage",
    "RobotStateMessage",
    "RuntimeExceptionMessage",
    "SafetyModeMessage",
    "SubPackage",
    "TextMessage",
    "UnknownMessage",
    "UnknownRobotMessage",
    "VersionMessage",
    "encode",
    "encode_text",
]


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
        if self.type == PackageType.MASTERBOARD_DATA and self.values and self.values[EUROMAP_FLAG]:
            return MASTERBOARD_EUROMAP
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
        return _frame(self.type, body)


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


def _check_title(title: str, what: str) -> None:
    if len(title.encode()) > MAX_TITLE:
        raise ValueError(f"{what} title longer than {MAX_TITLE} bytes")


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
        _check_title(self.title, "key message")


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
        _check_title(self.title, "popup")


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


_RobotMessage = (
    VersionMessage
    | TextMessage
    | RuntimeExceptionMessage
    | KeyMessage
    | SafetyModeMessage
    | PopupMessage
    | ErrorCodeMessage
    | UnknownRobotMessage
)
"""The ROBOT_MESSAGE sub-types (each with a timestamp and a source)."""
PrimaryMessage = RobotStateMessage | _RobotMessage | UnknownMessage


def encode_text(text: str) -> bytes:
    """A string as the wire carries it: UTF-8 (``?`` for what cannot be encoded)."""
    return text.encode("utf-8", "replace")


def _frame(mtype: int, body: bytes) -> bytes:
    """``body`` behind its 5-byte header (a message's or a sub-package's)."""
    return HEADER.pack(HEADER.size + len(body), mtype) + body


def _robot_message(msg: _RobotMessage, rtype: int, payload: bytes) -> bytes:
    head = ROBOT_MESSAGE_HEADER.pack(msg.timestamp, msg.source, rtype)
    return _frame(MessageType.ROBOT_MESSAGE, head + payload)


def _titled(head: struct.Struct, values: tuple[int, ...], title: str, text: str) -> bytes:
    """``head`` packed with ``values`` and the title's size, then the title and the text."""
    raw = encode_text(title)
    return head.pack(*values, len(raw)) + raw + encode_text(text)


def encode(msg: PrimaryMessage) -> bytes:
    """One message as it goes on the wire (header included)."""
    if isinstance(msg, RobotStateMessage):
        return _frame(MessageType.ROBOT_STATE, b"".join(p.encode() for p in msg.packages))
    if isinstance(msg, VersionMessage):
        name = encode_text(msg.project_name)
        payload = (
            VERSION_NAME_SIZE.pack(len(name))
            + name
            + VERSION_NUMBERS.pack(msg.major, msg.minor, msg.bugfix, msg.build)
            + encode_text(msg.build_date)
        )
        return _robot_message(msg, RobotMessageType.VERSION, payload)
    if isinstance(msg, TextMessage):
        return _robot_message(msg, RobotMessageType.TEXT, encode_text(msg.text))
    if isinstance(msg, RuntimeExceptionMessage):
        payload = RUNTIME_EXCEPTION_HEAD.pack(msg.line, msg.column) + encode_text(msg.text)
        return _robot_message(msg, RobotMessageType.RUNTIME_EXCEPTION, payload)
    if isinstance(msg, KeyMessage):
        payload = _titled(KEY_HEAD, (msg.code, msg.argument), msg.title, msg.text)
        return _robot_message(msg, RobotMessageType.KEY, payload)
    if isinstance(msg, SafetyModeMessage):
        payload = SAFETY_MODE_HEAD.pack(
            msg.code, msg.argument, msg.safety_mode, msg.report_data_type, msg.report_data
        )
        return _robot_message(msg, RobotMessageType.SAFETY_MODE, payload)
    if isinstance(msg, PopupMessage):
        flags = (msg.request_id, msg.requested_type, msg.warning, msg.error, msg.blocking)
        payload = _titled(POPUP_HEAD, flags, msg.title, msg.text)
        return _robot_message(msg, RobotMessageType.POPUP, payload)
    if isinstance(msg, ErrorCodeMessage):
        payload = ERROR_CODE_HEAD.pack(
            msg.code, msg.argument, msg.report_level, msg.data_type, msg.data
        ) + encode_text(msg.text)
        return _robot_message(msg, RobotMessageType.ROBOT_COMM, payload)
    if isinstance(msg, UnknownRobotMessage):
        return _robot_message(msg, msg.robot_message_type, msg.payload)
    return _frame(msg.message_type, msg.payload)
