"""RTDE wire vocabulary: package types, framing, limits and the client-packet events.

What the rest of the RTDE codec (:mod:`rtde_emu.protocol.rtde`) writes and reads on the wire:
:class:`PacketType` and :class:`MessageLevel`, the ``size | type`` header and :func:`frame`,
which puts it in front of a payload, the protocol's limits and big-endian scalar structs, the
frozen dataclasses a client packet decodes into (:data:`Event`), and how a setup request's name
list and a text message's strings are written.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass
from typing import Final

from rtde_emu.state import TICK_S

__all__ = [
    "CONTROLLER_HZ",
    "DEFAULT_MAX_BUFFER",
    "F64",
    "HEADER",
    "HEADER_SIZE",
    "MAX_INPUT_RECIPES",
    "MAX_NAME_LIST_BYTES",
    "MAX_PACKET_SIZE",
    "MAX_PERIOD_TICKS",
    "MESSAGE_SOURCE",
    "OUTPUT_RECIPE_ID",
    "SUPPORTED_PROTOCOL_VERSIONS",
    "U8",
    "U16",
    "UR_VERSION",
    "Event",
    "GetUrControlVersion",
    "InputData",
    "MessageLevel",
    "PacketType",
    "Pause",
    "RequestProtocolVersion",
    "SetupInputs",
    "SetupOutputs",
    "Start",
    "TextMessage",
    "clip_text",
    "frame",
    "parse_names",
]


# ----------------------------------------------------------------------- vocabulary


class PacketType(enum.IntEnum):
    """RTDE package types (RTDE guide, "Package types"); a reply reuses its request's type."""

    REQUEST_PROTOCOL_VERSION = 86  # 'V'
    GET_URCONTROL_VERSION = 118  # 'v'
    TEXT_MESSAGE = 77  # 'M'
    DATA_PACKAGE = 85  # 'U'
    CONTROL_PACKAGE_SETUP_OUTPUTS = 79  # 'O'
    CONTROL_PACKAGE_SETUP_INPUTS = 73  # 'I'
    CONTROL_PACKAGE_START = 83  # 'S'
    CONTROL_PACKAGE_PAUSE = 80  # 'P'


class MessageLevel(enum.IntEnum):
    """Warning level of a TEXT_MESSAGE."""

    EXCEPTION = 0
    ERROR = 1
    WARNING = 2
    INFO = 3


HEADER: Final = struct.Struct(">HB")
HEADER_SIZE: Final = 3
MAX_PACKET_SIZE: Final = 0xFFFF
MAX_NAME_LIST_BYTES: Final = MAX_PACKET_SIZE - HEADER_SIZE - 8
"""Longest field-name list a setup request can carry: whatever fits in one packet after the
header and the v2 frequency. UR documents no shorter limit, and URSim accepts a recipe of every
output field (393 names, 8,868 bytes, as UR's RTDE client's record_configuration.xml and the C++
client library's exhaustive recipe send)."""
MAX_INPUT_RECIPES: Final = 255
OUTPUT_RECIPE_ID: Final = 1
"""Id of an accepted output recipe; no client checks its value."""
SUPPORTED_PROTOCOL_VERSIONS: Final = frozenset({1, 2})
CONTROLLER_HZ: Final = round(1.0 / TICK_S)
"""Controller cycle rate, the highest output frequency (500 Hz on e-series)."""
MESSAGE_SOURCE: Final = "RTDE"
"""Source string of the text messages this codec emits."""
DEFAULT_MAX_BUFFER: Final = 16 * (MAX_PACKET_SIZE + 1)
MAX_PERIOD_TICKS: Final = 2**63 - 1
"""Output period for absurdly low (but positive) frequencies: effectively never."""

U8 = struct.Struct(">B")
U16 = struct.Struct(">H")
F64 = struct.Struct(">d")
UR_VERSION = struct.Struct(">IIII")
"""Payload of the ``v`` reply: major, minor, bugfix, build."""


def frame(ptype: int, payload: bytes) -> bytes:
    """One RTDE packet: the ``size | type`` header, then ``payload``."""
    return HEADER.pack(HEADER_SIZE + len(payload), ptype) + payload


# -------------------------------------------------------------------------- events


@dataclass(frozen=True, slots=True)
class RequestProtocolVersion:
    """``V`` request.

    Layout::

        00 05 56 | u16 version
    """

    version: int

    def __post_init__(self) -> None:
        if not 0 <= self.version <= 0xFFFF:
            raise ValueError(f"protocol version out of range: {self.version}")


@dataclass(frozen=True, slots=True)
class GetUrControlVersion:
    """``v`` request, header only.

    Layout::

        00 03 76
    """


@dataclass(frozen=True, slots=True)
class TextMessage:
    """``M`` from the client; same layout in protocol 1 and 2.

    Layout::

        size 4D | u8 N | message (N) | u8 K | source (K) | u8 level
    """

    message: str
    source: str
    level: int

    def __post_init__(self) -> None:
        if not 0 <= self.level <= 0xFF:
            raise ValueError(f"text message level out of range: {self.level}")


@dataclass(frozen=True, slots=True)
class SetupOutputs:
    """``O`` request (``frequency`` is ``None`` in protocol 1).

    Layout::

        v1: size 4F | "name,name,..."
        v2: size 4F | f64 frequency | "name,name,..."
    """

    frequency: float | None
    names: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class SetupInputs:
    """``I`` request, same in protocol 1 and 2.

    Layout::

        size 49 | "name,name,..."
    """

    names: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Start:
    """``S`` request, header only.

    Layout::

        00 03 53
    """


@dataclass(frozen=True, slots=True)
class Pause:
    """``P`` request, header only.

    Layout::

        00 03 50
    """


@dataclass(frozen=True, slots=True)
class InputData:
    """``U`` from the client, decoded with the input recipe it names::

        size 55 | u8 input recipe id | values in recipe order, big-endian, unpadded

    ``values`` maps each field name to an ``int``, ``float``, ``bool`` or tuple (vectors).
    """

    recipe_id: int
    values: dict[str, object]


Event = (
    RequestProtocolVersion
    | GetUrControlVersion
    | TextMessage
    | SetupOutputs
    | SetupInputs
    | Start
    | Pause
    | InputData
)


# ---------------------------------------------------------------------- name lists

_NAME_LIST_STRIP = " \t\r\n\x00"


def parse_names(raw: bytes) -> tuple[str, ...]:
    """Split a setup request's name list; tolerate one trailing comma and whitespace."""
    if len(raw) > MAX_NAME_LIST_BYTES:
        raise ValueError(
            f"variable name list is {len(raw)} bytes, the limit is {MAX_NAME_LIST_BYTES}"
        )
    text = raw.decode("latin-1").strip(_NAME_LIST_STRIP)
    if text.endswith(","):
        text = text[:-1]
    if not text.strip(_NAME_LIST_STRIP):
        raise ValueError("empty variable name list")
    return tuple(name.strip(_NAME_LIST_STRIP) for name in text.split(","))


def clip_text(text: str, limit: int) -> bytes:
    """``text`` in ASCII (``?`` for any other character), cut to ``limit`` bytes."""
    return text.encode("ascii", "replace")[:limit]
