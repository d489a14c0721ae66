"""Protocol-aware bad input for every port, as hypothesis strategies, and what the robot owes.

Each port has a strategy of :class:`Case` (what to send, how fast, how the connection ends) and
an ``exercise_<port>(ctx, case)`` that sends it over a real socket and checks the answer a
user of the real controller would expect:

* dashboard 29999 and gripper 63352: every request line gets exactly one reply line, in order
  (``could not understand: ...`` / ``?`` for what is refused), also after a half-close;
* RTDE 30004: every request package gets its reply or a text message (``M``), in order, and the
  stream stays in step (a ``V`` sent after the bad input is answered); a header that cannot be
  resynchronised ends the connection after an ``M``;
* 30001-30003: every script unit that arrived whole is refused with a runtime exception (on
  30001, with line and column), none vanishes; the state stream stays framed;
* 30011-30013: whatever is sent is ignored; the stream stays framed;
* HTTP 4242: a status line for every request (never 500), or a clean close.

Every input is one the controller must refuse, so the robot's own state (modes, program,
outputs, registers: ``harness.STATE_FIELDS``) is the same before and after; ``FuzzContext``
checks it after every case. The cases stay small enough for the bounded run in ``make test``;
``bench/fuzz.py`` runs the same strategies with thousands of examples and bigger floods.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import re
import socket
import struct
import termios
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from hypothesis import strategies as st

from rtde_emu.protocol import primary
from tests.fuzz.harness import PORT, Emulator
from tests.support.primary import PrimaryListener
from tests.support.rtde import packet as rtde_packet
from tests.support.rtde import read_packets

ENDINGS = ("close", "half-close", "reset", "linger")


class Case:
    """One abuse of one port: ``chunks`` written in order, then the connection ends.

    ``ending``: close | half-close | reset | linger (stay and check the answer); ``slow``:
    written in pieces of 7 bytes with pauses; ``meta``: what the checker needs to know. (Not a
    dataclass: hypothesis would print every byte of a failing case.)
    """

    def __init__(self, chunks: list[bytes], ending: str = "linger", slow: bool = False,
                 meta: dict[str, Any] | None = None) -> None:  # fmt: skip
        self.chunks = chunks
        self.ending = ending
        self.slow = slow
        self.meta = meta or {}

    def __repr__(self) -> str:  # short: hypothesis prints failing cases
        head = [c[:120] + (b"..." if len(c) > 120 else b"") for c in self.chunks[:6]]
        return (f"Case({head!r}{' ...' if len(self.chunks) > 6 else ''}, {self.describe()}, "
                f"meta={ {k: v for k, v in self.meta.items() if k != 'expect'} })")  # fmt: skip

    def describe(self) -> str:
        n = sum(map(len, self.chunks))
        return (
            f"{n} bytes in {len(self.chunks)} chunks, {self.ending}{', slow' if self.slow else ''}"
        )


@dataclass
class FuzzContext:
    """The robot under test and what every case must leave as it was."""

    emu: Emulator
    baseline: dict[str, object] = field(default_factory=dict)
    listener: PrimaryListener | None = None
    big: bool = False  # bench: bigger floods and lines
    reply_timeout: float = 10.0
    cases: int = 0
    ignore_fields: frozenset[str] = frozenset()  # bench: what its own probes change
    ignore_text: str = "\x00never"  # bench: robot messages about its own probes' programs

    @property
    def host(self) -> str:
        return self.emu.host

    def emu_uptime(self) -> float:
        return time.monotonic() - self.emu.started_at

    def start(self) -> None:
        self.baseline = self.emu.state()
        self.listener = PrimaryListener(self.host)
        self.listener.poll(0.3)

    def check_state(self, what: str) -> None:
        assert self.emu.alive(), f"the emulator exited after {what}:\n{self.emu.log()[-3000:]}"
        self.cases += 1
        now = self.emu.state()
        changed = {k: (self.baseline[k], v) for k, v in now.items()
                   if k not in self.ignore_fields and not _same(self.baseline[k], v)}  # fmt: skip
        assert not changed, f"{what} changed the robot's state (before, after): {changed}"

    def close(self) -> None:
        if self.listener is not None:
            self.listener.close()


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


# ------------------------------------------------------------------------------ sending
def _connect(ctx: FuzzContext, port: str, timeout: float = 10.0) -> socket.socket:
    s = socket.create_connection((ctx.host, PORT[port]), timeout=timeout)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def _send(sock: socket.socket, case: Case, *, may_close: bool = False) -> bool:
    """Write the case; False if the server closed meanwhile (only where ``may_close``)."""
    try:
        for chunk in case.chunks:
            if case.slow:
                for i in range(0, len(chunk), 7):
                    sock.sendall(chunk[i : i + 7])
                    time.sleep(0.002)
            else:
                sock.sendall(chunk)
    except (BrokenPipeError, ConnectionResetError):
        if not may_close:
            raise
        return False
    return True


def _end(sock: socket.socket, ending: str) -> None:
    """Close, or reset (RST) once everything written has reached the robot's kernel: what did
    not arrive cannot be owed an answer, what did must not be lost to the reset."""
    if ending == "reset":
        _wait_delivered(sock)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


def _wait_delivered(sock: socket.socket, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        unsent = struct.unpack("i", fcntl.ioctl(sock.fileno(), termios.TIOCOUTQ, b"\0\0\0\0"))[0]
        if unsent == 0:
            return
        time.sleep(0.005)


def _recv_until(sock: socket.socket, done: Callable[[bytes], bool], timeout: float) -> bytes:
    """Read until ``done(data)`` holds, EOF or ``timeout``; everything read."""
    data = b""
    deadline = time.monotonic() + timeout
    while not done(data):
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            chunk = sock.recv(1 << 16)
        except TimeoutError:
            break
        except ConnectionResetError:
            break
        if not chunk:
            break
        data += chunk
    return data


# ------------------------------------------------------------------------------ strategies
_junk_text = st.text(
    alphabet=st.characters(blacklist_characters="\n", blacklist_categories=("Cs",)), max_size=60
)
_junk_bytes = st.binary(max_size=60).map(lambda b: b.replace(b"\n", b""))
_bad_utf8 = st.sampled_from(
    [b"\xff", b"\xc3\x28", b"\xe2\x82", b"\xf0\x9f\x98", b"\xed\xa0\x80", b"\x80"]
)


def _long(size: int) -> st.SearchStrategy[bytes]:
    return st.integers(4000, size).map(lambda n: b"~" + b"A" * n)


# Commands that change the robot: sent only malformed (with junk glued on or after a space,
# where the command takes no argument), which the dashboard must refuse.
DASHBOARD_CHANGES = (
    "power on", "power off", "brake release", "play", "stop", "pause", "shutdown", "quit",
    "unlock protective stop", "restart safety", "close safety popup", "clear operational mode",
    "close popup", "saveLog",
)  # fmt: skip
DASHBOARD_QUERIES = {
    "robotmode": "Robotmode: ",
    "safetymode": "Safetymode: ",
    "safetystatus": "Safetystatus: ",
    "running": "Program running: ",
    "programState": "",
    "get loaded program": "",
    "isProgramSaved": "",
    "PolyscopeVersion": "URSoftware ",
    "is in remote control": "",
    "get serial number": "",
    "get robot model": "",
    "get operational mode": "",
}
UNKNOWN = "could not understand: '"


def _case_flip(text: str, flips: list[bool]) -> str:
    return "".join(
        c.upper() if f else c.lower()
        for c, f in zip(text, flips + [False] * len(text), strict=False)
    )


@st.composite
def dashboard_line(draw: st.DrawFn, big: bool = False) -> tuple[bytes, str]:
    """(line without newline, the reply's expected prefix)."""
    kind = draw(
        st.sampled_from(["junk", "query", "glued", "spaced", "long", "utf8", "nul", "load"])
    )
    if kind == "junk":
        return ("~" + draw(_junk_text)).encode("utf-8", "surrogatepass"), UNKNOWN
    if kind == "query":
        q = draw(st.sampled_from(sorted(DASHBOARD_QUERIES)))
        flips = draw(st.lists(st.booleans(), max_size=len(q)))
        return _case_flip(q, flips).encode(), DASHBOARD_QUERIES[q]
    if kind in ("glued", "spaced"):
        cmd = draw(st.sampled_from(DASHBOARD_CHANGES))
        junk = draw(st.text(alphabet="abcxyz019_-.:;", min_size=1, max_size=12))
        sep = " " if kind == "spaced" else ""
        return f"{cmd}{sep}{junk}".encode(), UNKNOWN
    if kind == "long":
        return draw(_long(200_000 if big else 20_000)), UNKNOWN
    if kind == "utf8":
        return b"~" + draw(_bad_utf8) + draw(_junk_bytes), UNKNOWN
    if kind == "nul":
        return b"~\0" + b"\0" * draw(st.integers(0, 50)), UNKNOWN
    path = draw(st.sampled_from(["../../../../etc/passwd", "/dev/zero", "nonexistent.urp",
                                 "\0x.urp", "x" * 300 + ".urp", "/proc/self/mem"]))  # fmt: skip
    return f"load {path}".encode(), ""


def _line_case(line_strategy: st.SearchStrategy[tuple[bytes, str]], big: bool,
               sep: bytes = b"\n") -> st.SearchStrategy[Case]:  # fmt: skip
    @st.composite
    def build(draw: st.DrawFn) -> Case:
        lines = draw(st.lists(line_strategy, min_size=1, max_size=12))
        repeat = draw(st.sampled_from([1, 1, 1, 50, 400 if big else 100]))  # pipelined floods
        ending = draw(st.sampled_from(ENDINGS))
        crlf = draw(st.booleans())
        eol = b"\r\n" if crlf else sep
        body = b"".join(text + eol for text, _ in lines) * repeat
        tail = draw(st.sampled_from([b"", b"~partial line, never ended"]))
        slow = draw(st.booleans()) and len(body) < 2000 and repeat == 1
        n = draw(st.integers(1, 4))
        step = max(1, len(body) // n)
        chunks = [body[i : i + step] for i in range(0, len(body), step)] + ([tail] if tail else [])
        return Case(chunks, ending, slow, {"expect": [p for _, p in lines] * repeat})

    return build()


def dashboard_cases(big: bool = False) -> st.SearchStrategy[Case]:
    return _line_case(dashboard_line(big), big)


@st.composite
def gripper_line(draw: st.DrawFn, big: bool = False) -> tuple[bytes, str]:
    kind = draw(st.sampled_from(["junk", "get", "getbad", "setbad", "odd", "long", "utf8"]))
    if kind == "junk":
        return ("~" + draw(_junk_text)).encode("utf-8", "surrogatepass"), "?"
    if kind == "get":
        name = draw(
            st.sampled_from(["ACT", "GTO", "STA", "OBJ", "FLT", "POS", "PRE", "SPE", "FOR"])
        )
        return f"GET {name}".encode(), f"{name} "
    if kind == "getbad":
        name = draw(st.text(alphabet="ABCXYZ019_", min_size=1, max_size=10))
        return f"GET {name}".encode(), f"{name} "
    if kind == "setbad":
        name = draw(st.sampled_from(["POS", "SPE", "FOR", "GTO", "ACT", "rPR"]))
        value = draw(st.sampled_from(["abc", "1.5", "0x10", "--1", "1e3", "nan", "", "\x00"]))
        if value == "":
            return f"SET {name}".encode(), "?"
        return f"SET {name} {value}".encode(), "?"
    if kind == "odd":
        return b"SET POS 10 SPE", "?"
    if kind == "long":
        return draw(_long(100_000 if big else 10_000)), "?"
    return b"~" + draw(_bad_utf8) + draw(_junk_bytes), "?"


def gripper_cases(big: bool = False) -> st.SearchStrategy[Case]:
    return _line_case(gripper_line(big), big)


def _exercise_lines(ctx: FuzzContext, case: Case, port: str, greeting: bytes, sentinel: bytes,
                    sentinel_reply: bytes) -> None:  # fmt: skip
    sock = _connect(ctx, port)
    try:
        if greeting:
            got = _recv_until(sock, lambda d: b"\n" in d, ctx.reply_timeout)
            assert got.startswith(greeting), f"{port}: greeting {got[:80]!r}"
        _send(sock, case)
        expect: list[str] = case.meta["expect"]
        if case.ending in ("close", "reset"):
            _end(sock, case.ending)
            return
        if case.ending == "half-close":
            sock.shutdown(socket.SHUT_WR)
        else:
            sock.sendall(b"\n" + sentinel)  # ends a partial line too (it gets its reply)
            expect = (
                [*expect, *(["?"] if port == "gripper" else [UNKNOWN])]
                if _has_partial(case)
                else expect
            )
            expect = [*expect, sentinel_reply.decode()]
        n = len(expect)
        data = _recv_until(sock, lambda d: d.count(b"\n") >= n, ctx.reply_timeout + 0.02 * n)
        replies = data.decode("utf-8", "replace").split("\n")[:-1]
        assert len(replies) == n, (
            f"{port}: {case.describe()}: {len(replies)} replies to {n} request lines; "
            f"last replies {replies[-3:]!r}"
        )
        for i, (got_line, prefix) in enumerate(zip(replies, expect, strict=True)):
            assert got_line.startswith(prefix), (
                f"{port}: reply {i}: {got_line[:120]!r}, expected {prefix!r}"
            )
        if case.ending == "half-close":
            rest = _recv_until(sock, lambda d: False, ctx.reply_timeout)
            assert rest == b"", f"{port}: after a half-close: {rest[:80]!r} instead of the end"
    finally:
        with contextlib.suppress(OSError):
            sock.close()


def _has_partial(case: Case) -> bool:
    return bool(case.chunks) and not case.chunks[-1].endswith(b"\n")


def exercise_dashboard(ctx: FuzzContext, case: Case) -> None:
    _exercise_lines(ctx, case, "dashboard", b"Connected: Universal Robots Dashboard Server\n",
                    b"robotmode\n", b"Robotmode: ")  # fmt: skip


def exercise_gripper(ctx: FuzzContext, case: Case) -> None:
    _exercise_lines(ctx, case, "gripper", b"", b"GET STA\n", b"STA ")


# ------------------------------------------------------------------------------ RTDE
REQUESTS = {ord(c) for c in "VvOISP"}
SAFE_INPUTS = (
    "speed_slider_mask,speed_slider_fraction",
    "input_int_register_47,input_double_register_47",
)
"""The input recipes the fuzz may set up: one layout (a 4-byte integer, a double), so that a
package meant for one is harmless to the other. Non-finite values only: the slider must refuse
them; register 47 is not among the state the fuzz checks."""
_NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf, -math.nan])
_FREQUENCIES = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e-300, 1e300,
                                500.0001, 501.0, 125.0, 500.0, 0.5])  # fmt: skip
