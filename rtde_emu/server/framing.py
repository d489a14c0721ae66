"""The framing between the emulator, its HTTP process and the render worker.

One message is a 4-byte big-endian length, a JSON header of that length, then ``header["n"]``
bytes of payload (a frame, the arm's ``qpos``), so binary data never goes through JSON. The
bridge (server/http_process.py, over a socketpair) and the render worker's pipes
(server/camera.py) both speak it; the readers refuse a header or a payload over the limits
the caller gives (each channel has its own) before they read it.
"""

from __future__ import annotations

import json
import struct
from typing import TYPE_CHECKING, Any, BinaryIO

if TYPE_CHECKING:  # the HTTP process's bridge reads with asyncio; the render worker does not
    import asyncio

_HEAD = struct.Struct(">I")


def encode(header: dict[str, Any], payload: bytes = b"") -> bytes:
    head = json.dumps({**header, "n": len(payload)}, separators=(",", ":")).encode()
    return _HEAD.pack(len(head)) + head + payload


def _checked(size: int, limit: int, what: str) -> int:
    if size > limit:
        raise ValueError(f"message {what} too large ({size} > {limit} bytes)")
    return size


async def read(
    reader: asyncio.StreamReader, *, max_header: int, max_payload: int
) -> tuple[dict[str, Any], bytes]:
    """One message from an asyncio stream."""
    (size,) = _HEAD.unpack(await reader.readexactly(_HEAD.size))
    header = json.loads(await reader.readexactly(_checked(size, max_header, "header")))
    n = _checked(int(header.get("n", 0)), max_payload, "payload")
    return header, (await reader.readexactly(n) if n else b"")


def _exactly(stream: BinaryIO, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            raise EOFError("end of stream")
        data += chunk
    return data


def read_blocking(
    stream: BinaryIO, *, max_header: int, max_payload: int
) -> tuple[dict[str, Any], bytes]:
    """One message from a blocking binary stream (a pipe)."""
    (size,) = _HEAD.unpack(_exactly(stream, _HEAD.size))
    header = json.loads(_exactly(stream, _checked(size, max_header, "header")))
    n = _checked(int(header.get("n", 0)), max_payload, "payload")
    return header, _exactly(stream, n) if n else b""


def write_blocking(stream: BinaryIO, header: dict[str, Any], payload: bytes = b"") -> None:
    stream.write(encode(header, payload))
    stream.flush()
