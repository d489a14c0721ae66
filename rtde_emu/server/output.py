"""The process's own output never holds the robot: stdout and stderr through writer threads.

Theory of operation
-------------------
The emulator writes its events (``server/events.py``), the Python log (textmsg, runtime
exceptions, connections) and its warnings from the asyncio loop thread and from others. A
write to a terminal paused with Ctrl-S, or to a pipe nobody reads (a parent that started the
emulator with ``stdout=PIPE`` and never reads it), blocks once the pipe's buffer is full; the
loop would then stop answering every port (the dashboard, the script ports, RTDE's requests)
while the tick went on in its own thread. :func:`install` puts a :class:`PumpedStream` in
place of ``sys.stdout`` and ``sys.stderr``:

* A write appends the text to the stream's pending text and returns at once.
* One daemon thread per stream writes the pending text to the real stream and flushes it; it is
  the only thread that may block there.
* Pending text is bounded (``MAX_PENDING`` characters): beyond it, writes are dropped and
  counted, and the next text that goes out starts with a line saying how much was dropped
  (nothing the process wrote vanishes without a word once someone reads again).
* At exit the pending text is written for up to ``EXIT_DRAIN_S``, so the last words of a
  process that stops (an error, the shutdown summary) still appear.

What a reader sees is what the process wrote, in order, whole lines unless a drop cut in.
"""

from __future__ import annotations

import atexit
import sys
import threading
import time
from typing import Any, TextIO

MAX_PENDING = 1 << 20
"""Characters a stream holds for a reader that does not read (about 10,000 log lines)."""
EXIT_DRAIN_S = 1.0


class PumpedStream:
    """A text stream whose writes never block: a writer thread does them (module docstring).

    Anything else (``isatty``, ``fileno``, ``encoding`` ...) is the real stream's."""

    def __init__(self, real: TextIO, name: str, limit: int = MAX_PENDING) -> None:
        self._real = real
        self._limit = limit
        self._cv = threading.Condition()
        self._chunks: list[str] = []
        self._pending = 0
        self._dropped = 0
        self._busy = False
        self._thread = threading.Thread(target=self._run, name=f"output-{name}", daemon=True)
        self._thread.start()

    def write(self, text: str) -> int:
        if not text:
            return 0
        with self._cv:
            if self._pending + len(text) > self._limit:
                self._dropped += len(text)
            else:
                self._chunks.append(text)
                self._pending += len(text)
            self._cv.notify_all()  # the writer, and any drain() waiting
        return len(text)

    def writelines(self, lines: Any) -> None:
        # here, not the real stream's (``__getattr__``): that one would block
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        """Returns at once: the writer flushes the real stream after each batch."""

    def drain(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds until everything written so far is out; whether it is."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while self._chunks or self._dropped or self._busy:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return False
                self._cv.wait(left)
        return True

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._chunks and not self._dropped:
                    self._cv.wait()
                chunks, self._chunks, self._pending = self._chunks, [], 0
                dropped, self._dropped = self._dropped, 0
                self._busy = True
            text = "".join(chunks)
            if dropped:
                text = (
                    f"rtde-emu: {dropped} characters of output dropped here: nobody read "
                    f"them while more than {self._limit} waited\n{text}"
                )
            try:
                self._real.write(text)
                self._real.flush()
            except (OSError, ValueError):  # closed or broken: the reader is gone
                pass
            with self._cv:
                self._busy = False
                self._cv.notify_all()


def install() -> None:
    """Put ``sys.stdout`` and ``sys.stderr`` behind writer threads (once per process)."""
    streams: list[PumpedStream] = []
    for name in ("stdout", "stderr"):
        current = getattr(sys, name)
        if current is None or isinstance(current, PumpedStream):
            continue
        pumped = PumpedStream(current, name)
        setattr(sys, name, pumped)
        streams.append(pumped)

    def drain() -> None:
        deadline = time.monotonic() + EXIT_DRAIN_S
        for s in streams:
            s.drain(max(0.0, deadline - time.monotonic()))

    if streams:
        atexit.register(drain)


__all__ = ["EXIT_DRAIN_S", "MAX_PENDING", "PumpedStream", "install"]
