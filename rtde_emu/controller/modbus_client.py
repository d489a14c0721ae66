"""The robot as a Modbus TCP client: the signals of ``modbus_add_signal`` and friends.

Theory of operation
-------------------
A URScript program names signals (a coil, a discrete input, registers) on Modbus units; the
controller polls each at its update frequency (10 Hz unless the program sets another) and
keeps the last value, which ``modbus_get_signal_status`` answers at once. All network I/O
runs on one worker thread (:class:`ModbusClient`), never in the 2 ms tick; the tick side
only takes a short lock to read or change a signal.

* **Wire format.** Modbus TCP: a 7-byte MBAP header (transaction id, protocol 0, length,
  unit id = the signal's slave number) and the PDU. Function codes: 1 read coils, 2 read
  discrete inputs, 3 read holding registers, 4 read input registers, 5/15 write coil(s),
  6/16 write register(s), 23 read/write registers (``modbus_add_rw_signal``). The codec is
  the small pure functions below (a few dozen lines; a Modbus library would bring a second
  event loop into the controller for the same frames).
* **Signals.** Inputs are read; an output is read until the program sets it, then its value
  is written every cycle (so the device follows the program, as on the robot); an rw signal
  reads with function 3 until its first write, then uses 23.
* **Errors.** A Modbus exception response sets the signal's device error (the exception
  code, 1..6 as the manual lists); a refused, broken or silent connection sets its
  connection error (1 cannot connect, 2 no response, 3 connection lost, 4 no answer yet
  since the signal was added; the emulator's numbering), so a program that waits for
  ``modbus_get_error(...) == 0`` waits for the unit's first answer. ``time_since_invalid``
  counts from the last good answer. The program's
  watchdog check (``ScriptApi.on_tick``) stops the program when a signal stays invalid
  longer than its watchdog (2 s unless set; 0 turns it off).
* **Loopback only.** Units are reached on 127.0.0.0/8 and ::1 only (see
  ``script_sockets.resolve_loopback``); the TCP port is the controller's ``modbus_port``
  (502, the Modbus port, unless the emulator is told otherwise).
* Timing is the worker's real (monotonic) clock: these are network devices.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from rtde_emu.controller.script_sockets import client_socket

log = logging.getLogger(__name__)

DEFAULT_FREQUENCY_HZ = 10.0
DEFAULT_WATCHDOG_S = 2.0
CONNECT_TIMEOUT_S = 0.5
RESPONSE_TIMEOUT_S = 1.0
RECONNECT_DELAY_S = 0.5
MAX_SIGNALS = 128
IDLE_EXIT_S = 1.0

CONN_CANNOT_CONNECT = 1
CONN_NO_RESPONSE = 2
CONN_LOST = 3
CONN_NOT_YET = 4


class ModbusError(Exception):
    """A malformed frame or an exception response (``code``)."""

    def __init__(self, message: str, code: int = 0) -> None:
        super().__init__(message)
        self.code = code


# --- codec (pure) -------------------------------------------------------------------------------


def frame(tid: int, unit: int, pdu: bytes) -> bytes:
    """One Modbus TCP request or response: MBAP header + PDU."""
    return struct.pack(">HHHB", tid & 0xFFFF, 0, len(pdu) + 1, unit & 0xFF) + pdu


def pack_bits(bits: list[bool]) -> bytes:
    out = bytearray((len(bits) + 7) // 8)
    for i, b in enumerate(bits):
        if b:
            out[i // 8] |= 1 << (i % 8)
    return bytes(out)


def unpack_bits(data: bytes, count: int) -> list[bool]:
    return [bool(data[i // 8] >> (i % 8) & 1) for i in range(count)]


def read_request(function: int, address: int, count: int) -> bytes:
    return struct.pack(">BHH", function, address, count)


def write_request(function: int, address: int, values: list[int] | list[bool]) -> bytes:
    if function == 5:
        return struct.pack(">BHH", 5, address, 0xFF00 if values[0] else 0)
    if function == 6:
        return struct.pack(">BHH", 6, address, int(values[0]) & 0xFFFF)
    if function == 15:
        data = pack_bits([bool(v) for v in values])
        return struct.pack(">BHHB", 15, address, len(values), len(data)) + data
    words = b"".join(struct.pack(">H", int(v) & 0xFFFF) for v in values)
    return struct.pack(">BHHB", 16, address, len(values), len(words)) + words


def read_write_request(
    read_addr: int, read_count: int, write_addr: int, values: list[int]
) -> bytes:
    words = b"".join(struct.pack(">H", int(v) & 0xFFFF) for v in values)
    head = struct.pack(">BHHHHB", 23, read_addr, read_count, write_addr, len(values), len(words))
    return head + words


def parse_response(function: int, pdu: bytes, count: int) -> list[int] | list[bool] | None:
    """The values a response carries (None for a write's echo); ModbusError for an exception."""
    if not pdu:
        raise ModbusError("empty response")
    if pdu[0] == function | 0x80:
        code = pdu[1] if len(pdu) > 1 else 4
        raise ModbusError(f"exception {code}", code)
    if pdu[0] != function:
        raise ModbusError(f"response to function {pdu[0]}, expected {function}")
    if function in (1, 2):
        return unpack_bits(pdu[2 : 2 + pdu[1]], count)
    if function in (3, 4, 23):
        n = pdu[1] // 2
        return list(struct.unpack(f">{n}H", pdu[2 : 2 + 2 * n]))[:count]
    return None


# --- signals -------------------------------------------------------------------------------------


@dataclass(slots=True, eq=False)
class Signal:
    name: str
    host: str
    family: int
    slave: int
    kind: str  # digital_input, digital_output, register_input, register_output, rw
    address: int
    count: int
    write_address: int = 0
    write_count: int = 0
    sequential: bool = False
    frequency: float = DEFAULT_FREQUENCY_HZ
    watchdog: float = DEFAULT_WATCHDOG_S
    value: list[int] | list[bool] | None = None
    output: list[int] | list[bool] | None = None  # set by the program: written each cycle
    device_error: int = 0
    connection_error: int = 4  # CONN_NOT_YET until the unit's first answer
    last_valid: float = field(default_factory=time.monotonic)
    next_due: float = 0.0
    requested_at: float = 0.0  # the last read or write the program asked for (monotonic)
    polled_once: bool = False
    refresh: bool = False
    input_action: str = "default"
    runstate: int = 0
    final: bool = False  # written once more (its run-state value), then removed

    def invalid_for(self, now: float) -> float | None:
        """How long the signal has gone without the valid answer it should have had, for its
        watchdog; None when no answer is awaited.

        A signal updated cyclically awaits one every cycle: the time since its last valid
        answer. One without cyclic updates (update frequency 0) is read once and then when the
        program writes or reconfigures it; between those it awaits nothing (the manual's
        watchdog guards the updates, and there are none), and a new request is awaited from
        the time it was made. Without this a program that reads such a signal once and works
        on for longer than the watchdog (2 s) was stopped by it.
        """
        if self.frequency > 0:
            return now - self.last_valid
        if self.next_due == float("inf"):
            return None
        return now - max(self.last_valid, self.requested_at)

    def request(self) -> None:
        """The program asked for a read or a write: the worker serves it next, and its answer
        is awaited from now (:meth:`invalid_for`)."""
        self.next_due = 0.0
        self.requested_at = time.monotonic()

    @property
    def is_bits(self) -> bool:
        return self.kind in ("digital_input", "digital_output")

    def status(self) -> object:
        values = self.value
        if values is None:
            values = [False] * self.count if self.is_bits else [0] * self.count
        if self.count == 1:
            return bool(values[0]) if self.is_bits else int(values[0])
        return [bool(v) for v in values] if self.is_bits else [int(v) for v in values]


class _Link:
    """One TCP connection to a Modbus unit (host:port), used by the worker only."""

    __slots__ = ("sock", "retry_at", "tid")

    def __init__(self) -> None:
        self.sock: socket.socket | None = None
        self.retry_at = 0.0
        self.tid = 0


class ModbusClient:
    """The controller's Modbus signals and the worker thread that polls them."""

    def __init__(self, port: Callable[[], int]) -> None:
        self._port = port
        self._lock = threading.Lock()
        self._signals: dict[str, Signal] = {}
        self._custom: list[tuple[str, int, int, bytes]] = []
        self._resets: set[str] = set()
        self._links: dict[tuple[str, int], _Link] = {}
        self._wake = threading.Event()
        self._stop = False
        self._thread: threading.Thread | None = None
        self._final_in_flight = False

    def __len__(self) -> int:
        return len(self._signals)

    # ---- tick side
    def add(self, signal: Signal) -> None:
        with self._lock:
            if signal.name not in self._signals and len(self._signals) >= MAX_SIGNALS:
                raise ValueError(f"at most {MAX_SIGNALS} Modbus signals")
            self._signals[signal.name] = signal
        self._start()
        self._wake.set()

    def delete(self, name: str) -> None:
        with self._lock:
            self._signals.pop(name, None)

    def get(self, name: str) -> Signal:
        s = self._signals.get(name)
        if s is None:
            raise KeyError(name)
        return s

    def set_output(self, name: str, values: list[int] | list[bool]) -> None:
        with self._lock:
            s = self.get(name)
            s.output = values
            s.request()
        self._wake.set()

    def configure(self, name: str, **settings: object) -> None:
        with self._lock:
            s = self.get(name)
            for key, value in settings.items():
                setattr(s, key, value)
            s.request()
        self._wake.set()

    def custom_command(self, host: str, slave: int, function: int, data: bytes) -> None:
        with self._lock:
            self._custom.append((host, slave, function, data))
        self._start()
        self._wake.set()

    def reset(self, host: str) -> None:
        with self._lock:
            self._resets.add(host)
            for s in self._signals.values():
                if s.host == host:
                    s.request()
        self._wake.set()

    def connected(self, host: str) -> bool:
        with self._lock:
            ours = [s for s in self._signals.values() if s.host == host]
            return host not in self._resets and all(
                s.polled_once and s.connection_error == 0 for s in ours
            )

    def signals(self) -> list[Signal]:
        with self._lock:
            return list(self._signals.values())

    def clear(self) -> None:
        """The program stopped: digital outputs with a run-state choice get their stopped
        value written once (1: low, 2: high, 3: low); a write the program asked for that has
        not gone out yet (its last statement, say) goes out once; every signal then goes."""
        with self._lock:
            final = {}
            for name, sig in self._signals.items():
                if sig.kind == "digital_output" and sig.runstate in (1, 2, 3):
                    sig.output = [sig.runstate == 2] * sig.count
                elif sig.output is None or sig.requested_at < sig.last_valid:
                    continue
                # else a write asked for after the last exchange began: not on the wire yet,
                # or maybe not in the exchange under way; the program's end does not take it back
                sig.final = True
                sig.next_due = 0.0
                final[name] = sig
            self._signals = final
            self._custom.clear()
            if not final:
                self._resets.update(h for h, _ in self._links)
        self._wake.set()

    def close(self) -> None:
        self._stop = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    # ---- worker
    def _start(self) -> None:
        with self._lock:
            running = self._thread is not None and self._thread.is_alive()
        if not running:
            self._stop = False
            self._thread = threading.Thread(target=self._run, name="modbus-client", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        idle_since: float | None = None
        try:
            while not self._stop:
                now = time.monotonic()
                with self._lock:
                    resets, self._resets = self._resets, set()
                    custom, self._custom = self._custom, []
                    due = [s for s in self._signals.values() if s.next_due <= now]
                    later = [s.next_due for s in self._signals.values() if s.next_due > now]
                    idle = not self._signals and not custom
                for host in resets:
                    for key in [k for k in self._links if k[0] == host]:
                        self._drop(self._links[key])
                        self._links[key].retry_at = 0.0
                for host, slave, function, data in custom:
                    self._send_custom(host, slave, function, data)
                for s in due:
                    self._poll(s)
                if idle:
                    # nothing to do for a while: close the connections and end the thread
                    # (the next signal starts a new one)
                    idle_since = idle_since or now
                    if now - idle_since > IDLE_EXIT_S:
                        with self._lock:
                            if not self._signals and not self._custom:
                                self._thread = None
                                return
                    self._wake.wait(0.2)
                else:
                    idle_since = None
                    wait = min(later, default=now + 0.05) - time.monotonic()
                    self._wake.wait(max(0.001, min(wait, 0.05)))
                self._wake.clear()
        finally:
            for link in self._links.values():
                self._drop(link)
            self._links.clear()

    def _link(self, host: str, family: int) -> _Link | None:
        port = self._port()
        key = (host, port)
        link = self._links.setdefault(key, _Link())
        if link.sock is not None:
            return link
        if time.monotonic() < link.retry_at:
            return None
        sock = client_socket(family)
        try:
            sock.settimeout(CONNECT_TIMEOUT_S)
            sock.connect((host, port))
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.settimeout(RESPONSE_TIMEOUT_S)
        except OSError as exc:
            sock.close()
            log.info("Modbus unit %s:%d: %s", host, port, exc)
            link.retry_at = time.monotonic() + RECONNECT_DELAY_S
            return None
        link.sock = sock
        return link

    @staticmethod
    def _drop(link: _Link) -> None:
        if link.sock is not None:
            with contextlib.suppress(OSError):
                link.sock.close()
            link.sock = None

    def _exchange(self, link: _Link, unit: int, pdu: bytes) -> bytes:
        assert link.sock is not None
        link.tid = (link.tid + 1) & 0xFFFF
        link.sock.sendall(frame(link.tid, unit, pdu))
        while True:
            head = _recv_exact(link.sock, 7)
            tid, proto, length, _unit = struct.unpack(">HHHB", head)
            body = _recv_exact(link.sock, length - 1)
            if proto == 0 and tid == link.tid:
                return body

    def _poll(self, s: Signal) -> None:
        period = 1.0 / s.frequency if s.frequency > 0 else None
        link = self._link(s.host, s.family)
        now = time.monotonic()
        if link is None:
            self._final_in_flight = s.final  # an unreachable unit: give its stopped value up
            self._settle(s, None, CONN_CANNOT_CONNECT, None, now, period)
            return
        with self._lock:  # the tick side may change the output (or finish it) meanwhile
            function, pdu, count = self._request(s)
            self._final_in_flight = s.final
        try:
            values = parse_response(function, self._exchange(link, s.slave, pdu), count)
        except ModbusError as exc:
            self._settle(s, None, 0, exc.code or 4, now, period)
            return
        except TimeoutError:
            self._drop(link)
            self._settle(s, None, CONN_NO_RESPONSE, None, now, period)
            return
        except OSError:
            self._drop(link)
            self._settle(s, None, CONN_LOST, None, now, period)
            return
        self._settle(s, values, 0, 0, now, period)

    @staticmethod
    def _request(s: Signal) -> tuple[int, bytes, int]:
        out = s.output
        if s.kind == "digital_input":
            return 2, read_request(2, s.address, s.count), s.count
        if s.kind == "register_input":
            return 4, read_request(4, s.address, s.count), s.count
        if s.kind == "rw":
            if out is None:
                return 3, read_request(3, s.address, s.count), s.count
            return 23, read_write_request(s.address, s.count, s.write_address, list(out)), s.count
        if out is None:
            function = 1 if s.kind == "digital_output" else 3
            return function, read_request(function, s.address, s.count), s.count
        if s.kind == "digital_output":
            function = 5 if len(out) == 1 else 15
        else:
            function = 6 if len(out) == 1 else 16
        return function, write_request(function, s.address, out), 0

    def _settle(
        self,
        s: Signal,
        values: list[int] | list[bool] | None,
        connection: int,
        device: int | None,
        now: float,
        period: float | None,
    ) -> None:
        with self._lock:
            if connection:
                s.connection_error = connection
            else:
                s.connection_error = 0
                if device is not None:
                    s.device_error = device
            if values is not None:
                s.value = values
            elif connection == 0 and device == 0 and s.output is not None:
                s.value = list(s.output)
            if connection == 0 and device == 0:
                s.last_valid = now
            s.polled_once = True
            s.refresh = False
            if s.final and self._final_in_flight:  # its stopped value went out: done
                self._signals.pop(s.name, None)
                return
            if period is None:
                s.next_due = now + RECONNECT_DELAY_S if connection or device else float("inf")
            else:
                s.next_due = now + period
            if s.output is not None and period is None and connection == 0:
                s.next_due = float("inf")
            if s.requested_at > now or s.final:
                # asked for while this exchange was under way (a write while a read was on
                # the wire): served next, not a period later, when the program may be gone;
                # a last write is due until an exchange that carried it as such is done
                s.next_due = 0.0

    def _send_custom(self, host: str, slave: int, function: int, data: bytes) -> None:
        link = self._link(host, socket.AF_INET6 if ":" in host else socket.AF_INET)
        if link is None:
            log.warning("modbus_send_custom_command: cannot reach %s", host)
            return
        try:
            self._exchange(link, slave, bytes([function]) + data)
        except (OSError, ModbusError) as exc:
            log.info("modbus_send_custom_command to %s: %s", host, exc)
            self._drop(link)


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("the Modbus unit closed the connection")
        buf += chunk
    return bytes(buf)
