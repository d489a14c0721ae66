"""Dashboard server (port 29999), PolyScope 5.x: sans-IO line codec and command vocabulary.

Theory of operation
-------------------
On connect the server writes :func:`greeting` unprompted (clients block until it arrives).
Then every command is one ASCII line ending in ``\\n`` (a trailing ``\\r`` is dropped) and gets
exactly one reply line ending in ``\\n``.

:class:`DashboardConnection` only splits lines and recognises commands: ``next_event()``
returns a :class:`Command` naming the entry of :data:`COMMANDS` that matched, its argument and
the raw line. The codec decides nothing about robot state: the server asks the controller what
happened and renders the reply from the :class:`Reply` templates (or the ``format_*`` helpers)
with :func:`render` / :func:`reply`.

Matching: the command words are compared case-insensitively with UR's spellings (whether the
real server is case-sensitive is unverified; real clients always send the exact spelling), the
longest command name wins (``load installation x`` is not ``load``), and a command that takes
an argument is its name, one space, then the argument (``popup``/``addToLog`` may have an empty
one; the server then owes ``No log message to add``). A command a given PolyScope version does
not know yet (``version`` before 5.13) is unknown when the connection was built for that
version.

Errors, all non-fatal, raised as :class:`ProtocolError` with the reply line owed:

* an unknown command -> ``could not understand: '<line as received>'``;
* a line longer than :data:`MAX_LINE` -> the same reply (with the line cut short); the rest of
  that line, up to its newline, is skipped.

Blank lines are skipped without a reply (a client that sends ``"cmd\\n\\n"`` must not get two
answers). A partial line left at EOF is dropped, then ``CLOSED`` is returned.

``quit`` is an ordinary command: the server replies ``Disconnected`` and closes.
"""

from __future__ import annotations

import enum
import functools
import math
import posixpath
from dataclasses import dataclass

from rtde_emu.protocol._buffer import LineReader, LineTooLong
from rtde_emu.protocol.errors import ProtocolError
from rtde_emu.state import SOFTWARE_VERSION, RobotMode, RuntimeState, SafetyMode
from rtde_emu.versions import Since

__all__ = [
    "CLOSED",
    "COMMANDS",
    "GREETING",
    "MAX_LINE",
    "NEED_DATA",
    "UNNAMED_PROGRAM",
    "ArgKind",
    "Command",
    "CommandSpec",
    "DashboardConnection",
    "EMULATOR_COMMANDS",
    "EmuReply",
    "Reply",
    "Signal",
    "find_command",
    "format_bool",
    "format_is_program_saved",
    "format_polyscope_version",
    "format_program_state",
    "format_robotmode",
    "format_running",
    "format_safetymode",
    "format_safetystatus",
    "greeting",
    "not_understood",
    "render",
    "reply",
]

GREETING = "Connected: Universal Robots Dashboard Server"
MAX_LINE = 4096
"""Longest command line accepted, newline included."""
UNNAMED_PROGRAM = "<unnamed>"
_BUFFER_CAP = 1 << 20
_ECHO_LIMIT = 200


class Signal(enum.Enum):
    """Non-event results of :meth:`DashboardConnection.next_event`."""

    NEED_DATA = enum.auto()
    CLOSED = enum.auto()


NEED_DATA = Signal.NEED_DATA
CLOSED = Signal.CLOSED


