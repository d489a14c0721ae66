"""Sans-IO codec for the RTDE interface (TCP 30004), server side.

The codec's modules: :mod:`.rtde_packets` (package types, framing, limits, the client-packet
events), :mod:`.rtde_recipes` (output and input recipes, their compiled codecs, value coercion),
:mod:`.rtde_client` (the client-side helpers tests and fake clients use) and
:mod:`.rtde_fields` (the variable catalogue). This module holds :class:`RtdeConnection`, its
``next_event`` sentinels and the session machine; its ``__all__`` re-exports what callers use
from the packets, recipes and client modules, so they keep one namespace
(``rtde.RtdeConnection``, ``rtde.InputData``, ``rtde.encode_client_event`` ...).

Theory of operation
-------------------
One :class:`RtdeConnection` per accepted socket. The server feeds every chunk it reads
to :meth:`RtdeConnection.receive_data` (``b""`` at EOF) and then calls
:meth:`RtdeConnection.next_event` until it returns :data:`NEED_DATA` (or :data:`CLOSED`).
Each event is one client packet; the server answers setup requests with the matching
reply builder (``accept_protocol_version``, ``setup_outputs_reply`` ...) and, once per
2 ms tick, asks :meth:`RtdeConnection.data_package` for the bytes of the next output
package. The codec never touches a socket, a clock or a logger.

Framing (RTDE guide, "Header"): every packet starts with ``uint16 size`` (the whole
packet, header included) and ``uint8 type``; everything is big-endian::

    0      2      3                  size
    +------+------+------------------+
    | size | type | payload          |
    +------+------+------------------+

Packets are parsed lazily, one per ``next_event`` call, so a protocol-version switch
accepted for packet *n* applies to packet *n + 1* even when both arrived in one read.

Invariants the connection owns:

* The protocol version is 1 until :meth:`accept_protocol_version` accepts 1 or 2.
* At most one output recipe exists; a new ``O`` replaces it. Its data packages carry
  the output recipe id byte only in protocol 2 (UR client library ``data_package.cpp``).
* Successful input recipes are numbered 1, 2, 3 ... in request order, per connection
  (ur_rtde hard-codes those ids); failed requests get id 0 and consume no id.
* Input packages are decoded whatever the session state (ur_rtde's IO interface never
  sends ``S``); output packages flow only in state STARTED with a valid recipe.
* A bad packet (unknown type, malformed or truncated payload, unknown input recipe,
  wrong length) raises :class:`ProtocolError` carrying the text message owed to the
  peer, *after* the packet has been skipped, so the stream stays in sync. Only a header
  announcing ``size < 3`` cannot be skipped: that error is ``fatal`` and the connection
  reads as closed from then on.

Session states (transition table :data:`SESSION_TRANSITIONS`)::

    CONNECTED --S accepted--> STARTED --P--> PAUSED --S accepted--> STARTED
        |                        |             |
        +-------- EOF -----------+---- EOF ----+--> CLOSED

A refused ``S`` leaves CONNECTED/PAUSED unchanged and turns STARTED into PAUSED; ``P``
is always accepted. Any trigger in CLOSED is a caller bug (:class:`SessionStateError`).
"""

from __future__ import annotations

import enum
import math
import struct
from collections.abc import Callable, Collection, Mapping, Sequence
from types import MappingProxyType
from typing import Final

from rtde_emu.protocol._buffer import ReceiveBuffer
from rtde_emu.protocol.errors import ProtocolError
from rtde_emu.protocol.rtde_client import encode_client_event, iter_packets, unpack_data_package
from rtde_emu.protocol.rtde_fields import IN_USE, INPUT_FIELDS, NOT_FOUND, OUTPUT_FIELDS, RtdeField
from rtde_emu.protocol.rtde_packets import (
    CONTROLLER_HZ,
    DEFAULT_MAX_BUFFER,
    F64,
    HEADER,
    HEADER_SIZE,
    MAX_INPUT_RECIPES,
    MAX_PACKET_SIZE,
    MAX_PERIOD_TICKS,
    MESSAGE_SOURCE,
    OUTPUT_RECIPE_ID,
    SUPPORTED_PROTOCOL_VERSIONS,
    U8,
    U16,
    UR_VERSION,
    Event,
    GetUrControlVersion,
    InputData,
    MessageLevel,
    PacketType,
    Pause,
    RequestProtocolVersion,
    SetupInputs,
    SetupOutputs,
    Start,
    TextMessage,
    clip_text,
    frame,
    parse_names,
)
from rtde_emu.protocol.rtde_recipes import (
    CompiledInputs,
    CompiledOutputs,
    InputRecipe,
    OutputRecipe,
    compiled_outputs_for,
)
from rtde_emu.state import RobotState
from rtde_emu.versions import controller_hz

