"""Client-side reader of the controller's 30001/30002 stream: bytes -> primary messages.

The mirror of :func:`~rtde_emu.protocol.primary.messages.encode`: :class:`PrimaryParser` turns
bytes (whole, byte by byte, with trailing bytes) back into the same frozen dataclasses. The
server never parses this direction; tests, the fuzz harness and the test clients do.
Incomplete input is ``NEED_DATA``; a size field below 5 or above :data:`MAX_PARSE`, or a
message shorter than its fixed fields, is a fatal
:class:`~rtde_emu.protocol.errors.ProtocolError`.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field
from typing import Any

from rtde_emu.protocol._buffer import ReceiveBuffer
from rtde_emu.protocol.errors import ProtocolError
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
    UnknownMessage,
    UnknownRobotMessage,
    VersionMessage,
)
from rtde_emu.protocol.primary.wire import (
    ERROR_CODE_HEAD,
    EUROMAP_FLAG_OFFSET,
    HEADER,
    KEY_HEAD,
    LAYOUTS,
    MASTERBOARD_EUROMAP,
    POPUP_HEAD,
    ROBOT_MESSAGE_HEADER,
    RUNTIME_EXCEPTION_HEAD,
    SAFETY_MODE_HEAD,
    VARIANTS,
    VERSION_NAME_SIZE,
    VERSION_NUMBERS,
    MessageType,
    PackageType,
    RobotMessageType,
)

__all__ = ["MAX_PARSE", "NEED_DATA", "PrimaryParser", "Signal", "decode_all"]

MAX_PARSE = 1 << 16
"""Largest message size the parser accepts before it calls the stream corrupt."""


class Signal(enum.Enum):
    NEED_DATA = enum.auto()


NEED_DATA = Signal.NEED_DATA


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
        elif (
            ptype == PackageType.MASTERBOARD_DATA
            and len(payload) > EUROMAP_FLAG_OFFSET
            and payload[EUROMAP_FLAG_OFFSET] == 1
        ):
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


def _head(payload: bytes, head: struct.Struct, what: str) -> tuple[Any, ...]:
    """The fixed fields at the start of a robot message's payload."""
    _need(payload, head.size, what)
    return head.unpack_from(payload)


def _titled(payload: bytes, head: struct.Struct, what: str) -> tuple[tuple[Any, ...], str, str]:
    """``head``'s fields but the last (the title's size), the title and the text after it."""
    *values, n = _head(payload, head, what)
    _need(payload, head.size + n, what)
    title = _text(payload[head.size : head.size + n])
    return tuple(values), title, _text(payload[head.size + n :])


def _decode_robot_message(body: bytes) -> PrimaryMessage:
    ts, source, rtype = _head(body, ROBOT_MESSAGE_HEADER, "robot")
    p = body[ROBOT_MESSAGE_HEADER.size :]
    rtype &= 0xFF
    common = {"timestamp": ts, "source": source}
    if rtype == RobotMessageType.VERSION:
        (n,) = _head(p, VERSION_NAME_SIZE, "version")
        numbers = VERSION_NAME_SIZE.size + n
        _need(p, numbers + VERSION_NUMBERS.size, "version")
        major, minor, bugfix, build = VERSION_NUMBERS.unpack_from(p, numbers)
        return VersionMessage(
            **common,
            project_name=_text(p[VERSION_NAME_SIZE.size : numbers]),
            major=major,
            minor=minor,
            bugfix=bugfix,
            build=build,
            build_date=_text(p[numbers + VERSION_NUMBERS.size :]),
        )
    if rtype == RobotMessageType.TEXT:
        return TextMessage(**common, text=_text(p))
    if rtype == RobotMessageType.RUNTIME_EXCEPTION:
        line, column = _head(p, RUNTIME_EXCEPTION_HEAD, "runtime exception")
        return RuntimeExceptionMessage(
            **common,
            line=line,
            column=column,
            text=_text(p[RUNTIME_EXCEPTION_HEAD.size :]),
        )
    if rtype == RobotMessageType.KEY:
        (code, arg), title, text = _titled(p, KEY_HEAD, "key")
        return KeyMessage(**common, code=code, argument=arg, title=title, text=text)
    if rtype == RobotMessageType.SAFETY_MODE:
        code, arg, mode, dtype, data = _head(p, SAFETY_MODE_HEAD, "safety mode")
        return SafetyModeMessage(
            **common,
            code=code,
            argument=arg,
            safety_mode=mode,
            report_data_type=dtype,
            report_data=data,
        )
    if rtype == RobotMessageType.POPUP:
        (rid, rtyp, warning, error, blocking), title, text = _titled(p, POPUP_HEAD, "popup")
        return PopupMessage(
            **common,
            request_id=rid,
            requested_type=rtyp,
            warning=warning,
            error=error,
            blocking=blocking,
            title=title,
            text=text,
        )
    if rtype == RobotMessageType.ROBOT_COMM:
        code, arg, level, dtype, data = _head(p, ERROR_CODE_HEAD, "error code")
        return ErrorCodeMessage(
            **common,
            code=code,
            argument=arg,
            report_level=level,
            data_type=dtype,
            data=data,
            text=_text(p[ERROR_CODE_HEAD.size :]),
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
