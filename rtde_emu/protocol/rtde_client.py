"""Client side of the RTDE codec, for tests and fake clients.

:func:`encode_client_event` writes an event as a UR client sends it, :func:`iter_packets`
splits a byte string into packets and :func:`unpack_data_package` decodes a data package as a
client does.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from rtde_emu.protocol.rtde_fields import INPUT_FIELDS, RTDE_TYPES
from rtde_emu.protocol.rtde_packets import (
    CONTROLLER_HZ,
    F64,
    HEADER,
    HEADER_SIZE,
    U8,
    U16,
    Event,
    GetUrControlVersion,
    InputData,
    PacketType,
    Pause,
    RequestProtocolVersion,
    SetupInputs,
    SetupOutputs,
    Start,
    TextMessage,
    frame,
)
from rtde_emu.protocol.rtde_recipes import struct_for

__all__ = ["encode_client_event", "iter_packets", "unpack_data_package"]


# ------------------------------------------------------- client-side helpers
# Used by tests and by fake clients (benchmarks, server tests); the server never calls them.


def encode_client_event(event: Event, protocol_version: int = 2) -> bytes:
    """Serialise a client-to-server event exactly as a UR client would send it.

    ``InputData`` values are packed in dict order with the catalogue types of their names.

    Raises:
        ValueError: a field the catalogue does not know, or a text longer than 255 bytes.
    """
    if isinstance(event, RequestProtocolVersion):
        return frame(PacketType.REQUEST_PROTOCOL_VERSION, U16.pack(event.version))
    if isinstance(event, GetUrControlVersion):
        return frame(PacketType.GET_URCONTROL_VERSION, b"")
    if isinstance(event, TextMessage):
        msg = event.message.encode("utf-8")
        src = event.source.encode("utf-8")
        if len(msg) > 0xFF or len(src) > 0xFF:
            raise ValueError("text message or source longer than 255 bytes")
        body = U8.pack(len(msg)) + msg + U8.pack(len(src)) + src + U8.pack(event.level)
        return frame(PacketType.TEXT_MESSAGE, body)
    if isinstance(event, SetupOutputs):
        names = ",".join(event.names).encode("ascii")
        if protocol_version >= 2:
            frequency = float(CONTROLLER_HZ) if event.frequency is None else event.frequency
            names = F64.pack(frequency) + names
        return frame(PacketType.CONTROL_PACKAGE_SETUP_OUTPUTS, names)
    if isinstance(event, SetupInputs):
        return frame(PacketType.CONTROL_PACKAGE_SETUP_INPUTS, ",".join(event.names).encode())
    if isinstance(event, Start):
        return frame(PacketType.CONTROL_PACKAGE_START, b"")
    if isinstance(event, Pause):
        return frame(PacketType.CONTROL_PACKAGE_PAUSE, b"")
    if isinstance(event, InputData):
        types = []
        flat: list[object] = []
        for name, value in event.values.items():
            f = INPUT_FIELDS.get(name)
            if f is None:
                raise ValueError(f"unknown RTDE input {name!r}")
            types.append(f.rtde_type)
            if f.count == 1:
                flat.append(value)
            else:
                flat.extend(value)  # type: ignore[arg-type]
        body = U8.pack(event.recipe_id) + struct_for(types).pack(*flat)
        return frame(PacketType.DATA_PACKAGE, body)
    raise TypeError(f"not a client event: {event!r}")


def iter_packets(data: bytes) -> Iterator[tuple[int, bytes]]:
    """Split a byte string of whole RTDE packets into ``(type, payload)`` pairs.

    Raises:
        ValueError: a header with size < 3 or a truncated last packet.
    """
    offset = 0
    while offset < len(data):
        if len(data) - offset < HEADER_SIZE:
            raise ValueError("truncated RTDE header")
        size, ptype = HEADER.unpack_from(data, offset)
        if size < HEADER_SIZE or offset + size > len(data):
            raise ValueError(f"bad or truncated RTDE package at offset {offset}")
        yield ptype, data[offset + HEADER_SIZE : offset + size]
        offset += size


def unpack_data_package(
    payload: bytes, types: Sequence[str], protocol_version: int
) -> tuple[int | None, list[object]]:
    """Decode a server data package payload as a client does: ``(recipe_id, values)``.

    ``recipe_id`` is ``None`` in protocol 1 (no id byte); vectors come back as tuples.
    """
    recipe_id: int | None = None
    if protocol_version >= 2:
        recipe_id, payload = payload[0], payload[1:]
    flat = struct_for(types).unpack(payload)
    values: list[object] = []
    offset = 0
    for t in types:
        count = RTDE_TYPES[t].count
        values.append(flat[offset] if count == 1 else flat[offset : offset + count])
        offset += count
    return recipe_id, values