class Reply(enum.StrEnum):
    """Reply line templates (without the newline), UR's exact wording.

    Placeholders are ``str.format`` fields; :func:`render` fills them. Sources: UR's e-Series
    Dashboard Server document (2022), real-robot logs and ur_client_library's expected
    patterns (where the two disagree, the client's pattern is used).
    """

    # program control
    LOADING_PROGRAM = "Loading program: {path}"
    FILE_NOT_FOUND = "File not found: {path}"
    ERROR_LOADING_PROGRAM = "Error while loading program: {path}"
    # the emulator adds why (for a .urp: which node, at which line and column of the XML)
    ERROR_LOADING_PROGRAM_BECAUSE = "Error while loading program: {path}: {reason}"
    STARTING_PROGRAM = "Starting program"
    STOPPED = "Stopped"
    PAUSING_PROGRAM = "Pausing program"
    FAILED_TO_EXECUTE = "Failed to execute: {command}"
    PROGRAM_RUNNING = "Program running: {value}"
    LOADED_PROGRAM = "Loaded program: {path}"
    NO_PROGRAM_LOADED = "No program loaded"
    PROGRAM_SAVED = "{value} {name}"
    PROGRAM_STATE = "{state} {name}"
    # session
    DISCONNECTED = "Disconnected"
    SHUTTING_DOWN = "Shutting down"
    # popups and log
    SHOWING_POPUP = "showing popup"
    CLOSING_POPUP = "closing popup"
    ADDED_LOG_MESSAGE = "Added log message"
    NO_LOG_MESSAGE = "No log message to add"
    LOG_SAVED = "Log saved to disk"
    # robot state
    ROBOTMODE = "Robotmode: {mode}"
    SAFETYMODE = "Safetymode: {mode}"
    SAFETYSTATUS = "Safetystatus: {status}"
    POWERING_ON = "Powering on"
    POWERING_OFF = "Powering off"
    BRAKE_RELEASING = "Brake releasing"
    PROTECTIVE_STOP_RELEASING = "Protective stop releasing"
    CANNOT_UNLOCK_PROTECTIVE_STOP = (
        "Cannot unlock protective stop until 5s after occurrence. "
        "Always inspect cause of protective stop before unlocking"
    )
    CLOSING_SAFETY_POPUP = "closing safety popup"
    RESTARTING_SAFETY = "Restarting safety"
    # installation
    LOADING_INSTALLATION = "Loading installation: {path}"
    FAILED_TO_LOAD_INSTALLATION = "Failed to load installation: {path}"
    # information
    POLYSCOPE_VERSION = "URSoftware {version} ({date})"
    VERSION = "{version}"
    IS_IN_REMOTE_CONTROL = "{value}"
    SERIAL_NUMBER = "{serial}"
    ROBOT_MODEL = "{model}"
    # operational mode (ur_client_library's wording; the 2022 document differs)
    OPERATIONAL_MODE = "{mode}"
    OPERATIONAL_MODE_SET = "Operational mode {mode} is set"
    OPERATIONAL_MODE_SET_FAILED = "Failed setting operational mode: {mode}"
    OPERATIONAL_MODE_CLEARED = (
        "No longer controlling the operational mode. Current operational mode: '{mode}'."
    )
    # CB3 user roles
    SETTING_USER_ROLE = "Setting user role: {role}"
    SETTING_USER_ROLE_FAILED = "Failed setting user role: {role}"
    USER_ROLE = "{role}"
    # support
    FLIGHT_REPORT_GENERATED = "Flight Report generated with id: {report_id}"
    SUPPORT_FILE_GENERATED = "Completed successfully: {file}"
    # errors
    NOT_UNDERSTOOD = "could not understand: '{command}'"
    NOT_IN_REMOTE_CONTROL = (
        "Command is not allowed due to safety reasons, please switch robot to "
        "Remote Control mode and reconnect to port 29999"
    )


class EmuReply(enum.StrEnum):
    """Replies of the emulator's own fault-injection commands (:data:`EMULATOR_COMMANDS`)."""

    PROTECTIVE_STOP_TRIGGERED = "Protective stop triggered"
    SAFEGUARD_STOP_TRIGGERED = "Safeguard stop triggered"
    SAFEGUARD_STOP_RESET = "Safeguard stop reset"
    EMERGENCY_STOP_TRIGGERED = "Emergency stop triggered"
    EMERGENCY_STOP_RELEASED = "Emergency stop released"
    DROPPED_CONNECTIONS = "Dropped {count} connections"
    DELAYING_RTDE = "Delaying RTDE stream for {seconds} s"
    RECORDING_STARTED = "Recording to {path}"
    RECORDING_STOPPED = "Recording stopped: {samples} samples in {path}"
    RECORDING_FAILED = "Recording failed: {reason}"
    RESET = "Robot reset to its start state"  # emu reset (no UR command does this)
    PUSHING = "Pushing the TCP with {wrench}"
    FAILED = "Failed to execute: {command}"


class ArgKind(enum.Enum):
    """Whether a command carries text after its name."""

    NONE = enum.auto()
    REQUIRED = enum.auto()
    OPTIONAL = enum.auto()