__all__ = [
    "CLOSED",
    "CONTROLLER_HZ",
    "NEED_DATA",
    "SESSION_TRANSITIONS",
    "Event",
    "GetUrControlVersion",
    "InputData",
    "InputRecipe",
    "MessageLevel",
    "OutputRecipe",
    "PacketType",
    "Pause",
    "RequestProtocolVersion",
    "RtdeConnection",
    "SessionState",
    "SessionStateError",
    "SessionTrigger",
    "SetupInputs",
    "SetupOutputs",
    "Start",
    "TextMessage",
    "encode_client_event",
    "iter_packets",
    "unpack_data_package",
]


# ------------------------------------------------------------- next_event results


class _Sentinel(enum.Enum):
    NEED_DATA = "NEED_DATA"
    CLOSED = "CLOSED"


NEED_DATA: Final = _Sentinel.NEED_DATA
"""``next_event`` result: no complete packet buffered yet."""
CLOSED: Final = _Sentinel.CLOSED
"""``next_event`` result: the peer closed and every buffered packet has been returned."""


# ---------------------------------------------------------------- session machine


class SessionState(enum.Enum):
    CONNECTED = "connected"
    STARTED = "started"
    PAUSED = "paused"
    CLOSED = "closed"


class SessionTrigger(enum.Enum):
    START_ACCEPTED = "start accepted"
    START_REFUSED = "start refused"
    PAUSE = "pause"
    EOF = "eof"


class SessionStateError(RuntimeError):
    """The server used the connection in a way its session state forbids (a caller bug)."""


_S = SessionState
_T = SessionTrigger
SESSION_TRANSITIONS: Final[Mapping[tuple[SessionState, SessionTrigger], SessionState]] = (
    MappingProxyType(
        {
            (_S.CONNECTED, _T.START_ACCEPTED): _S.STARTED,
            (_S.CONNECTED, _T.START_REFUSED): _S.CONNECTED,
            (_S.CONNECTED, _T.PAUSE): _S.PAUSED,
            (_S.CONNECTED, _T.EOF): _S.CLOSED,
            (_S.STARTED, _T.START_ACCEPTED): _S.STARTED,
            (_S.STARTED, _T.START_REFUSED): _S.PAUSED,
            (_S.STARTED, _T.PAUSE): _S.PAUSED,
            (_S.STARTED, _T.EOF): _S.CLOSED,
            (_S.PAUSED, _T.START_ACCEPTED): _S.STARTED,
            (_S.PAUSED, _T.START_REFUSED): _S.PAUSED,
            (_S.PAUSED, _T.PAUSE): _S.PAUSED,
            (_S.PAUSED, _T.EOF): _S.CLOSED,
        }
    )
)


# ---------------------------------------------------------------------- connection