_OUTPUT_NAMES = st.sampled_from(["timestamp", "actual_q", "robot_mode", "no_such_field",
                                 "", "timestamp,timestamp", "actual_q,", ",", "x" * 3000,
                                 "output_int_register_99", "actual_q\0", "tcp_offset"])  # fmt: skip


@st.composite
def rtde_packet_spec(draw: st.DrawFn) -> bytes:
    """One framed package (size matches), well formed or not in its payload."""
    kind = draw(st.sampled_from(["V", "v", "O", "I", "S", "P", "M", "U", "unknown"]))
    if kind == "V":
        payload = draw(st.sampled_from([struct.pack(">H", v) for v in (0, 1, 2, 3, 65535)]
                                       + [b"", b"\x02", b"\x00\x02\x00"]))  # fmt: skip
    elif kind == "v":
        payload = draw(st.sampled_from([b"", b"\x00", b"junk"]))
    elif kind == "O":
        freq = draw(_FREQUENCIES)
        names = draw(_OUTPUT_NAMES).encode()
        payload = draw(st.sampled_from([struct.pack(">d", freq) + names, names, b"", b"\x00" * 5]))
    elif kind == "I":
        payload = draw(st.sampled_from([*SAFE_INPUTS, "no_such_input", "", "speed_slider_mask,,",
                                        "input_int_register_99", "x" * 2100])).encode()  # fmt: skip
    elif kind in "SP":
        payload = draw(st.sampled_from([b"", b"\x01", b"junk"]))
    elif kind == "M":
        n = draw(st.integers(0, 300))
        payload = (
            bytes([n & 0xFF]) + draw(st.binary(max_size=40)) + draw(st.sampled_from([b"", b"\x03"]))
        )
    elif kind == "U":
        if draw(st.booleans()):  # any bytes, under an id no recipe ever gets (0: refused)
            payload = b"\x00" + draw(st.binary(max_size=40))
        else:  # the recipes' own layout, non-finite values, a mask that may select them
            recipe = draw(st.integers(1, 4))
            mask = draw(st.sampled_from([0, 1, 2, 0xFFFFFFFF]))
            payload = (
                bytes([recipe])
                + struct.pack(">Id", mask, draw(_NONFINITE))
                + draw(st.sampled_from([b"", b"\x00" * 8]))
            )
    else:
        ptype = draw(st.integers(0, 255).filter(lambda t: t not in b"VvOISPMU"))
        return rtde_packet(ptype, draw(st.binary(max_size=40)))
    return rtde_packet(kind, payload)