@dataclass(frozen=True, slots=True, kw_only=True)
class CommandSpec:
    """One row of the e-series dashboard command table.

    ``remote_only``: refused with :attr:`Reply.NOT_IN_REMOTE_CONTROL` in Local control.
    ``since``: first PolyScope 5 version (major, minor) that knows the command (``None``:
    CB3 only); ``cb3``: first PolyScope 3 version (``None``: e-series only). The minimum
    versions are ur_client_library's (``DashboardClientImplG5``, written against URSim of both
    generations); PolyScope X has no dashboard server.
    """

    name: str
    arg: ArgKind
    remote_only: bool
    since: tuple[int, int] | None
    success: tuple[enum.StrEnum, ...]
    failure: tuple[enum.StrEnum, ...] = ()
    cb3: tuple[int, int] | None = None

    @property
    def availability(self) -> Since:
        """This command's row of the version table (``versions.py``)."""
        return Since(cb3=self.cb3, e_series=self.since, polyscope_x=None)


def _c(
    name: str,
    success: enum.StrEnum | tuple[enum.StrEnum, ...],
    failure: enum.StrEnum | tuple[enum.StrEnum, ...] = (),
    *,
    arg: ArgKind = ArgKind.NONE,
    remote: bool = False,
    since: tuple[int, int] | None = (5, 0),
    cb3: tuple[int, int] | None = None,
) -> CommandSpec:
    ok = success if isinstance(success, tuple) else (success,)
    bad = failure if isinstance(failure, tuple) else (failure,)
    return CommandSpec(
        name=name, arg=arg, remote_only=remote, since=since, success=ok, failure=bad, cb3=cb3
    )


_REQ = ArgKind.REQUIRED
_OPT = ArgKind.OPTIONAL
_R = Reply

COMMANDS: dict[str, CommandSpec] = {
    spec.name: spec
    for spec in (
        _c(
            "load",
            _R.LOADING_PROGRAM,
            (_R.FILE_NOT_FOUND, _R.ERROR_LOADING_PROGRAM, _R.ERROR_LOADING_PROGRAM_BECAUSE),
            arg=_REQ,
            remote=True,
            cb3=(1, 4),
        ),
        _c("play", _R.STARTING_PROGRAM, _R.FAILED_TO_EXECUTE, remote=True, cb3=(1, 4)),
        _c("stop", _R.STOPPED, _R.FAILED_TO_EXECUTE, remote=True, cb3=(1, 4)),
        _c("pause", _R.PAUSING_PROGRAM, _R.FAILED_TO_EXECUTE, remote=True, cb3=(1, 4)),
        _c("quit", _R.DISCONNECTED, cb3=(1, 4)),
        _c("shutdown", _R.SHUTTING_DOWN, cb3=(1, 4)),
        _c("running", _R.PROGRAM_RUNNING, cb3=(1, 6)),
        _c("robotmode", _R.ROBOTMODE, cb3=(1, 6)),
        _c("get loaded program", _R.LOADED_PROGRAM, _R.NO_PROGRAM_LOADED, cb3=(1, 6)),
        _c("popup", _R.SHOWING_POPUP, arg=_OPT, cb3=(1, 6)),
        _c("close popup", _R.CLOSING_POPUP, cb3=(1, 6)),
        _c("addToLog", _R.ADDED_LOG_MESSAGE, _R.NO_LOG_MESSAGE, arg=_OPT, cb3=(1, 8)),
        _c("isProgramSaved", _R.PROGRAM_SAVED, cb3=(1, 8)),
        _c("programState", _R.PROGRAM_STATE, cb3=(1, 8)),
        _c("PolyscopeVersion", _R.POLYSCOPE_VERSION, cb3=(1, 8)),
        _c("version", _R.VERSION, since=(5, 13)),
        _c(
            "setUserRole",
            _R.SETTING_USER_ROLE,
            _R.SETTING_USER_ROLE_FAILED,
            arg=_REQ,
            since=None,
            cb3=(3, 1),
        ),
        _c("getUserRole", _R.USER_ROLE, since=None, cb3=(3, 1)),
        _c(
            "set operational mode",
            _R.OPERATIONAL_MODE_SET,
            _R.OPERATIONAL_MODE_SET_FAILED,
            arg=_REQ,
        ),
        _c("get operational mode", _R.OPERATIONAL_MODE, since=(5, 6)),
        _c("clear operational mode", _R.OPERATIONAL_MODE_CLEARED),
        _c("power on", _R.POWERING_ON, remote=True, cb3=(3, 0)),
        _c("power off", _R.POWERING_OFF, remote=True, cb3=(3, 0)),
        _c("brake release", _R.BRAKE_RELEASING, remote=True, cb3=(3, 0)),
        _c("safetymode", _R.SAFETYMODE, cb3=(3, 0)),
        _c("safetystatus", _R.SAFETYSTATUS, since=(5, 4)),
        _c(
            "unlock protective stop",
            _R.PROTECTIVE_STOP_RELEASING,
            _R.CANNOT_UNLOCK_PROTECTIVE_STOP,
            remote=True,
            cb3=(3, 1),
        ),
        _c("close safety popup", _R.CLOSING_SAFETY_POPUP, remote=True, cb3=(3, 1)),
        _c(
            "load installation",
            _R.LOADING_INSTALLATION,
            (_R.FILE_NOT_FOUND, _R.FAILED_TO_LOAD_INSTALLATION),
            arg=_REQ,
            remote=True,
            cb3=(3, 2),
        ),
        _c("restart safety", _R.RESTARTING_SAFETY, remote=True, since=(5, 1), cb3=(3, 7)),
        _c("is in remote control", _R.IS_IN_REMOTE_CONTROL, since=(5, 6)),
        _c("get serial number", _R.SERIAL_NUMBER, since=(5, 6), cb3=(3, 12)),
        _c("get robot model", _R.ROBOT_MODEL, since=(5, 6), cb3=(3, 12)),
        _c(
            "generate flight report",
            _R.FLIGHT_REPORT_GENERATED,
            arg=_OPT,
            since=(5, 8),
            cb3=(3, 13),
        ),
        _c("generate support file", _R.SUPPORT_FILE_GENERATED, arg=_REQ, since=(5, 8), cb3=(3, 13)),
        _c("saveLog", _R.LOG_SAVED, since=(5, 8), cb3=(3, 13)),
    )
}
"""Command name as matched -> its spec, with the first CB3 (``cb3``) and e-series (``since``)
version that knows it. A command the emulated version does not know gets the unknown-command
reply: CB3-only setUserRole/getUserRole on 5.x, safetystatus or the operational-mode commands
on 3.x."""

