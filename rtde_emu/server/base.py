"""Listeners, the connection base classes and the snapshot fan-out hub.

Theory of operation
-------------------
All sockets live in one asyncio loop (the app's main thread); the controller ticks in its own
thread. After every tick the tick thread calls :meth:`Hub.on_tick`, which serves two kinds of
subscribers:

* **Streams** (:class:`StreamConnection`: RTDE, realtime 30003/30013) are served *in the tick
  thread*, right after the tick: each encodes the snapshot and writes it straight to its
  socket (a non-blocking ``send`` on the socket's descriptor, see :func:`send_nowait`). No
  thread hop, no wake-up
  of the event loop, and the stream keeps the tick thread's timing and priority. A stream
  owns its socket's write side: every byte it sends, replies included, goes through its
  :meth:`StreamConnection.write`, under its lock, so frames never interleave or split. A peer
  that does not read leaves a remainder in the connection's small pending buffer; new frames
  are dropped (counted) until the peer has taken the remainder. A peer that is gone (reset,
  broken pipe) stops the stream at the first failed write; nothing is written to it again.
* **Loop subscribers** (primary/secondary at 10 Hz, anything that needs the event loop) get
  the snapshots in the loop thread: ``on_tick`` appends the snapshot to a deque and wakes the
  loop at most once per batch; :meth:`Hub._drain` hands each queued snapshot, in order, to
  every loop subscriber. A drain handles only what was queued when it started, so a slow
  subscriber can never keep the loop from everything else.

With no subscriber of a kind, ``on_tick`` does no work for it: a robot nobody watches never
wakes the event loop (robot messages still reach the log: they wake it when there are some).

A stream never blocks the tick or other clients. An RTDE peer that stays unread too long is
disconnected, as the real controller does when its send buffer overflows; a realtime (30003)
peer is never disconnected for not reading (URBasic and ur_rtde send scripts there and never
read).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import ctypes
import errno
import logging
import os
import socket
import threading
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any, Protocol

from rtde_emu.controller.controller import Controller
from rtde_emu.protocol.errors import ProtocolError
from rtde_emu.server.intake import PacedReader
from rtde_emu.server.worker import DaemonWorker
from rtde_emu.state import MessageKind, RobotState

log = logging.getLogger(__name__)
script_log = logging.getLogger("rtde_emu.robot")

WRITE_HIGH_WATER = 64 * 1024
LISTEN_BACKLOG = 512  # connections the kernel holds for accept: a burst of 1,000 is not dropped
MAX_QUEUED = 32  # requests of one request/reply connection waiting for their answers
STREAM_SEND_BUFFER = 256 * 1024  # bytes; Linux doubles it for its bookkeeping
MAX_STREAM_BACKOFF = 16
"""Most ticks a stream waits before trying a peer whose buffer was full again (32 ms).