@st.composite
def rtde_cases(draw: st.DrawFn, big: bool = False) -> Case:
    prefix = draw(
        st.sampled_from([b"", rtde_packet("V", b"\x00\x02"), rtde_packet("V", b"\x00\x01")])
    )
    packets = draw(st.lists(rtde_packet_spec(), min_size=1, max_size=16))
    repeat = draw(st.sampled_from([1, 1, 1, 200, 2000 if big else 300]))
    framing = draw(st.sampled_from(["ok", "ok", "ok", "short", "long", "tiny", "truncated"]))
    body = prefix + b"".join(packets) * repeat
    if framing == "short":  # a header announcing less than the payload: the rest is misread
        body += struct.pack(">HB", 5, ord("V")) + b"\x00\x02\x00\x00\x00"
    elif framing == "long":  # a header announcing more than ever comes
        body += struct.pack(">HB", 60000, ord("O")) + b"\x00" * 100
    elif framing == "tiny":  # size < 3: cannot resynchronise, the connection ends
        body += struct.pack(">HB", draw(st.integers(0, 2)), ord("V"))
    elif framing == "truncated":
        body += struct.pack(">H", 40)
    ending = draw(st.sampled_from(ENDINGS))
    n = draw(st.integers(1, 4))
    step = max(1, len(body) // n)
    chunks = [body[i : i + step] for i in range(0, len(body), step)]
    slow = draw(st.booleans()) and len(body) < 1500
    requests = [p[2] for p in _split(prefix + b"".join(packets) * repeat) if p[2] in REQUESTS]
    return Case(chunks, ending, slow, {"framing": framing, "requests": requests})


def _split(data: bytes) -> list[bytes]:
    out, off = [], 0
    while off + 3 <= len(data):
        size = struct.unpack_from(">H", data, off)[0]
        out.append(data[off : off + size])
        off += size
    return out


def exercise_rtde(ctx: FuzzContext, case: Case) -> None:
    sock = _connect(ctx, "rtde")
    buf = bytearray()
    try:
        if not _send(sock, case, may_close=case.meta["framing"] != "ok"):
            return  # a fatal header ended the connection while the rest was being sent
        framing = case.meta["framing"]
        if case.ending in ("close", "reset"):
            _end(sock, case.ending)
            return
        if case.ending == "half-close":
            sock.shutdown(socket.SHUT_WR)
        sentinel = framing == "ok" and case.ending == "linger"
        if not sentinel and framing != "tiny":
            return  # nothing is owed in step: the next package is misread (by design)
        if sentinel:
            sock.sendall(rtde_packet("v"))
        requests: list[int] = case.meta["requests"] + ([ord("v")] if sentinel else [])
        got: list[int] = []
        eof = False
        deadline = time.monotonic() + ctx.reply_timeout + 0.002 * len(requests)
        done = False
        while time.monotonic() < deadline and not done:
            n = len(got)
            for ptype, _body in read_packets(sock, buf, 1.0, until=deadline):
                if ptype != ord("U"):
                    got.append(ptype)
                    if sentinel and ptype == ord("v") and _answered(requests, got):
                        done = True
                        break
            if not done and len(got) == n:  # a second without a reply: quiet, or gone
                eof = _is_eof(sock)
                break
        if framing == "tiny":
            assert got and got[-1] == ord("M"), (
                f"rtde: no text message before a fatal header: {got[-5:]}"
            )
            assert eof or _is_eof(sock, 3.0), "rtde: a header with size < 3 must end the connection"
            return
        if sentinel:
            assert _answered(requests, got), (
                f"rtde: {case.describe()}: replies {bytes(got[-20:])!r} do not answer "
                f"requests {bytes(requests[-20:])!r}"
            )
    finally:
        with contextlib.suppress(OSError):
            sock.close()


def _answered(requests: list[int], got: list[int]) -> bool:
    """Every request got its own reply or a text message, in order (extra ``M`` allowed)."""
    replies = [t for t in got if t != ord("M")]
    it = iter(requests)
    for t in replies:  # the non-M replies are the requests' types, in order (a subsequence)
        if not any(r == t for r in it):
            return False
    return len(got) >= len(requests)


def _is_eof(sock: socket.socket, timeout: float = 0.05) -> bool:
    sock.settimeout(timeout)
    try:
        while True:
            chunk = sock.recv(1 << 16)
            if not chunk:
                return True
    except TimeoutError:
        return False
    except OSError:
        return True


# ------------------------------------------------------------------------------ script ports
@st.composite
def script_unit(draw: st.DrawFn, big: bool = False) -> bytes:
    """One complete script unit (it ends in a newline) that the controller must refuse."""
    name = "fz" + draw(st.text(alphabet="abcdefghij0123456789_", max_size=10))
    kind = draw(st.sampled_from(["bare", "def", "sec", "deep", "tall", "long", "utf8", "nul"]))
    junk = draw(_junk_text).encode("utf-8", "surrogatepass")
    if kind == "bare":  # a statement cannot start with ")": a syntax error whatever follows
        return b")" + junk + b"\n"
    if kind in ("def", "sec"):
        body = draw(st.sampled_from([b"  ) " + junk, b"  x = (1 +", b"  movej(", b"  if:",
                                     b"  end end", b"  \"unterminated", b"  1 = x"]))  # fmt: skip
        return f"{kind} {name}():\n".encode() + body + b"\nend\n"
    if kind == "deep":  # nesting beyond the compiler's limit
        depth = draw(st.integers(210, 5000 if big else 500))
        return (f"def {name}():\n".encode() + b"  if True:\n" * depth + b"  x = 1\n"
                + b"  end\n" * depth + b"end\n")  # fmt: skip
    if kind == "tall":  # a long program with the error at its end
        lines = draw(st.integers(1000, 20000 if big else 2000))
        return f"def {name}():\n".encode() + b"  x = 1\n" * lines + b"  ) here\nend\n"
    if kind == "long":  # one very long line
        return b")" + b"A" * draw(st.integers(4000, 900_000 if big else 50_000)) + b"\n"
    if kind == "utf8":
        return b")" + draw(_bad_utf8) + junk + b"\n"
    return b")\0" + b"\0" * draw(st.integers(0, 100)) + b"\n"


@st.composite
def script_cases(draw: st.DrawFn, big: bool = False) -> Case:
    units = draw(st.lists(script_unit(big), min_size=1, max_size=6))
    repeat = draw(st.sampled_from([1, 1, 1, 20, 200 if big else 40]))
    if sum(map(len, units)) > 20_000:
        repeat = 1
    body = b"".join(units) * repeat
    tail = draw(st.sampled_from([b"", b")never ended", b"def fznever():\n  x = 1\n"]))
    ending = draw(st.sampled_from(ENDINGS))
    n = draw(st.integers(1, 4))
    step = max(1, len(body) // n)
    chunks = [body[i : i + step] for i in range(0, len(body), step)] + ([tail] if tail else [])
    slow = draw(st.booleans()) and len(body) < 1500
    return Case(chunks, ending, slow, {"units": len(units) * repeat})


def _exercise_script_port(ctx: FuzzContext, case: Case, port: str) -> None:
    assert ctx.listener is not None
    ctx.listener.poll(0.0)
    before = len(ctx.listener.messages)
    sock = _connect(ctx, port)
    try:
        _send(sock, case)
        if case.ending == "linger":
            time.sleep(0.05)
        _end(
            sock, "reset" if case.ending == "reset" else "close"
        ) if case.ending != "half-close" else (sock.shutdown(socket.SHUT_WR))
        units = case.meta["units"]
        deadline = time.monotonic() + ctx.reply_timeout + 0.05 * units

        def refusals() -> list[primary.PrimaryMessage]:
            return [m for m in ctx.listener.messages[before:]  # type: ignore[union-attr]
                    if isinstance(m, primary.RuntimeExceptionMessage)
                    and ctx.ignore_text not in m.text]  # fmt: skip

        while len(refusals()) < units and time.monotonic() < deadline:
            ctx.listener.poll(0.1)
        ctx.listener.poll(0.1)  # nothing more than owed
        got = refusals()
        started = [m for m in ctx.listener.messages[before:]
                   if isinstance(m, primary.KeyMessage) and ctx.ignore_text not in m.text]  # fmt: skip
        assert not started, f"{port}: refused input started a program: {started[:3]}"
        assert len(got) == units, (
            f"{port}: {case.describe()}: {units} script units sent, {len(got)} refused with a "
            f"runtime exception; first: {[m.text for m in got[:3]]}"
        )
        no_position = [m for m in got if m.line < 1 or m.column < 1]
        assert not no_position, f"{port}: compile errors without line and column: {no_position[:3]}"
    finally:
        with contextlib.suppress(OSError):
            sock.close()


def exercise_primary(ctx: FuzzContext, case: Case) -> None:
    _exercise_script_port(ctx, case, "primary")


def exercise_secondary(ctx: FuzzContext, case: Case) -> None:
    _exercise_script_port(ctx, case, "secondary")


def exercise_realtime(ctx: FuzzContext, case: Case) -> None:
    _exercise_script_port(ctx, case, "realtime")


def _stream_framed(ctx: FuzzContext, port: str, sock: socket.socket) -> None:
    """The stream on ``sock`` still consists of whole messages (a size-prefixed sequence)."""
    data = _recv_until(sock, lambda d: len(d) > 2500, ctx.reply_timeout)
    assert len(data) > 2500, f"{port}: the stream stopped after bad input ({len(data)} bytes)"
    off = 0
    # realtime: int32 size; primary: int32 size + type
    while off + 4 <= len(data):
        size = struct.unpack_from(">i", data, off)[0]
        assert 5 <= size <= 1 << 16, f"{port}: message size {size} at offset {off}: out of step"
        off += size


def _exercise_read_only(ctx: FuzzContext, case: Case, port: str) -> None:
    assert ctx.listener is not None
    ctx.listener.poll(0.0)
    before = len(ctx.listener.messages)
    sock = _connect(ctx, port)
    try:
        first = _recv_until(sock, lambda d: len(d) > 0, ctx.reply_timeout)
        assert first, f"{port}: nothing streamed"
        _send(sock, case)
        if case.ending in ("close", "reset"):
            _end(sock, case.ending)
        else:
            if case.ending == "half-close":
                sock.shutdown(socket.SHUT_WR)
            with socket.create_connection((ctx.host, PORT[port]), timeout=10) as fresh:
                _stream_framed(ctx, port, fresh)
        ctx.listener.poll(0.1)
        ran = [m for m in ctx.listener.messages[before:]
               if isinstance(m, primary.RuntimeExceptionMessage | primary.KeyMessage)
               and ctx.ignore_text not in m.text]  # fmt: skip
        assert not ran, f"{port}: a read-only port ran script: {ran[:3]}"
    finally:
        with contextlib.suppress(OSError):
            sock.close()


def exercise_primary_ro(ctx: FuzzContext, case: Case) -> None:
    _exercise_read_only(ctx, case, "primary-ro")


def exercise_secondary_ro(ctx: FuzzContext, case: Case) -> None:
    _exercise_read_only(ctx, case, "secondary-ro")


def exercise_realtime_ro(ctx: FuzzContext, case: Case) -> None:
    _exercise_read_only(ctx, case, "realtime-ro")


# ------------------------------------------------------------------------------ HTTP
_PATHS = ["/current.jpg", "/view.jpg", "/world", "/getcamerasettings", "/setcamerasettings",
          "/captureimage", "/dashboard", "/", "/live.js", "/nope", "/..%2f..%2fetc/passwd",
          "//world", "/world?" + "x" * 5000, "/%00", "/events"]  # fmt: skip
_QUERIES = ["", "?width=nan", "?width=1e9&height=1e9", "?width=-5", "?width=100000&height=2",
            "?width=0&height=0", "?type=\0", "?camera=nope", "?width=64&height=48&type=edges",
            "?width=" + "9" * 50, "?%zz", "?width=65&height=49&camera=overview"]  # fmt: skip


@st.composite
def http_cases(draw: st.DrawFn, big: bool = False) -> Case:
    n = draw(st.integers(1, 4))
    reqs: list[bytes] = []
    well_formed = 0
    for _ in range(n):
        kind = draw(st.sampled_from(["get", "post", "method", "garbage", "header", "length"]))
        path = draw(st.sampled_from(_PATHS)) + draw(st.sampled_from(_QUERIES))
        if path.startswith("/events"):
            path = "/world"  # a stream never ends: one request of its own, below
        if kind == "get":
            reqs.append(f"GET {path} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
            well_formed += 1
        elif kind == "post":
            body = draw(st.sampled_from([b"{", b'{"command": "power off x"}', b'{"command": 5}',
                                         b"\xff\xfe", b'{"cameraSettings": [1]}', b"null",
                                         b'{"command": "' + b"A" * 3000 + b'"}']))  # fmt: skip
            reqs.append(f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                        f"Content-Length: {len(body)}\r\n\r\n".encode() + body)  # fmt: skip
            well_formed += 1
        elif kind == "method":
            m = draw(st.sampled_from(["PUT", "DELETE", "OPTIONS", "HEAD", "TRACE"]))
            reqs.append(f"{m} {path} HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n".encode())
            well_formed += 1
        elif kind == "garbage":
            reqs.append(draw(st.sampled_from([b"\0\0\0\r\n\r\n", b"GET\r\n\r\n", b"\xff" * 30 + b"\r\n\r\n",
                                              b"GET / HTTP/9.9\r\n\r\n", b"G" * 9000 + b"\r\n\r\n",
                                              # a method the parser does not know is a parse
                                              # error (400) like any garbage, not a 405
                                              b"BREW /world HTTP/1.1\r\nHost: x\r\n\r\n"])))  # fmt: skip
            break  # the server may close after garbage: nothing after it is owed an answer
        elif kind == "header":
            reqs.append(
                b"GET /world HTTP/1.1\r\nX: " + b"h" * draw(st.integers(9000, 40000)) + b"\r\n\r\n"
            )
            break
        else:
            reqs.append(b"POST /dashboard HTTP/1.1\r\nContent-Length: -1\r\n\r\n")
            break
    ending = draw(st.sampled_from(ENDINGS))
    # aiohttp answers a request it cannot parse with 400 and closes; requests pipelined before
    # it in the same read may then go unanswered: only one answer is owed for such a case
    owed = well_formed if len(reqs) == well_formed else min(well_formed, 1)
    slow = draw(st.booleans()) and sum(map(len, reqs)) < 1500
    return Case(reqs, ending, slow, {"well_formed": owed})


_STATUS = re.compile(rb"HTTP/1\.[01] (\d{3}) ")


def exercise_http(ctx: FuzzContext, case: Case) -> None:
    sock = _connect(ctx, "http")
    try:
        if not _send(sock, case, may_close=True):
            return  # closed after a request it refused (aiohttp answers garbage and closes)
        if case.ending in ("close", "reset"):
            _end(sock, case.ending)
            return
        if case.ending == "half-close":
            sock.shutdown(socket.SHUT_WR)
        n = case.meta["well_formed"] or 1
        data = _recv_until(
            sock, lambda d: len(_STATUS.findall(d)) >= n, ctx.reply_timeout + 2.0 * n
        )
        statuses = [int(code) for code in _STATUS.findall(data)]
        assert 500 not in statuses, f"http: {case.describe()}: 500 in {statuses}:\n{data[:600]!r}"
        # aiohttp ends a half-closed connection without answering it: a clean close, allowed
        if case.meta["well_formed"] and case.ending != "half-close":
            assert len(statuses) >= case.meta["well_formed"], (
                f"http: {case.meta['well_formed']} requests, {len(statuses)} responses: {data[:300]!r}"
            )
    finally:
        with contextlib.suppress(OSError):
            sock.close()


# ------------------------------------------------------------------------------ the table
PORTS: dict[
    str, tuple[Callable[[bool], st.SearchStrategy[Case]], Callable[[FuzzContext, Case], None]]
] = {
    "dashboard": (dashboard_cases, exercise_dashboard),
    "gripper": (gripper_cases, exercise_gripper),
    "rtde": (rtde_cases, exercise_rtde),
    "primary": (script_cases, exercise_primary),
    "secondary": (script_cases, exercise_secondary),
    "realtime": (script_cases, exercise_realtime),
    "primary-ro": (script_cases, exercise_primary_ro),
    "secondary-ro": (script_cases, exercise_secondary_ro),
    "realtime-ro": (script_cases, exercise_realtime_ro),
    "http": (http_cases, exercise_http),
}
"""Port -> (strategy factory taking ``big``, exercise)."""