_E = EmuReply
EMULATOR_COMMANDS: dict[str, CommandSpec] = {
    spec.name: spec
    for spec in (
        _c("emu protective stop", _E.PROTECTIVE_STOP_TRIGGERED, arg=_OPT),
        _c("emu safeguard stop", _E.SAFEGUARD_STOP_TRIGGERED, _E.FAILED, arg=_OPT),
        _c("emu safeguard reset", _E.SAFEGUARD_STOP_RESET, _E.FAILED),
        _c("emu emergency stop", _E.EMERGENCY_STOP_TRIGGERED, _E.FAILED, arg=_OPT),
        _c("emu emergency release", _E.EMERGENCY_STOP_RELEASED, _E.FAILED),
        _c("emu drop connections", _E.DROPPED_CONNECTIONS, _E.FAILED, arg=_OPT),
        _c("emu delay rtde", _E.DELAYING_RTDE, _E.FAILED, arg=_REQ),
        _c("emu record start", _E.RECORDING_STARTED, _E.RECORDING_FAILED, arg=_OPT),
        _c("emu record stop", _E.RECORDING_STOPPED, _E.RECORDING_FAILED),
        _c("emu reset", _E.RESET),
        _c("emu push", _E.PUSHING, _E.FAILED, arg=_REQ),
    )
}
"""Fault injection, a capability the real controller lacks: commands no UR client sends (all
start with ``emu``), accepted in local control too. ``emu protective stop [reason]``,
``emu safeguard stop [reason]`` / ``emu safeguard reset``, ``emu emergency stop [reason]`` /
``emu emergency release``, and ``emu drop connections [rtde|realtime|primary|secondary|
gripper|dashboard|all]`` (default ``all``, the asking connection excepted). Not faults but
emulator tools: ``emu record start [NAME]`` / ``emu record stop`` (a CSV recording of the
robot's state, server/recorder.py), and ``emu reset``: the robot back to its start state (joints,
modes, registers and I/O, gripper, TCP, payload, objects; controller ``reset``) with its
clients connected. UR has no such command; its reply, "Robot reset to its start state", is
the emulator's own, in the style of the other ``emu`` replies. ``emu push FX FY FZ [TX TY TZ]
[SECONDS]``: an external
wrench on the TCP (base frame, N and Nm) for SECONDS of robot time, or until the next push
(``emu push 0 0 0`` takes it away): a hand for freedrive, a collision for a program's
force checks (controller/force.py)."""