A peer that does not read (ISCoin's 30003 connection, a storm of idle clients) would cost a
failed send every tick, about 10 us of the tick thread each; tried 1, 2, 4 ... 16 ticks apart
it costs a sixteenth of that. A peer that starts reading again gets the frames in its
buffer at once (about 0.4 s of them) and the new ones within 32 ms."""


class PortInUse(Exception):
    def __init__(self, host: str, port: int) -> None:
        super().__init__(f"port {port} on {host} is already in use")
        self.host = host
        self.port = port


def _libc_send() -> Callable[[int, bytes], int] | None:
    """libc ``send`` called *with the GIL held* (ctypes.PyDLL), or None where unavailable.

    A stream's send never blocks (``MSG_DONTWAIT``), it takes microseconds, and the tick thread
    makes twenty of them per tick for twenty clients. Python's own ``os.write``/``socket.send``
    release the GIL around the system call; each release lets another thread take the GIL,
    and the tick thread then waits up to a switch interval to get it back: a fan-out that
    should take a quarter of a millisecond stretched to several. Holding the GIL through the
    few microseconds of a non-blocking send keeps the fan-out in one piece.
    """
    try:
        libc = ctypes.PyDLL(None, use_errno=True)
        fn = libc.send
    except (OSError, AttributeError):
        return None
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_int)
    fn.restype = ctypes.c_ssize_t
    flags = getattr(socket, "MSG_DONTWAIT", 0) | getattr(socket, "MSG_NOSIGNAL", 0)

    def send(fd: int, data: bytes) -> int:
        n = fn(fd, data, len(data), flags)
        if n >= 0:
            return int(n)
        err = ctypes.get_errno()
        if err in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINTR):
            return 0
        raise OSError(err, os.strerror(err))

    return send


def _os_write(fd: int, data: bytes) -> int:
    try:
        return os.write(fd, data)
    except (BlockingIOError, InterruptedError):
        return 0


send_nowait: Callable[[int, bytes], int] = _libc_send() or _os_write
"""Send ``data`` on a non-blocking socket: bytes sent (0 if it would block); OSError when the
peer is gone."""


class Subscriber(Protocol):
    def on_snapshot(self, state: RobotState) -> None: ...


@dataclass(frozen=True, slots=True)
class CellMember:
    """One arm of a cell as the other arms' ``/world`` lists it."""

    name: str
    host: str
    pos: tuple[float, float, float]
    yaw: float
    controller: Controller


class Hub:
    """Shared by all servers of one robot: the controller and the snapshot fan-out."""

    def __init__(self, controller: Controller, loop: asyncio.AbstractEventLoop) -> None:
        self.controller = controller
        self.loop = loop
        self._subs: tuple[tuple[Subscriber, int], ...] = ()  # loop thread: (sub, every)
        self._streams: tuple[StreamConnection, ...] = ()  # served in the tick thread
        self._subs_lock = threading.Lock()
        # (snapshot, had new robot messages) for the loop thread
        self._pending: collections.deque[tuple[RobotState, bool]] = collections.deque(maxlen=500)
        self._scheduled = False
        self.connections: set[BaseConnection] = set()
        # called with (connection, True) when a client connects, (connection, False) when gone
        self.connection_listeners: list[Callable[[BaseConnection, bool], None]] = []
        self._logged_seq = 0
        # one worker: programs compile off the loop thread and start in the order they arrived
        self.script_worker = DaemonWorker("rtde-emu-script")  # never delays the exit
        self.rtde_stall_until = 0  # fault injection: no RTDE packages before this step
        # the arms of this robot's cell (app.serve_cell): for /world; None for a lone robot
        self.cell: list[CellMember] | None = None
        self.user_role = "NONE"  # CB3 dashboard setUserRole/getUserRole
        self.shutdown_requested: Callable[[], None] | None = None

    def connection_opened(self, conn: BaseConnection) -> None:
        if conn not in self.connections:
            self.connections.add(conn)
            for listener in self.connection_listeners:
                listener(conn, True)

    def connection_closed(self, conn: BaseConnection) -> None:
        if conn in self.connections:
            self.connections.discard(conn)
            for listener in self.connection_listeners:
                listener(conn, False)

    def request_shutdown(self) -> None:
        """Dashboard ``shutdown``: the controller turns off (the emulator exits)."""
        if self.shutdown_requested is not None:
            self.loop.call_later(0.1, self.shutdown_requested)

    # tick thread
    def on_tick(self, state: RobotState) -> None:
        for stream in self._streams:
            try:
                stream.on_snapshot(state)
            except Exception:  # noqa: BLE001 - one bad peer never disturbs the tick or others
                log.exception("%s %s: stream failed", stream.peer, stream.name)
                self.loop.call_soon_threadsafe(stream.close)
                self.unsubscribe(stream)
        messages = self.controller.last_message_seq != self._logged_seq
        step = state.step
        if not messages and not any(step % every == 0 for _, every in self._subs):
            return  # nobody in the loop wants this tick: do not wake it
        self._pending.append((state, messages))
        if not self._scheduled:
            self._scheduled = True
            with contextlib.suppress(RuntimeError):  # loop closed during shutdown
                self.loop.call_soon_threadsafe(self._drain)

    # loop thread
    def _drain(self) -> None:
        self._scheduled = False
        if self.controller.last_message_seq != self._logged_seq:
            self._log_messages()
        pending = self._pending
        for _ in range(len(pending)):  # only what is here now: the tick goes on meanwhile
            state, messages = pending.popleft()
            for sub, every in self._subs:
                if state.step % every and not messages:
                    continue
                try:
                    sub.on_snapshot(state)
                except Exception:  # noqa: BLE001 - one bad peer never disturbs the others
                    log.exception("stream subscriber failed")
                    self.unsubscribe(sub)

    def _log_messages(self) -> None:
        """Write the controller's robot messages (textmsg, runtime exceptions ...) to the log."""
        for m in self.controller.drain_messages(self._logged_seq):
            self._logged_seq = m.seq
            if m.kind is MessageKind.RUNTIME_EXCEPTION:
                where = f" (line {m.line}, column {m.column})" if m.line else ""
                script_log.error("runtime exception%s: %s", where, m.text)
            elif m.kind is MessageKind.KEY:
                script_log.info("%s %s", m.title, m.text)
            else:
                script_log.warning("%s: %s", m.kind.value, m.text)

    def subscribe(self, sub: Subscriber, *, every_ticks: int = 1) -> None:
        """Deliver snapshots to ``sub``: streams every tick in the tick thread, others in the loop.

        A loop subscriber gets the snapshots whose step is a multiple of ``every_ticks`` (50:
        10 Hz), and also the one of any tick that published robot messages, so it can forward
        them at once. Ticks nobody in the loop wants never wake the loop. The lists are
        replaced, never changed in place: the tick thread reads them without a lock.
        """
        if every_ticks < 1:
            raise ValueError("every_ticks must be at least 1")
        with self._subs_lock:
            if isinstance(sub, StreamConnection):
                if sub not in self._streams:
                    self._streams = (*self._streams, sub)
            elif all(s is not sub for s, _ in self._subs):
                self._subs = (*self._subs, (sub, every_ticks))

    def unsubscribe(self, sub: Subscriber) -> None:
        """Stop delivering to ``sub`` (any thread; takes effect from the next tick)."""
        with self._subs_lock:
            if sub in self._streams:
                self._streams = tuple(s for s in self._streams if s is not sub)
            self._subs = tuple((s, e) for s, e in self._subs if s is not sub)

    def close_all(self) -> None:
        for conn in list(self.connections):
            conn.close()
        self.script_worker.shutdown(wait=False, cancel_futures=True)


class BaseConnection(asyncio.Protocol):
    """A TCP connection with TCP_NODELAY, write-pause tracking and a peer-prefixed logger."""

    name = "conn"

    def __init__(self, hub: Hub) -> None:
        self.hub = hub
        self.controller = hub.controller
        self.transport: asyncio.Transport | None = None
        self.paused = False
        self.peer = "?"
        self.closed = False

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.transport = transport
        sock = transport.get_extra_info("socket")
        if sock is not None:
            try:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            except OSError:
                pass
        peer = transport.get_extra_info("peername")
        self.peer = f"{peer[0]}:{peer[1]}" if peer else "?"
        fd = sock.fileno() if sock is not None else -1
        self._wfd: int | None = fd if fd >= 0 else None  # write() sends here first
        transport.set_write_buffer_limits(high=WRITE_HIGH_WATER)
        self.hub.connection_opened(self)
        log.debug("%s %s connected", self.peer, self.name)
        self.on_connect()

    def connection_lost(self, exc: Exception | None) -> None:
        self.closed = True
        self.hub.connection_closed(self)
        self.hub.unsubscribe(self)  # type: ignore[arg-type]
        log.debug("%s %s disconnected", self.peer, self.name)
        self.on_disconnect()

    def pause_writing(self) -> None:
        self.paused = True

    def resume_writing(self) -> None:
        self.paused = False

    def write(self, data: bytes) -> None:
        """One transport write per message, so a message is never split across calls.

        When nothing is waiting in the transport's buffer the message goes straight to the
        socket with :data:`send_nowait` (the GIL stays held for the send, as the streams do):
        a loop that writes to 400 primary clients at 10 Hz otherwise hands the GIL to another
        thread, and waits to get it back, 4,000 times a second. Whatever the socket does not
        take goes to the transport, which keeps the order and the flow control.
        """
        t = self.transport
        if t is None or self.closed or t.is_closing():
            return
        fd = self._wfd
        if fd is not None and not t.get_write_buffer_size():
            try:
                n = send_nowait(fd, data)
            except OSError:  # the peer is gone: let the transport see it and close
                n = 0
            if n == len(data):
                return
            data = data[n:]
        t.write(data)

    def close(self) -> None:
        if self.transport is not None and not self.closed:
            self.transport.close()

    def spawn(self, coro: Coroutine[Any, Any, Any]) -> None:
        """Run a coroutine for this connection; failures are logged, never raised to the loop."""
        task = asyncio.ensure_future(coro)
        task.add_done_callback(self._task_done)

    def _task_done(self, task: asyncio.Future[object]) -> None:
        if not task.cancelled() and task.exception() is not None:
            log.error("%s %s: %r", self.peer, self.name, task.exception())
            self.close()

    # hooks
    def on_connect(self) -> None: ...

    def on_disconnect(self) -> None: ...


class StreamConnection(BaseConnection):
    """A connection that streams snapshots from the tick thread (see the module docstring).

    Subclasses implement :meth:`on_snapshot` (called in the tick thread once subscribed) and
    hold :attr:`lock` while they change state that ``on_snapshot`` reads. Frames go out
    with :meth:`send_frame`, which drops a frame (and counts it in :attr:`dropped`) while the
    peer has not taken everything sent before; :meth:`write` never drops.

    Over a transport without a real socket (the adapter tests' fake transports), writes go to
    ``transport.write`` and asyncio's pause/resume flags stand in for the pending buffer.
    """

    def __init__(self, hub: Hub) -> None:
        super().__init__(hub)
        self.lock = threading.Lock()
        self.dropped = 0
        self.gone = False  # the peer vanished: never write again
        self._fd: int | None = None
        self._backlog = b""  # the unsent rest of a message (the peer is slow or not reading)
        self._backoff = 0  # ticks between tries to a peer whose buffer stays full
        self._skip = 0  # ticks left before the next try
        self._flush_scheduled = False

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        sock = transport.get_extra_info("socket")
        fd = sock.fileno() if sock is not None else -1
        self._fd = fd if fd >= 0 else None
        if sock is not None:
            # a bounded kernel buffer: a peer that stalls and reads again gets recent frames
            # (about half a second of a 500 Hz stream), not seconds-old ones
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, STREAM_SEND_BUFFER)
        super().connection_made(transport)

    def connection_lost(self, exc: Exception | None) -> None:
        with self.lock:  # before asyncio closes the descriptor: it may be reused at once
            self.gone = True
            self._fd = None
        super().connection_lost(exc)

    def close(self) -> None:
        with self.lock:
            self.gone = True
            self._fd = None
        super().close()

    def ready_for_frame(self) -> bool:
        """Whether a frame sent now would go out (call with the lock held).

        False while the peer has not taken everything sent before (after one more try to
        send that rest), while asyncio reports the transport paused, or once the peer is gone.
        """
        if self.gone or self.closed:
            return False
        fd = self._fd
        if fd is None:
            return not self.paused
        if not self._backlog:
            return True
        if self._skip:  # the peer took nothing at the last try: no syscall this tick
            self._skip -= 1
            return False
        before = len(self._backlog)
        if self._flush_locked(fd):
            self._backoff = 0
            return True
        if len(self._backlog) == before:  # still full: wait 1, 2, 4 ... 16 ticks to try again
            self._backoff = min(2 * self._backoff or 1, MAX_STREAM_BACKOFF)
            self._skip = self._backoff
        return False

    def write(self, data: bytes) -> None:
        """Send ``data`` whole and in order, from any thread; never dropped, never split."""
        with self.lock:
            self._send_locked(data, droppable=False)

    def send_frame(self, data: bytes) -> bool:
        """Send one stream frame, or drop it while the peer is behind. Call with the lock held."""
        return self._send_locked(data, droppable=True)

    def _send_locked(self, data: bytes, *, droppable: bool) -> bool:
        if self.gone or self.closed:
            return False
        fd = self._fd
        if fd is None:  # no real socket: asyncio's transport and its flow control
            if droppable and self.paused:
                self.dropped += 1
                return False
            if self.transport is not None:
                self.transport.write(data)
            return True
        if self._backlog and not self._flush_locked(fd):
            if droppable:
                self.dropped += 1
                return False
            self._backlog += data
            self._schedule_flush()
            return True
        try:
            n = send_nowait(fd, data)
        except OSError as exc:  # reset, broken pipe: the peer is gone
            self._peer_gone(exc)
            return False
        if n < len(data):
            self._backlog = data[n:]
            if not droppable:  # a stream's next frame flushes it; a reply may have no next
                self._schedule_flush()
        return True

    def _flush_locked(self, fd: int) -> bool:
        """Try to send the backlog; True when it is gone."""
        try:
            n = send_nowait(fd, self._backlog)
        except OSError as exc:
            self._peer_gone(exc)
            return False
        if n == 0:
            return False
        self._backlog = self._backlog[n:]
        return not self._backlog

    def _peer_gone(self, exc: OSError) -> None:
        self.gone = True
        self._fd = None
        self._backlog = b""
        log.debug("%s %s: peer gone (%s)", self.peer, self.name, exc)
        self.hub.unsubscribe(self)
        with contextlib.suppress(RuntimeError):  # loop closed during shutdown
            self.hub.loop.call_soon_threadsafe(self._abort)

    def _abort(self) -> None:
        if self.transport is not None:
            self.transport.abort()

    def _schedule_flush(self) -> None:
        # a backlog left by a reply with no stream frame after it must still go out
        if not self._flush_scheduled:
            self._flush_scheduled = True
            with contextlib.suppress(RuntimeError):
                self.hub.loop.call_soon_threadsafe(self.hub.loop.call_later, 0.01, self._retry)

    def _retry(self) -> None:
        with self.lock:
            self._flush_scheduled = False
            fd = self._fd
            if fd is not None and self._backlog and not self._flush_locked(fd):
                self._schedule_flush()

    def on_snapshot(self, state: RobotState) -> None:
        raise NotImplementedError