class RtdeConnection:
    """Server side of one RTDE connection.

    Args:
        software_version: emulated PolyScope version ``(major, minor, bugfix)``; variables
            introduced after it answer ``NOT_FOUND``. ``None`` offers the whole catalogue.
        max_buffer: cap on buffered, unparsed bytes (overflow is a fatal ProtocolError).
    """

    def __init__(
        self,
        *,
        software_version: tuple[int, ...] | None = None,
        max_buffer: int = DEFAULT_MAX_BUFFER,
    ) -> None:
        self._buffer = ReceiveBuffer(max_buffer)
        self._software_version = software_version
        # the controller's cycle: a CB3 runs at 125 Hz (8 ms, four emulator ticks)
        self._hz = CONTROLLER_HZ if software_version is None else controller_hz(software_version)
        self._protocol_version = 1
        self._state = SessionState.CONNECTED
        self._eof = False
        self._dead = False
        self._output_recipe: OutputRecipe | None = None
        self._compiled_outputs: CompiledOutputs | None = None
        self._inputs: dict[int, CompiledInputs] = {}
        self._next_input_id = 1
        self._pending_error: str | None = None
        self._parsers: dict[int, Callable[[bytes], Event]] = {
            PacketType.REQUEST_PROTOCOL_VERSION: self._parse_request_protocol_version,
            PacketType.GET_URCONTROL_VERSION: self._parse_get_urcontrol_version,
            PacketType.TEXT_MESSAGE: self._parse_text_message,
            PacketType.CONTROL_PACKAGE_SETUP_OUTPUTS: self._parse_setup_outputs,
            PacketType.CONTROL_PACKAGE_SETUP_INPUTS: self._parse_setup_inputs,
            PacketType.CONTROL_PACKAGE_START: self._parse_start,
            PacketType.CONTROL_PACKAGE_PAUSE: self._parse_pause,
            PacketType.DATA_PACKAGE: self._parse_data_package,
        }

    # ---------------------------------------------------------------- properties

    @property
    def protocol_version(self) -> int:
        """1 until a ``V`` request is accepted."""
        return self._protocol_version

    @property
    def session_state(self) -> SessionState:
        return self._state

    @property
    def output_recipe(self) -> OutputRecipe | None:
        """The last output recipe set up (valid or not), or ``None``."""
        return self._output_recipe

    @property
    def output_period_ticks(self) -> int | None:
        """Emit a data package every this many 2 ms ticks; ``None`` without a valid recipe.

        Protocol 1 has no frequency: every tick (500 Hz). Protocol 2: ``floor(500 / f)``.
        """
        recipe = self._output_recipe
        return recipe.period_ticks if recipe is not None else None

    @property
    def is_streaming(self) -> bool:
        """True when :meth:`data_package` produces packages."""
        return self._state is SessionState.STARTED and self._compiled_outputs is not None

    @property
    def input_recipes(self) -> Mapping[int, InputRecipe]:
        """Accepted input recipes by id."""
        return MappingProxyType({rid: c.recipe for rid, c in self._inputs.items()})

    @property
    def claimed_inputs(self) -> frozenset[str]:
        """Input variables this connection controls (union of its accepted recipes)."""
        return frozenset(name for c in self._inputs.values() for name in c.recipe.names)

    @property
    def pending_error(self) -> str | None:
        """Error text owed after the last setup reply (sent as an ``M`` *after* it)."""
        return self._pending_error

    def take_pending_message(self) -> bytes | None:
        """The ERROR text-message packet for :attr:`pending_error`, clearing it; or ``None``."""
        text, self._pending_error = self._pending_error, None
        if text is None:
            return None
        return self.text_message(text, MESSAGE_SOURCE, MessageLevel.ERROR)

    # -------------------------------------------------------------------- input

    def receive_data(self, data: bytes) -> None:
        """Buffer bytes read from the socket; ``b""`` marks EOF.

        Raises:
            ProtocolError: (fatal) when more than ``max_buffer`` bytes would be pending.
            SessionStateError: bytes after EOF.
        """
        if self._dead:
            return
        if not data:
            self._eof = True
            return
        if self._eof:
            raise SessionStateError("receive_data() after EOF")
        try:
            self._buffer.feed(data)
        except ProtocolError as exc:
            self._die()
            raise ProtocolError(
                exc.message,
                reply=self.text_message(exc.message, MESSAGE_SOURCE, MessageLevel.ERROR),
                fatal=True,
            ) from None

    def next_event(self) -> Event | _Sentinel:
        """The next client packet as an event, or :data:`NEED_DATA` / :data:`CLOSED`.

        Raises:
            ProtocolError: the next packet was bad; it has been skipped unless ``fatal``.
        """
        buffer = self._buffer
        header = buffer.peek(HEADER_SIZE)
        if header is None:
            return self._end_or_need()
        size, ptype = HEADER.unpack(header)
        if size < HEADER_SIZE:
            self._die()
            raise self._error(
                f"RTDE package header announces size {size} (< {HEADER_SIZE}); "
                "cannot resynchronise",
                fatal=True,
            )
        packet = buffer.consume(size)
        if packet is None:
            return self._end_or_need()
        payload = packet[HEADER_SIZE:]
        parser = self._parsers.get(ptype)
        if parser is None:
            raise self._error(
                f"unknown RTDE package type {ptype} (0x{ptype:02x}), package skipped",
                level=MessageLevel.WARNING,
            )
        try:
            return parser(payload)
        except (ValueError, struct.error) as exc:
            name = PacketType(ptype).name
            raise self._error(f"malformed {name} package: {exc}") from None

    def _end_or_need(self) -> _Sentinel:
        if not self._eof:
            return NEED_DATA
        if self._buffer:
            self._buffer.clear()
            self._dead = True
            raise self._error("connection closed in the middle of an RTDE package", fatal=True)
        if self._state is not SessionState.CLOSED:
            self._transition(SessionTrigger.EOF)
        return CLOSED

    def _die(self) -> None:
        self._buffer.clear()
        self._dead = True
        self._eof = True

    def _error(
        self, message: str, *, level: MessageLevel = MessageLevel.ERROR, fatal: bool = False
    ) -> ProtocolError:
        return ProtocolError(
            message, reply=self.text_message(message, MESSAGE_SOURCE, level), fatal=fatal
        )

    # ------------------------------------------------------------------ parsers

    @staticmethod
    def _expect_empty(payload: bytes) -> None:
        if payload:
            raise ValueError(f"expected no payload, got {len(payload)} bytes")

    def _parse_request_protocol_version(self, payload: bytes) -> RequestProtocolVersion:
        if len(payload) != U16.size:
            raise ValueError(f"expected a 2-byte version, got {len(payload)} bytes")
        return RequestProtocolVersion(U16.unpack(payload)[0])

    def _parse_get_urcontrol_version(self, payload: bytes) -> GetUrControlVersion:
        self._expect_empty(payload)
        return GetUrControlVersion()

    def _parse_text_message(self, payload: bytes) -> TextMessage:
        if not payload:
            raise ValueError("empty text message")
        n = payload[0]
        k_at = 1 + n
        if len(payload) <= k_at:
            raise ValueError("text message truncated in the message")
        k = payload[k_at]
        level_at = k_at + 1 + k
        if len(payload) != level_at + 1:
            raise ValueError(
                f"text message length {len(payload)} does not match its fields ({level_at + 1})"
            )
        return TextMessage(
            message=payload[1:k_at].decode("utf-8", "replace"),
            source=payload[k_at + 1 : level_at].decode("utf-8", "replace"),
            level=payload[level_at],
        )

    def _parse_setup_outputs(self, payload: bytes) -> SetupOutputs:
        if self._protocol_version == 1:
            return SetupOutputs(frequency=None, names=parse_names(payload))
        if len(payload) < F64.size:
            raise ValueError("missing the 8-byte output frequency")
        (frequency,) = F64.unpack_from(payload)
        return SetupOutputs(frequency=frequency, names=parse_names(payload[F64.size :]))

    def _parse_setup_inputs(self, payload: bytes) -> SetupInputs:
        return SetupInputs(names=parse_names(payload))

    def _parse_start(self, payload: bytes) -> Start:
        self._expect_empty(payload)
        return Start()

    def _parse_pause(self, payload: bytes) -> Pause:
        self._expect_empty(payload)
        return Pause()

    def _parse_data_package(self, payload: bytes) -> InputData:
        if not payload:
            raise ValueError("missing the input recipe id")
        recipe_id = payload[0]
        compiled = self._inputs.get(recipe_id)
        if compiled is None:
            raise ValueError(f"unknown input recipe id {recipe_id}")
        size = compiled.struct.size
        if len(payload) - 1 < size:
            raise ValueError(
                f"input recipe {recipe_id} needs {size} bytes of values, got {len(payload) - 1}"
            )
        # Longer than the recipe: apply the recipe's fields and ignore the rest. ur_rtde 1.6.5's
        # getForwardKinematics(q, tcp) sends 100 value bytes under its 52-byte recipe 6, and the
        # real controller serves it, so extra bytes cannot be an error here.
        return InputData(recipe_id=recipe_id, values=compiled.decode(payload[1 : 1 + size]))

    # ------------------------------------------------------------------ replies

    def accept_protocol_version(self, version: int) -> bytes:
        """Reply to ``V``; accepting 1 or 2 switches the codec from the next packet on.

        Reply: ``00 04 56 | u8 accepted`` (1 accepted, 0 refused; a refusal changes nothing).
        """
        accepted = version in SUPPORTED_PROTOCOL_VERSIONS
        if accepted:
            self._protocol_version = version
        return frame(PacketType.REQUEST_PROTOCOL_VERSION, U8.pack(int(accepted)))

    def controller_version(self, major: int, minor: int, bugfix: int, build: int) -> bytes:
        """Reply to ``v``: ``00 13 76 | u32 major | u32 minor | u32 bugfix | u32 build``."""
        return frame(PacketType.GET_URCONTROL_VERSION, UR_VERSION.pack(major, minor, bugfix, build))

    def _available(self, f: RtdeField | None) -> bool:
        return f is not None and f.available(self._software_version)

    def setup_outputs_reply(
        self,
        names: Sequence[str],
        frequency: float | None,
        in_use: Collection[str] = (),
    ) -> bytes:
        """Resolve and store the output recipe (replacing the previous one); reply to ``O``.

        Reply::

            v1: size 4F | "TYPE,TYPE,..."
            v2: size 4F | u8 output recipe id (1, or 0 if invalid) | "TYPE,TYPE,..."

        Unknown names answer ``NOT_FOUND``, names in ``in_use`` answer ``IN_USE``; either
        makes the recipe invalid. In protocol 2 a frequency outside (0, 500] Hz also does,
        and leaves an explanation in :attr:`pending_error`.
        """
        self._pending_error = None
        types: list[str] = []
        fields: list[RtdeField] = []
        for name in names:
            f = OUTPUT_FIELDS.get(name)
            if not self._available(f):
                types.append(NOT_FOUND)
            elif name in in_use:
                types.append(IN_USE)
            else:
                assert f is not None
                types.append(f.rtde_type)
                fields.append(f)
        valid = bool(names) and len(fields) == len(names)
        cycle = CONTROLLER_HZ // self._hz  # emulator ticks per controller cycle
        period: int | None = cycle
        if frequency is not None:
            if not (0.0 < frequency <= self._hz):  # also rejects NaN
                valid = False
                self._pending_error = (
                    f"output frequency {frequency!r} Hz is outside (0, {self._hz}] Hz; "
                    "output recipe rejected"
                )
            else:
                ratio = self._hz / frequency  # inf for subnormal frequencies
                ticks = math.floor(ratio + 1e-9) if math.isfinite(ratio) else MAX_PERIOD_TICKS
                period = max(cycle, min(ticks * cycle, MAX_PERIOD_TICKS))
        compiled: CompiledOutputs | None = None
        if valid:
            compiled = compiled_outputs_for(tuple(f.name for f in fields))
            if len(compiled.prefix_v2) + compiled.struct.size > MAX_PACKET_SIZE:
                valid, compiled = False, None
                self._pending_error = "output recipe too large for one RTDE package"
        recipe_id = OUTPUT_RECIPE_ID if valid else 0
        self._output_recipe = OutputRecipe(
            recipe_id=recipe_id,
            names=tuple(names),
            types=tuple(types),
            frequency=frequency,
            period_ticks=period if valid else None,
        )
        self._compiled_outputs = compiled
        body = ",".join(types).encode("ascii")
        if self._protocol_version >= 2:
            body = U8.pack(recipe_id) + body
        return frame(PacketType.CONTROL_PACKAGE_SETUP_OUTPUTS, body)

    def setup_inputs_reply(self, names: Sequence[str], in_use: Collection[str]) -> bytes:
        """Resolve and store an input recipe; reply to ``I`` (same layout in v1 and v2)::

            size 49 | u8 input recipe id (1, 2, 3 ... or 0 if invalid) | "TYPE,TYPE,..."

        ``NOT_FOUND`` for unknown or output-only names, ``IN_USE`` for names in ``in_use``
        (variables other connections control). A failed request consumes no id.
        """
        self._pending_error = None
        types: list[str] = []
        ok = bool(names)
        for name in names:
            f = INPUT_FIELDS.get(name)
            if not self._available(f):
                types.append(NOT_FOUND)
                ok = False
            elif name in in_use:
                types.append(IN_USE)
                ok = False
            else:
                assert f is not None
                types.append(f.rtde_type)
        if ok and self._next_input_id > MAX_INPUT_RECIPES:
            ok = False
            self._pending_error = f"more than {MAX_INPUT_RECIPES} input recipes requested"
        recipe_id = 0
        if ok:
            recipe_id = self._next_input_id
            self._next_input_id += 1
            recipe = InputRecipe(recipe_id=recipe_id, names=tuple(names), types=tuple(types))
            self._inputs[recipe_id] = CompiledInputs(recipe)
        body = U8.pack(recipe_id) + ",".join(types).encode("ascii")
        return frame(PacketType.CONTROL_PACKAGE_SETUP_INPUTS, body)

    def start_reply(self) -> bytes:
        """Reply to ``S``: ``00 04 53 | u8 accepted``; accepted only with a valid output recipe.

        Raises:
            SessionStateError: the connection is closed.
        """
        accepted = self._compiled_outputs is not None
        self._transition(
            SessionTrigger.START_ACCEPTED if accepted else SessionTrigger.START_REFUSED
        )
        return frame(PacketType.CONTROL_PACKAGE_START, U8.pack(int(accepted)))

    def pause_reply(self) -> bytes:
        """Reply to ``P``: ``00 04 50 01`` (always accepted); output packages stop.

        Raises:
            SessionStateError: the connection is closed.
        """
        self._transition(SessionTrigger.PAUSE)
        return frame(PacketType.CONTROL_PACKAGE_PAUSE, U8.pack(1))

    def text_message(self, message: str, source: str, level: int) -> bytes:
        """A server-to-client ``M`` in the current protocol version::

        v1: size 4D | u8 level | message (to end of package)
        v2: size 4D | u8 N | message (N <= 255) | u8 K | source (K <= 255) | u8 level
        """
        if self._protocol_version == 1:
            body = U8.pack(level) + clip_text(message, MAX_PACKET_SIZE - HEADER_SIZE - 1)
        else:
            msg = clip_text(message, 0xFF)
            src = clip_text(source, 0xFF)
            body = U8.pack(len(msg)) + msg + U8.pack(len(src)) + src + U8.pack(level)
        return frame(PacketType.TEXT_MESSAGE, body)

    def data_package(self, state: RobotState) -> bytes | None:
        """The output package for ``state``, or ``None`` when not streaming::

            v1: size 55 | values in recipe order
            v2: size 55 | u8 output recipe id | values in recipe order

        Values the state holds out of their wire range (an INT32 register beyond 2**31,
        a float in an integer field) are clamped/converted rather than raising.
        """
        compiled = self._compiled_outputs
        if compiled is None or self._state is not SessionState.STARTED:
            return None
        prefix = compiled.prefix_v2 if self._protocol_version >= 2 else compiled.prefix_v1
        return prefix + compiled.body(state)

    # ------------------------------------------------------------------ session

    def _transition(self, trigger: SessionTrigger) -> None:
        new = SESSION_TRANSITIONS.get((self._state, trigger))
        if new is None:
            raise SessionStateError(f"{trigger.value!r} is illegal in state {self._state.value!r}")
        self._state = new