def parse_push(argument: str) -> tuple[tuple[float, ...], float | None]:
    """``FX FY FZ [TX TY TZ] [SECONDS]`` -> (six wrench values, seconds or None).

    Raises:
        ValueError: not 3, 4, 6 or 7 finite numbers, or a negative duration.
    """
    vals = [float(v) for v in argument.replace(",", " ").split()]
    if len(vals) not in (3, 4, 6, 7) or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"push needs FX FY FZ [TX TY TZ] [SECONDS], got {argument!r}")
    seconds = vals.pop() if len(vals) in (4, 7) else None
    if seconds is not None and seconds <= 0.0:
        raise ValueError("push duration must be positive")
    wrench = tuple(vals) + (0.0,) * (6 - len(vals))
    return wrench, seconds


_ALL_COMMANDS: dict[str, CommandSpec] = {**COMMANDS, **EMULATOR_COMMANDS}

# Longest names first, so that "load installation" is tried before "load".
_BY_LENGTH: tuple[tuple[str, CommandSpec], ...] = tuple(
    sorted(((name.lower(), spec) for name, spec in _ALL_COMMANDS.items()), key=lambda t: -len(t[0]))
)


@dataclass(frozen=True, slots=True, kw_only=True)
class Command:
    """A recognised command line.

    ``name`` is the :data:`COMMANDS` key (UR's spelling), ``argument`` the text after the name
    with surrounding whitespace removed (``""`` if none), ``raw`` the line as received
    without its line ending.
    """

    name: str
    argument: str
    raw: str

    def __post_init__(self) -> None:
        if self.name not in _ALL_COMMANDS:
            raise ValueError(f"unknown dashboard command {self.name!r}")

    @property
    def spec(self) -> CommandSpec:
        return _ALL_COMMANDS[self.name]


@functools.lru_cache(maxsize=16)
def _known_at(version: tuple[int, int]) -> frozenset[str]:
    """The commands the controller of ``version`` knows (the emulator's own on every one)."""
    return frozenset(
        spec.name
        for _, spec in _BY_LENGTH
        if spec.name in EMULATOR_COMMANDS or spec.availability.available(version)
    )


def find_command(line: str, version: tuple[int, int] | None = None) -> Command | None:
    """Match one line (without line ending) against the table; ``None`` if unknown.

    Args:
        line: the command line.
        version: emulated PolyScope (major, minor); commands newer than it are unknown.
            ``None`` accepts the whole table.
    """
    text = line.strip()
    lowered = text.lower()
    known = None if version is None else _known_at(tuple(version))
    for name, spec in _BY_LENGTH:
        exact = lowered == name
        if not exact and not (spec.arg is not ArgKind.NONE and lowered.startswith(name + " ")):
            continue
        if known is not None and spec.name not in known:
            continue
        if exact:
            if spec.arg is ArgKind.REQUIRED:
                return None
            return Command(name=spec.name, argument="", raw=line)
        argument = text[len(name) + 1 :].strip()
        if spec.arg is ArgKind.REQUIRED and not argument:
            return None
        return Command(name=spec.name, argument=argument, raw=line)
    return None


class DashboardConnection:
    """Sans-IO parser for one client connection to port 29999.

    Args:
        version: emulated PolyScope (major, minor), to hide commands it does not know
            (default: the emulator's default 5.x); ``None`` accepts every command in
            :data:`COMMANDS`, of every generation.
    """

    def __init__(self, version: tuple[int, int] | None = SOFTWARE_VERSION[:2]) -> None:
        self.version = version
        self._lines = LineReader(MAX_LINE, _BUFFER_CAP)

    @staticmethod
    def greeting() -> bytes:
        """The banner written on connect."""
        return reply(GREETING)

    def receive_data(self, data: bytes) -> None:
        """Feed bytes from the transport; ``b""`` means the peer closed its side."""
        self._lines.feed(data)

    def next_event(self) -> Command | Signal:
        """The next command, ``NEED_DATA`` or ``CLOSED``.

        Raises:
            ProtocolError: (non-fatal) for an unknown command or an over-long line; ``reply``
                holds the ``could not understand: '...'`` line owed to the client.
        """
        while True:
            try:
                line = self._lines.next_line()
            except LineTooLong as exc:
                raise _too_long(exc.head) from None
            if line is None:
                return CLOSED if self._lines.closed else NEED_DATA
            text = _decode(line)
            if not text.strip():
                continue
            command = find_command(text, self.version)
            if command is None:
                raise ProtocolError(
                    f"unknown dashboard command {text!r}", reply=not_understood(text)
                )
            return command