class RequestReplyConnection(PacedReader, BaseConnection):
    """A line protocol with one reply per request, answered strictly in order.

    ``data_received`` feeds the sans-IO ``codec``; :meth:`pump` (server/intake.py) moves its
    events into a queue (events, and the reply bytes a ``ProtocolError`` carries, in arrival
    order) within a bounded amount of work per loop turn, and stops reading while
    :data:`MAX_QUEUED` requests wait or the peer does not take its replies. One task takes
    them out, one per loop turn at most, and answers each with :meth:`answer`, which may await
    the controller. Requests that arrived whole are answered even after the peer half-closed
    its side (``printf 'robotmode\\n' | nc -N``) and acted on even after it went away; the
    connection closes once they are done, or at a fatal error once the replies before it
    are written.
    """

    signals: tuple[object, ...] = ()  # the codec's NEED_DATA / CLOSED members

    def __init__(self, hub: Hub, codec: Any) -> None:
        super().__init__(hub)
        self.codec = codec
        self._queue: asyncio.Queue[object] = asyncio.Queue()
        self._ended = False  # the end of the requests is queued (EOF, fatal error)

    def on_connect(self) -> None:
        self.spawn(self._serve())

    def data_received(self, data: bytes) -> None:
        try:
            self.codec.receive_data(data)
        except ProtocolError as exc:  # more than the codec holds (cannot happen while paced)
            self._end(exc)
            return
        self.pump()

    def eof_received(self) -> bool | None:
        self.codec.receive_data(b"")
        self.pump()
        return True  # keep our side open: the replies still go out; _serve closes

    def on_disconnect(self) -> None:
        self.codec.receive_data(b"")
        self.pump()

    def resume_writing(self) -> None:
        super().resume_writing()
        self.pump()

    def _held(self) -> bool:
        return self._queue.qsize() >= MAX_QUEUED or (self.paused and not self.closed)

    def _handle_one(self) -> bool:
        if self._ended:
            return False
        try:
            event = self.codec.next_event()
        except ProtocolError as exc:
            if exc.fatal:
                self._end(exc)
                return False
            log.info("%s %s: %s", self.peer, self.name, exc.message)
            if exc.reply:
                self._queue.put_nowait(exc.reply)
            return True
        if event is self.signals[0]:  # NEED_DATA
            return False
        if event is self.signals[1]:  # CLOSED: the peer's EOF, every request taken
            self._ended = True
            self._queue.put_nowait(None)
            return False
        self._queue.put_nowait(event)
        return True

    def _end(self, exc: ProtocolError) -> None:
        log.info("%s %s: %s", self.peer, self.name, exc.message)
        if exc.reply:
            self._queue.put_nowait(exc.reply)
        self._ended = True
        self._queue.put_nowait(None)

    async def _serve(self) -> None:
        while True:
            item = await self._queue.get()
            if item is None:
                self.close()
                return
            if isinstance(item, bytes):
                self.write(item)
            else:
                reply = await self.answer(item)
                if reply is None:  # the request ends the session (dashboard "quit")
                    self.close()
                    return
                if reply:
                    self.write(reply)
            if self._reading_paused and not self._pump_scheduled:
                self.pump()  # room in the queue again
            await asyncio.sleep(0)  # one request per loop turn: other clients go in between

    async def answer(self, event: Any) -> bytes | None:
        """The reply to one request; ``None`` closes the connection after nothing more."""
        raise NotImplementedError


async def listen(
    host: str, port: int, factory: Callable[[], asyncio.BaseProtocol]
) -> asyncio.Server:
    """Bind a listener; an address already in use becomes :class:`PortInUse`."""
    loop = asyncio.get_running_loop()
    try:
        return await loop.create_server(
            factory, host, port, reuse_address=True, backlog=LISTEN_BACKLOG
        )
    except OSError as exc:
        if exc.errno in (errno.EADDRINUSE, errno.EACCES):
            raise PortInUse(host, port) from exc
        raise
