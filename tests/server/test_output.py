"""server/output.py: the process's own writes never block, whoever reads its output."""

from __future__ import annotations

import io
import os
import re
import threading

from rtde_emu.server.output import PumpedStream


def _pipe() -> tuple[io.TextIOWrapper, io.BufferedReader]:
    r, w = os.pipe()
    return open(w, "w", encoding="utf-8"), open(r, "rb")  # noqa: SIM115 - closed by the test


def test_writes_return_while_nobody_reads_and_the_drop_is_told_once_someone_does() -> None:
    writer, reader = _pipe()
    stream = PumpedStream(writer, "test", limit=200_000)
    line = "x" * 99 + "\n"

    def flood() -> None:
        for _ in range(50_000):  # 5 MB: the pipe holds 64 KB
            stream.write(line)

    t = threading.Thread(target=flood, daemon=True)
    t.start()
    t.join(30.0)
    assert not t.is_alive(), "a write blocked on the unread pipe"
    got = bytearray()
    reading = threading.Thread(target=lambda: _read_all(reader, got), daemon=True)
    reading.start()  # someone reads at last
    assert stream.drain(10.0)
    stream.write("the last line\n")
    assert stream.drain(10.0)
    writer.close()
    reading.join(10.0)
    text = got.decode()
    assert text.endswith("the last line\n")
    notes = re.findall(r"rtde-emu: (\d+) characters of output dropped here", text)
    assert notes, "the drop was not told"
    dropped = sum(int(n) for n in notes)
    kept = text.count(line)
    assert kept * len(line) + dropped == 50_000 * len(line)  # every character: out or told
    reader.close()


def _read_all(reader: io.BufferedReader, into: bytearray) -> None:
    while chunk := os.read(reader.fileno(), 1 << 16):
        into.extend(chunk)


def test_a_reader_that_reads_gets_everything_in_order() -> None:
    writer, reader = _pipe()
    stream = PumpedStream(writer, "test")
    lines = [f"line {i}\n" for i in range(20_000)]
    got = bytearray()
    reading = threading.Thread(target=lambda: _read_all(reader, got), daemon=True)
    reading.start()
    assert stream.isatty() is False  # the real stream's answer
    for s in lines:
        stream.write(s)
    assert stream.drain(10.0)
    writer.close()
    reading.join(10.0)
    assert got.decode() == "".join(lines)
    reader.close()