def _decode(line: bytes) -> str:
    text = line.decode("utf-8", "replace")
    if text.endswith("\n"):
        text = text[:-1]
    if text.endswith("\r"):
        text = text[:-1]
    return text


def _too_long(head: bytes) -> ProtocolError:
    text = _decode(head[:_ECHO_LIMIT]) + "..."
    return ProtocolError(
        f"dashboard command line longer than {MAX_LINE} bytes", reply=not_understood(text)
    )


# ---------------------------------------------------------------------- replies


def reply(text: str) -> bytes:
    """One reply line: ``text`` plus ``\\n`` (embedded line breaks become spaces)."""
    clean = text.replace("\r", " ").replace("\n", " ")
    return (clean + "\n").encode("utf-8", "replace")


def render(template: enum.StrEnum, **fields: object) -> bytes:
    """Fill a :class:`Reply` template and frame it as a reply line."""
    return reply(template.format(**fields))


def greeting() -> bytes:
    """The banner written on connect: ``Connected: Universal Robots Dashboard Server\\n``."""
    return reply(GREETING)


def not_understood(command: str) -> bytes:
    """``could not understand: '<command>'`` for a line the server does not know."""
    return render(Reply.NOT_UNDERSTOOD, command=command)


def format_bool(value: bool) -> str:
    """Dashboard booleans are lowercase: ``true`` / ``false``."""
    return "true" if value else "false"


def format_running(running: bool) -> str:
    """``Program running: true`` / ``Program running: false``."""
    return Reply.PROGRAM_RUNNING.format(value=format_bool(running))


def format_robotmode(mode: RobotMode) -> str:
    """``Robotmode: RUNNING`` etc."""
    return Reply.ROBOTMODE.format(mode=RobotMode(mode).name)


# safetymode (deprecated) shows every safeguard-type stop as SAFEGUARD_STOP; safetystatus
# tells them apart.
_SAFETYMODE_NAMES: dict[SafetyMode, str] = {
    SafetyMode.AUTOMATIC_MODE_SAFEGUARD_STOP: "SAFEGUARD_STOP",
    SafetyMode.SYSTEM_THREE_POSITION_ENABLING_STOP: "SAFEGUARD_STOP",
}


def format_safetymode(mode: SafetyMode) -> str:
    """``Safetymode: NORMAL`` etc."""
    mode = SafetyMode(mode)
    return Reply.SAFETYMODE.format(mode=_SAFETYMODE_NAMES.get(mode, mode.name))


def format_safetystatus(status: SafetyMode) -> str:
    """``Safetystatus: NORMAL`` etc. (includes AUTOMATIC_MODE_SAFEGUARD_STOP ...)."""
    return Reply.SAFETYSTATUS.format(status=SafetyMode(status).name)


# programState knows only STOPPED, PLAYING and PAUSED; the transient RTDE states map onto
# the state they are heading for.
_PROGRAM_STATE_NAMES: dict[RuntimeState, str] = {
    RuntimeState.STOPPING: "STOPPED",
    RuntimeState.STOPPED: "STOPPED",
    RuntimeState.PLAYING: "PLAYING",
    RuntimeState.PAUSING: "PAUSED",
    RuntimeState.PAUSED: "PAUSED",
    RuntimeState.RESUMING: "PLAYING",
}


def format_program_state(state: RuntimeState, program: str = "") -> str:
    """``STOPPED <unnamed>`` with nothing loaded, else ``PLAYING foo.urp`` (file name only)."""
    name = posixpath.basename(program.rstrip("/")) if program else ""
    return Reply.PROGRAM_STATE.format(
        state=_PROGRAM_STATE_NAMES[RuntimeState(state)], name=name or UNNAMED_PROGRAM
    )


def format_is_program_saved(saved: bool, program: str = "") -> str:
    """``true foo.urp`` / ``false <unnamed>`` (ur_client_library matches ``(true|false) .*``)."""
    name = posixpath.basename(program.rstrip("/")) if program else ""
    return Reply.PROGRAM_SAVED.format(value=format_bool(saved), name=name or UNNAMED_PROGRAM)


def format_polyscope_version(
    major: int, minor: int, bugfix: int, build: int, date: str = "Jan 24 2022"
) -> str:
    """``URSoftware 5.11.9.1010452 (Jan 24 2022)``."""
    return Reply.POLYSCOPE_VERSION.format(version=f"{major}.{minor}.{bugfix}.{build}", date=date)
