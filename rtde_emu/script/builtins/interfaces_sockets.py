"""Module interfaces of the script manual, client sockets: ``socket_open`` and friends.

The robot side (``RobotApi.socket_*``) moves bytes without blocking; the parsing of what
arrived is here. A builtin that waits (socket_open's connect, the reads) yields one tick at
a time until what it needs has arrived or its timeout has passed; then it returns the script
manual's failure value (False, "", [0, nan...], [0, -1...], 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from typing import Any

from rtde_emu.script.api import RobotApi
from rtde_emu.script.builtins._base import Args, BlockingImpl, Builtin, params, sleep_ticks
from rtde_emu.script.errors import ScriptValueError
from rtde_emu.script.values import is_number, to_bool, to_float, to_int, to_text, type_name

SOCKET_TIMEOUT_S = 2.0
"""Default timeout of socket_open and of the socket reads (script manual: 2 s)."""
SOCKET_OPEN_MIN_S = 0.010
"""Least time a ``socket_open`` takes, even to a loopback peer that connects at once. The
controller opens sockets outside its real-time loop; UR does not publish how long that takes,
and 10 ms is the emulator's choice. Clients rely on its order: UR's client library's script
opens its trajectory, command and reverse sockets in a row, and its tests write trajectory
points as soon as the reverse socket is up, which fails if the library's trajectory server has
not yet taken its connection (seen on a loaded machine with a one-tick socket_open)."""
SOCKET_MAX_VALUES = 30
"""Most values one socket_read_ascii_float / _binary_integer / _byte_list call may read."""

Parse = Callable[[bytes], "tuple[int, Any] | None"]


def _socket_name(v: object) -> str:
    return to_text(v)


def _timeout_ticks(api: RobotApi, v: object) -> int | None:
    """Ticks to wait; None = no timeout. Script manual: "A timeout of 0 or negative number
    indicates that the function should not timeout" (UR's External Control script relies on
    it: its first reverse-socket read uses timeout 0)."""
    seconds = to_float(v, "timeout")
    if math.isnan(seconds) or seconds <= 0:
        return None
    return sleep_ticks(min(seconds, 3600.0), api.get_steptime())


def _socket_wait(
    api: RobotApi, name: str, ticks: int | None, parse: Parse
) -> Generator[None, None, Any]:
    """Parse received bytes until ``parse`` finds a whole item; None on timeout or closed."""
    waited = 0
    while True:
        buf = api.socket_peek(name)
        if buf is None:
            return None
        if buf:
            got = parse(buf)
            if got is not None:
                used, value = got
                api.socket_consume(name, used)
                return value
        if ticks is not None and waited >= ticks:
            return None
        waited += 1
        yield


def _socket_open(api: RobotApi, a: Args) -> Generator[None, None, bool]:
    address = to_text(a[0])
    port = to_int(a[1], "port")
    name = _socket_name(a[2])
    api.socket_open(address, port, name)
    step = api.get_steptime()
    ticks = sleep_ticks(SOCKET_TIMEOUT_S, step)
    least = sleep_ticks(SOCKET_OPEN_MIN_S, step)
    for k in range(ticks + 1):
        # socket_open takes controller time even when the connect completes at once (a
        # loopback peer): a program that opens several sockets in a row reaches the next one
        # SOCKET_OPEN_MIN_S later, so the peer has taken the first before the second arrives
        yield
        state = api.socket_status(name)
        if state == "open" and k + 1 >= least:
            return True
        if state not in ("open", "connecting"):
            return False
    api.socket_close(name)
    return False


def _send(api: RobotApi, name: object, data: bytes) -> bool:
    return bool(api.socket_send(_socket_name(name), data))


def _socket_send_string(api: RobotApi, a: Args) -> bool:
    return _send(api, a[1], to_text(a[0]).encode())


def _socket_send_line(api: RobotApi, a: Args) -> bool:
    return _send(api, a[1], to_text(a[0]).encode() + b"\n")


def _socket_send_byte(api: RobotApi, a: Args) -> bool:
    return _send(api, a[1], bytes([to_int(a[0], "value") & 0xFF]))


def _socket_send_int(api: RobotApi, a: Args) -> bool:
    v = to_int(a[0], "value")
    if not -(1 << 31) <= v < 1 << 31:
        raise ScriptValueError(f"socket_send_int: {v} does not fit in 32 bits")
    return _send(api, a[1], (v & 0xFFFFFFFF).to_bytes(4, "big"))


def _count(v: object) -> int:
    n = to_int(v, "number")
    if not 1 <= n <= SOCKET_MAX_VALUES:
        raise ScriptValueError(f"number of values must be 1..{SOCKET_MAX_VALUES}, got {n}")
    return n


def parse_ascii_floats(n: int) -> Parse:
    """``(f1, f2, ...)``: ``n`` numbers in parentheses, separated by commas."""

    def parse(buf: bytes) -> tuple[int, Any] | None:
        start = buf.find(b"(")
        if start < 0:
            return None
        end = buf.find(b")", start)
        if end < 0:
            return None
        try:
            values = [float(x) for x in buf[start + 1 : end].decode("latin-1").split(",")]
        except ValueError:
            values = []
        if len(values) != n or not all(math.isfinite(x) for x in values):
            return end + 1, (0,) + (math.nan,) * n
        return end + 1, (n, *values)

    return parse


def parse_fixed(n: int, size: int) -> Parse:
    """``n`` items of ``size`` bytes: big-endian signed 32-bit ints, or bytes 0..255."""

    def parse(buf: bytes) -> tuple[int, Any] | None:
        if len(buf) < n * size:
            return None
        if size == 1:
            return n, (n, *buf[:n])
        ints = [int.from_bytes(buf[i : i + 4], "big", signed=True) for i in range(0, n * 4, 4)]
        return n * 4, (n, *ints)

    return parse


def parse_line(buf: bytes) -> tuple[int, Any] | None:
    """Up to the first ``\n`` (a ``\r`` before it is dropped too)."""
    end = buf.find(b"\n")
    if end < 0:
        return None
    line = buf[:end].removesuffix(b"\r")
    return end + 1, line.decode("utf-8", errors="replace")


def _unescape(text: str) -> str:
    return text.replace("\\n", "\n").replace("\\r", "\r").replace("\\t", "\t").replace("\\\\", "\\")


def parse_string(prefix: str, suffix: str, escape: bool) -> Parse:
    """What lies between ``prefix`` and ``suffix`` (neither included); all of it without."""
    pre, suf = prefix.encode(), suffix.encode()

    def parse(buf: bytes) -> tuple[int, Any] | None:
        start = 0
        if pre:
            i = buf.find(pre)
            if i < 0:
                return None
            start = i + len(pre)
        if suf:
            end = buf.find(suf, start)
            if end < 0:
                return None
            used = end + len(suf)
        else:
            end = used = len(buf)
        text = buf[start:end].decode("utf-8", errors="replace")
        return used, _unescape(text) if escape else text

    return parse


def parse_var(name: str) -> Parse:
    """The first ``name value`` line (other lines, e.g. a gripper's ``ack``, are skipped)."""
    key = name.encode()

    def parse(buf: bytes) -> tuple[int, Any] | None:
        pos = 0
        while (end := buf.find(b"\n", pos)) >= 0:
            parts = buf[pos:end].split()
            pos = end + 1
            if len(parts) == 2 and parts[0] == key:
                try:
                    return pos, int(parts[1])
                except ValueError:
                    try:
                        return pos, int(float(parts[1]))
                    except ValueError:
                        return pos, 0
        return None

    return parse


def _read_values(failure: Any, size: int | None) -> BlockingImpl:
    def impl(api: RobotApi, a: Args) -> Generator[None, None, Any]:
        n = _count(a[0])
        parse = parse_ascii_floats(n) if size is None else parse_fixed(n, size)
        got = yield from _socket_wait(api, _socket_name(a[1]), _timeout_ticks(api, a[2]), parse)
        return (0,) + (failure,) * n if got is None else got

    return impl


def _socket_read_line(api: RobotApi, a: Args) -> Generator[None, None, str]:
    got = yield from _socket_wait(api, _socket_name(a[0]), _timeout_ticks(api, a[1]), parse_line)
    return "" if got is None else got


def _socket_read_string(api: RobotApi, a: Args) -> Generator[None, None, str]:
    parse = parse_string(to_text(a[1]), to_text(a[2]), to_bool(a[3], "interpret_escape"))
    got = yield from _socket_wait(api, _socket_name(a[0]), _timeout_ticks(api, a[4]), parse)
    return "" if got is None else got


def _var_name(v: object) -> str:
    name = to_text(v)
    if not name or any(ch.isspace() for ch in name):
        raise ScriptValueError(f"socket variable name must be one word, got {name!r}")
    return name


def _socket_set_var(api: RobotApi, a: Args) -> None:
    value = a[1]
    if not is_number(value):
        raise ScriptValueError(f"socket_set_var: value must be a number, got {type_name(value)}")
    _send(api, a[2], f"SET {_var_name(a[0])} {to_int(value, 'value')}\n".encode())


def _socket_get_var(api: RobotApi, a: Args) -> Generator[None, None, int]:
    name, sock = _var_name(a[0]), _socket_name(a[1])
    if not api.socket_send(sock, f"GET {name}\n".encode()):
        return 0
    ticks = sleep_ticks(SOCKET_TIMEOUT_S, api.get_steptime())
    got = yield from _socket_wait(api, sock, ticks, parse_var(name))
    return 0 if got is None else got


BUILTINS: tuple[Builtin, ...] = (
    Builtin("socket_open", params("address", "port", "socket_name", socket_name="socket_0"),
            _socket_open, True),
    Builtin("socket_close", params("socket_name", socket_name="socket_0"),
            lambda api, a: api.socket_close(_socket_name(a[0]))),
    Builtin("socket_send_string", params("str", "socket_name", socket_name="socket_0"),
            _socket_send_string),
    Builtin("socket_send_line", params("str", "socket_name", socket_name="socket_0"),
            _socket_send_line),
    Builtin("socket_send_byte", params("value", "socket_name", socket_name="socket_0"),
            _socket_send_byte),
    Builtin("socket_send_int", params("value", "socket_name", socket_name="socket_0"),
            _socket_send_int),
    Builtin("socket_read_ascii_float",
            params("number", "socket_name", "timeout", socket_name="socket_0", timeout=2),
            _read_values(math.nan, None), True),
    Builtin("socket_read_binary_integer",
            params("number", "socket_name", "timeout", socket_name="socket_0", timeout=2),
            _read_values(-1, 4), True),
    Builtin("socket_read_byte_list",
            params("number", "socket_name", "timeout", socket_name="socket_0", timeout=2),
            _read_values(-1, 1), True),
    Builtin("socket_read_line", params("socket_name", "timeout", socket_name="socket_0", timeout=2),
            _socket_read_line, True),
    Builtin("socket_read_string",
            params("socket_name", "prefix", "suffix", "interpret_escape", "timeout",
               socket_name="socket_0", prefix="", suffix="", interpret_escape=False,
               timeout=2),
            _socket_read_string, True),
    Builtin("socket_set_var", params("name", "value", "socket_name", socket_name="socket_0"),
            _socket_set_var),
    Builtin("socket_get_var", params("name", "socket_name", socket_name="socket_0"),
            _socket_get_var, True),
)  # fmt: skip
