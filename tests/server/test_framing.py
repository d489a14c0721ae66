"""The framing of the HTTP process's bridge and the render worker's pipes."""

from __future__ import annotations

import asyncio
import io
import struct

import pytest

from rtde_emu.server import framing

LIMITS = {"max_header": 1024, "max_payload": 1024}


def test_a_message_is_length_header_then_payload_bytes() -> None:
    raw = framing.encode({"op": "qpos", "id": 7}, b"\x00\x01\x02")
    head = b'{"op":"qpos","id":7,"n":3}'
    assert raw == struct.pack(">I", len(head)) + head + b"\x00\x01\x02"


class _Trickle(io.RawIOBase):
    """A pipe that hands out one byte per read, as a slow writer does."""

    def __init__(self, data: bytes) -> None:
        self._data = data

    def readable(self) -> bool:
        return True

    def read(self, n: int = -1) -> bytes:
        out, self._data = self._data[:1], self._data[1:]
        return out


def test_blocking_reader_takes_messages_in_order_even_a_byte_at_a_time() -> None:
    data = framing.encode({"a": 1}, b"frame") + framing.encode({"b": [1, 2]}) + b"\x00"
    stream = _Trickle(data)
    assert framing.read_blocking(stream, **LIMITS) == ({"a": 1, "n": 5}, b"frame")  # type: ignore[arg-type]
    assert framing.read_blocking(stream, **LIMITS) == ({"b": [1, 2], "n": 0}, b"")  # type: ignore[arg-type]
    with pytest.raises(EOFError):  # a message cut short
        framing.read_blocking(stream, **LIMITS)  # type: ignore[arg-type]


def test_async_reader_round_trip_and_limits() -> None:
    async def main() -> None:
        reader = asyncio.StreamReader()
        reader.feed_data(framing.encode({"id": 1}, b"x" * 10) + framing.encode({"id": 2}, b"y"))
        assert await framing.read(reader, **LIMITS) == ({"id": 1, "n": 10}, b"x" * 10)
        with pytest.raises(ValueError, match="payload too large"):
            await framing.read(
                reader, max_header=1024, max_payload=0
            )  # refused before its payload is read
        huge = asyncio.StreamReader()
        huge.feed_data(struct.pack(">I", 1025))
        with pytest.raises(ValueError, match="header too large"):
            await framing.read(huge, **LIMITS)

    asyncio.run(main())
