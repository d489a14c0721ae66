"""Port 30004: RTDE, a thin adapter over ``protocol.rtde``.

Each connection owns one sans-IO :class:`RtdeConnection`. Setup requests are answered at once
(clients time out after 1 s); input packages go to the controller for the next tick. Once
started, the connection is a stream (server/base.py): in the tick thread, every snapshot whose
step falls on the recipe's period is encoded (once per distinct recipe and tick, shared by the
connections that use it: protocol/rtde_recipes.py) and written in one piece. The codec is used from
two threads, so both hold the connection's lock. A peer that stops reading loses frames, and
is disconnected after ``STALL_LIMIT_S`` of not reading, like the real controller when its send
buffer overflows.
"""

from __future__ import annotations

import logging
import threading

from rtde_emu.protocol import rtde
from rtde_emu.protocol.errors import ProtocolError
from rtde_emu.protocol.rtde_fields import INPUT_FIELDS
from rtde_emu.server.base import Hub, StreamConnection
from rtde_emu.server.intake import PacedReader
from rtde_emu.state import RobotState

log = logging.getLogger(__name__)

STALL_LIMIT_S = 5.0
REPLY_BACKLOG_LIMIT = 64 * 1024
"""Bytes of replies a peer may leave unread before its further requests wait."""


class RtdeServerConnection(PacedReader, StreamConnection):
    name = "rtde"

    def __init__(self, hub: Hub) -> None:
        super().__init__(hub)
        self.codec = rtde.RtdeConnection(software_version=self.controller.software_version[:3])
        self._paused_since: int | None = None
        self._inputs: dict[str, object] | None = None  # input values not yet applied
        self._inputs_lock = threading.Lock()

    def data_received(self, data: bytes) -> None:
        with self.lock:
            try:
                self.codec.receive_data(data)
            except ProtocolError as exc:
                self._fail(exc)
                return
        self.pump()

    # paced reading (server/intake.py): the lock is taken per package, not per read, so the
    # tick thread's frame for this connection never waits behind a long read
    def _held(self) -> bool:
        # the peer does not read its replies: stop reading its requests until it does
        if len(self._backlog) > REPLY_BACKLOG_LIMIT:
            self.hub.loop.call_later(0.01, self.pump)
            return True
        return False

    def _handle_one(self) -> bool:
        with self.lock:
            if self.closed or self.gone:
                return False
            try:
                event = self.codec.next_event()
            except ProtocolError as exc:
                self._fail(exc)
                return not exc.fatal
            if event is rtde.NEED_DATA or event is rtde.CLOSED:
                return False
            self._handle(event)
            return True

    def _queue_inputs(self, values: dict[str, object]) -> None:
        """Input packages are applied at the next tick, several of them merged into one (the
        last value of each field wins, as it would have, applied one by one before the same
        tick): a client that floods inputs costs the tick one update, not thousands."""
        with self._inputs_lock:
            if self._inputs is not None:
                self._inputs.update(values)
                return
            self._inputs = dict(values)
        self.controller.submit(self._apply_inputs)

    def _apply_inputs(self) -> None:
        """Tick thread, in the controller's inbox."""
        with self._inputs_lock:
            values, self._inputs = self._inputs, None
        if values:
            self.controller.apply_rtde_inputs(values)  # queued behind us: runs in this tick

    def eof_received(self) -> bool | None:
        return None  # close our side too

    def _reply(self, data: bytes) -> None:
        self._send_locked(data, droppable=False)  # the lock is held (data_received)

    def _fail(self, exc: ProtocolError) -> None:
        log.info("%s rtde: %s", self.peer, exc.message)
        if exc.reply:
            self._reply(exc.reply)
        if exc.fatal:
            self.gone = True  # nothing more is read or written
            self.hub.loop.call_soon(self.close)  # close() takes the lock

    def _handle(self, event: object) -> None:
        codec = self.codec
        if isinstance(event, rtde.InputData):
            self._queue_inputs(event.values)
        elif isinstance(event, rtde.RequestProtocolVersion):
            self._reply(codec.accept_protocol_version(event.version))
        elif isinstance(event, rtde.GetUrControlVersion):
            self._reply(codec.controller_version(*self.controller.software_version))
        elif isinstance(event, rtde.SetupOutputs):
            self._reply(codec.setup_outputs_reply(event.names, event.frequency))
            self._send_pending()
        elif isinstance(event, rtde.SetupInputs):
            valid = [n for n in event.names if n in INPUT_FIELDS]
            in_use = self.controller.claims.claim(self, valid)
            self._reply(codec.setup_inputs_reply(event.names, in_use))
            self._send_pending()
        elif isinstance(event, rtde.Start):
            self._reply(codec.start_reply())
            if codec.is_streaming:
                self._paused_since = None
                self.hub.subscribe(self)
        elif isinstance(event, rtde.Pause):
            self.hub.unsubscribe(self)
            self._reply(codec.pause_reply())
        elif isinstance(event, rtde.TextMessage):
            log.info(
                "%s rtde client message (level %d, %s): %s",
                self.peer,
                event.level,
                event.source,
                event.message,
            )

    def _send_pending(self) -> None:
        msg = self.codec.take_pending_message()
        if msg:
            self._reply(msg)

    def on_snapshot(self, state: RobotState) -> None:
        """Tick thread: the data package of this tick, if the recipe's period says so."""
        if state.step < self.hub.rtde_stall_until:
            return  # injected stall (dashboard "emu delay rtde")
        with self.lock:
            # read each time: an O request while streaming may change the rate
            if state.step % (self.codec.output_period_ticks or 1):
                return
            if not self.ready_for_frame():
                self.dropped += 1
                if self._paused_since is None:
                    self._paused_since = state.step
                elif (state.step - self._paused_since) * 0.002 > STALL_LIMIT_S:
                    log.warning("%s rtde: client stopped reading, closing", self.peer)
                    self.hub.unsubscribe(self)
                    self.hub.loop.call_soon_threadsafe(self.close)
                return
            self._paused_since = None
            packet = self.codec.data_package(state)
            if packet is not None:
                self.send_frame(packet)

    def on_disconnect(self) -> None:
        self.controller.claims.release(self)
