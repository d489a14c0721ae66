"""Port 30003: the realtime interface, a thin adapter over ``protocol.realtime``.

Streams the 1220-byte 5.x state message at 500 Hz, each message in one write, and accepts
URScript text (in local control refused: the controller reports C210 on the primary
interface, as for 30001 and 30002; this port has no message channel). The stream is served
from the tick thread (server/base.py, streams); a tick's message is encoded once, however
many realtime clients there are. Clients that only send
scripts and never read (URBasic, ur_rtde) fill their receive buffer; from then on their frames
are dropped, and they are never disconnected for it.

*The first message waits ``FIRST_FRAME_TICKS``* (0.1 s) after connect. Many clients connect,
send a script and close at once, without reading. Had the emulator streamed already, such a
client closes with unread data in its receive buffer, its kernel answers with a reset, and the
reset can discard the script before the emulator has read it: the program would vanish
without a word. A client that closes before anything was sent closes cleanly (FIN), and the
script is read and run. The real controller starts streaming at once; 0.1 s is within what a
client sees as network delay, and no client waits less for its first message.
"""

from __future__ import annotations

from rtde_emu import versions
from rtde_emu.controller.policy import Entry
from rtde_emu.protocol import realtime
from rtde_emu.server.base import StreamConnection
from rtde_emu.server.script_port import ScriptIntakeMixin
from rtde_emu.state import RobotState

FIRST_FRAME_TICKS = 50
"""Ticks between connect and the first message (see the module docstring)."""

_last: tuple[RobotState | None, int, bytes] = (None, 0, b"")


def encode_once(state: RobotState, length: int = realtime.MESSAGE_SIZE) -> bytes:
    """The realtime message of ``state``, encoded once per state (tick thread only)."""
    global _last
    if _last[0] is not state or _last[1] != length:
        _last = (state, length, realtime.encode(state, length))
    return _last[2]


class RealtimeConnection(ScriptIntakeMixin, StreamConnection):
    name = "realtime"
    entry = Entry.REALTIME  # refused in local control; C210 goes to the 30001 clients

    def on_connect(self) -> None:
        version = self.controller.software_version
        # a CB3 streams at its 125 Hz cycle, each version its message length (versions.py)
        self._every = 500 // versions.controller_hz(version)
        self._length = versions.realtime_length(version)
        self._first_step = self.controller.snapshot().step + FIRST_FRAME_TICKS
        self.hub.subscribe(self)

    def on_snapshot(self, state: RobotState) -> None:
        if state.step < self._first_step or state.step % self._every:
            return
        with self.lock:
            if not self.ready_for_frame():
                self.dropped += 1
                return
            self.send_frame(encode_once(state, self._length))
