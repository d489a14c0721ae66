"""pytest plugin: an emulated UR robot as a fixture, for tests of your own robot code.

Installed with the package (entry point ``pytest11``), so a test can simply ask for it::

    def test_my_pick(ur_robot):
        my_pick(ur_robot.host)                       # your ISCoin / ur_rtde code, unmodified
        assert ur_robot.state()["robot"]["gripper"]["obj"] == 2

Fixtures
--------
``ur_robot``
    A fresh ``rtde-emu`` process for the test, on a free loopback address 127.0.0.N (every
    port of a real controller, so clients keep their hard-coded ports). It serves when the
    test starts and is stopped afterwards. Its handle (:class:`URRobot`) has ``host``,
    ``dashboard(cmd)``, ``state()`` (the ``/world`` JSON), ``fault(kind)``, ``wait_for()`` and
    ``log()``. If the test fails, the robot's log is attached to the report.
``ur_robot_session``
    One robot shared by all the tests of a session (of each pytest-xdist worker): boots once,
    state carries over from test to test. The log attached to a failing test is the part
    written during that test.
``ur_robot_clean``
    The session's shared robot, reset to its start state (dashboard ``emu reset``) before the
    test: joints, modes, registers and I/O, gripper, TCP, payload and the scene's objects as
    at boot, no program running or loaded, in well under a second instead of a fresh boot.
    What a reset keeps: robot time, open client connections, and the process's command line.
``ur_robot_factory``
    ``ur_robot_factory(cold_boot=True, ...)`` starts robots with other settings; all stop
    at the end of the test (``ur_robot_factory(robot="ur10e")`` and ``(robot="ur3")`` in one
    test: a UR10e and a CB3 UR3 side by side).

Settings, in increasing priority: command-line options (``--ur-robot``, ``--ur-scene``,
``--ur-cold-boot``, ``--ur-polyscope-version``, ``--ur-physics``, ``--ur-arg``), a test's
``@pytest.mark.ur_robot(robot="ur10e", cold_boot=True, physics="kinematic", ...)``, the
factory's arguments. ``robot`` is the arm by URSim's model name (ur3e, the default, ur5e, ur10e,
ur20, ur5, ...; ``rtde-emu --robot``); the handle's ``model`` is its
:class:`~rtde_emu.physics.robots.RobotModel` (``ur_robot.model.reach_m``).

Parallel runs (``pytest -n 4``) and other test runs on the same machine are safe: an address
is claimed with an exclusive lock file in the temporary directory before any of its ports is
checked, and a start that still loses a port race moves to the next address.

The launcher
------------
The fixtures' way of starting a robot is public, for benchmarks and harnesses of your own:
:func:`launch` starts ``python -m rtde_emu --host H ...`` and waits until its dashboard
greets; :func:`spawn` and :func:`wait_serving` are its two halves (``rtde-emu cell``, a robot
without a dashboard); :func:`claim_host` / :func:`try_claim` hand out addresses with the
fixtures' locks, :func:`stop_process` ends a process.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Literal

import pytest

from rtde_emu.physics.robots import MODELS, RobotModel, robot_model

try:
    import fcntl
except ImportError:  # not POSIX: port checks only
    fcntl = None  # type: ignore[assignment]

PORTS = (29999, 30001, 30002, 30003, 30004, 30011, 30012, 30013, 63352, 4242)
DASHBOARD_PORT = 29999
GREETING = b"Connected: Universal Robots Dashboard Server"
READY_LINE = b"Ctrl-C to stop"
"""The banner's last line: printed once every port serves (``rtde-emu cell``: once an arm)."""
BOOT_TIMEOUT_S = 60.0
LOG_LINES_ON_FAILURE = 400
LOG_SETTLE_S = 0.3
"""A failing test's robot log is read this long after the failure (events come at 10 Hz)."""
FAULTS = {
    "protective-stop": "emu protective stop",
    "safeguard-stop": "emu safeguard stop",
    "safeguard-reset": "emu safeguard reset",
    "emergency-stop": "emu emergency stop",
    "emergency-release": "emu emergency release",
    "drop-connections": "emu drop connections",
    "delay-rtde": "emu delay rtde",
    "reset": "emu reset",
    "push": "emu push",
}
_ROBOTS_KEY = pytest.StashKey[list[tuple["URRobot", int]]]()


class RobotDidNotStart(RuntimeError):
    """rtde-emu exited or did not serve in time; the message holds its output."""


# ---------------------------------------------------------------------------- addresses
def _port_free(host: str, port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def ports_free(host: str) -> bool:
    """None of a robot's ports (:data:`PORTS`) is taken on ``host``."""
    return all(_port_free(host, p) for p in PORTS)


@dataclass
class Claim:
    """An address held for one robot (a lock file) until :meth:`release`."""

    host: str
    lock: IO[bytes] | None

    def release(self) -> None:
        if self.lock is not None:
            self.lock.close()  # closing the file drops the lock
            self.lock = None


def try_claim(host: str) -> Claim | None:
    """``host`` for a robot, or None if another run holds it or one of its ports is taken."""
    lock = _lock(host)
    if lock is False:
        return None
    if ports_free(host):
        return Claim(host, lock)
    if lock is not None:
        lock.close()
    return None


def claim_host(first: int = 2) -> Claim:
    """A loopback address 127.0.0.N that no other robot uses, held until ``release()``."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    start = first + (int(worker[2:]) * 17 if worker[2:].isdigit() else 0)  # spread workers
    for k in range(250):
        claim = try_claim(f"127.0.0.{2 + (start - 2 + k) % 252}")
        if claim is not None:
            return claim
    raise RuntimeError("no free loopback address 127.0.0.2 .. 127.0.0.253 for a robot")


def _lock(host: str) -> IO[bytes] | None | Literal[False]:
    """An exclusive lock on ``host`` (None without fcntl), or False if another holds it."""
    if fcntl is None:
        return None
    f = open(Path(tempfile.gettempdir()) / f"rtde-emu-{host}.lock", "wb")  # noqa: SIM115
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return False
    return f


# ---------------------------------------------------------------------------- the launcher
def spawn(
    args: Sequence[str],
    *,
    log_path: Path | None = None,
    python: str = sys.executable,
    **popen: Any,
) -> subprocess.Popen[bytes]:
    """``python -m rtde_emu ARGS``, its output (stdout and stderr) in ``log_path``; without
    one, where ``popen`` sends it (discarded by default). ``popen`` goes to
    :class:`subprocess.Popen` (``cwd``, ``env``, ...)."""
    cmd = [python, "-m", "rtde_emu", *args]
    if log_path is None:
        popen.setdefault("stdout", subprocess.DEVNULL)
        popen.setdefault("stderr", subprocess.DEVNULL)
        return subprocess.Popen(cmd, **popen)
    with log_path.open("wb") as out:
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, **popen)


def greets(host: str, timeout: float = 2.0) -> bool:
    """A new connection to the dashboard on ``host`` gets its greeting."""
    try:
        with socket.create_connection((host, DASHBOARD_PORT), timeout=min(timeout, 0.5)) as s:
            s.settimeout(timeout)
            return s.recv(64).startswith(GREETING)
    except OSError:
        return False


def wait_serving(
    process: subprocess.Popen[Any],
    hosts: Sequence[str],
    *,
    log_path: Path | None = None,
    ready_lines: int = 1,
    timeout: float = BOOT_TIMEOUT_S,
    poll_s: float = 0.05,
) -> bool:
    """Wait until the dashboard of every one of ``hosts`` greets and, with a ``log_path``, the
    log holds ``ready_lines`` banners (:data:`READY_LINE`, which follows the listeners by a
    moment). False if the process exits or ``timeout`` seconds pass first.

    No ``hosts`` waits for the banner alone (a robot without a dashboard: PolyScope X)."""
    deadline = time.monotonic() + timeout
    waiting = list(hosts)
    while time.monotonic() < deadline and process.poll() is None:
        waiting = [h for h in waiting if not greets(h)]
        if not waiting and (
            log_path is None or log_path.read_bytes().count(READY_LINE) >= ready_lines
        ):
            return True
        time.sleep(poll_s)
    return False


def launch(
    host: str,
    *args: str,
    log_path: Path | None = None,
    timeout: float = BOOT_TIMEOUT_S,
    poll_s: float = 0.05,
    **popen: Any,
) -> subprocess.Popen[bytes]:
    """Start ``python -m rtde_emu --host HOST ARGS`` and wait until its dashboard greets
    (:func:`spawn`, :func:`wait_serving`); the running process. ``popen`` goes to
    :func:`spawn` (``python``, ``cwd``, ...).

    Raises :class:`RobotDidNotStart` if a robot already serves on ``host``, or with the
    emulator's output if it exits or does not serve within ``timeout`` seconds. Without a
    ``log_path`` the output goes to an unnamed temporary file, read only for that message.
    """
    if greets(host):  # its dashboard would answer for the new one
        raise RobotDidNotStart(f"a robot already serves on {host}; pick another address")
    with tempfile.TemporaryFile() as scratch:
        if log_path is None:
            popen.setdefault("stdout", scratch)
            popen.setdefault("stderr", subprocess.STDOUT)
        proc = spawn(["--host", host, *args], log_path=log_path, **popen)
        if wait_serving(proc, [host], log_path=log_path, timeout=timeout, poll_s=poll_s):
            return proc
        stop_process(proc)
        scratch.seek(0)
        out = log_path.read_bytes() if log_path is not None else scratch.read()
    raise RobotDidNotStart(
        f"rtde-emu --host {host} {' '.join(args)} did not serve (exit status "
        f"{proc.returncode}):\n{out.decode(errors='replace')}"
    )


def stop_process(process: subprocess.Popen[Any], timeout: float = 5.0) -> int | None:
    """SIGTERM, then SIGKILL after ``timeout`` seconds; the exit code."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


# ---------------------------------------------------------------------------- the robot
@dataclass(frozen=True)
class RobotOptions:
    """How to start a robot (each maps to an ``rtde-emu`` option)."""

    robot: str | None = None  # URSim's model name; None: rtde-emu's default (ur3e)
    scene: Path | None = None
    cold_boot: bool = False
    polyscope_version: str | None = None
    physics: str | None = None
    args: tuple[str, ...] = ()

    def argv(self) -> list[str]:
        out: list[str] = []
        if self.robot is not None:
            out += ["--robot", self.robot]
        if self.scene is not None:
            out += ["--scene", str(self.scene)]
        if self.cold_boot:
            out.append("--cold-boot")
        if self.polyscope_version:
            out += ["--polyscope-version", self.polyscope_version]
        if self.physics:
            out += ["--physics", self.physics]
        return out + list(self.args)

    def merged(self, **kw: Any) -> RobotOptions:
        args = tuple(kw.pop("args", ()))
        known = {k: v for k, v in kw.items() if v is not None}
        unknown = set(known) - {"robot", "scene", "cold_boot", "polyscope_version", "physics"}
        if unknown:
            raise TypeError(f"unknown robot option(s): {', '.join(sorted(unknown))}")
        if "robot" in known:  # a wrong name fails here, not as a robot that does not boot
            known["robot"] = robot_model(str(known["robot"])).key
        if "scene" in known:
            known["scene"] = Path(known["scene"])
        return RobotOptions(**{**self.__dict__, **known, "args": self.args + args})


@dataclass
class URRobot:
    """A running ``rtde-emu`` process on its own loopback address."""

    host: str
    process: subprocess.Popen[bytes]
    log_path: Path
    options: RobotOptions = field(default_factory=RobotOptions)
    _claim: Claim | None = None

    @property
    def model(self) -> RobotModel:
        """The arm this robot emulates (its ``--robot``; UR3e by default)."""
        return robot_model(self.options.robot or "ur3e")

    @property
    def url(self) -> str:
        """The HTTP side (camera, ``/world``, live view) of this robot."""
        return f"http://{self.host}:4242"

    def log(self) -> str:
        """Everything the emulator printed: banner, events, warnings, log lines."""
        return self.log_path.read_text(errors="replace")

    def dashboard(self, command: str, timeout: float = 10.0) -> str:
        """Send one dashboard (29999) command; its reply line without the newline."""
        with (
            socket.create_connection((self.host, 29999), timeout=timeout) as s,
            s.makefile("rb") as f,
        ):
            f.readline()  # greeting
            s.sendall(command.encode() + b"\n")
            return f.readline().decode(errors="replace").rstrip("\n")

    def fault(self, kind: str, arg: str = "") -> str:
        """Inject a fault: ``protective-stop``, ``safeguard-stop``, ``safeguard-reset``,
        ``emergency-stop``, ``emergency-release``, ``drop-connections [PORT]``,
        ``delay-rtde SECONDS``, ``push FX FY FZ [TX TY TZ] [SECONDS]``. Returns the dashboard's
        reply; raises if it refused."""
        if kind not in FAULTS:
            raise ValueError(f"unknown fault {kind!r}; one of {', '.join(FAULTS)}")
        reply = self.dashboard(f"{FAULTS[kind]} {arg}".strip())
        if reply.startswith("Failed"):
            raise RuntimeError(f"{kind}: {reply}")
        return reply

    def reset(self) -> str:
        """Put the robot back in its start state (dashboard ``emu reset``: joints, modes,
        registers, I/O, gripper, TCP, payload, objects; program stopped); clients stay
        connected. Returns the dashboard's reply; raises if it refused."""
        return self.fault("reset")

    def push(
        self,
        fx: float,
        fy: float,
        fz: float,
        tx: float = 0.0,
        ty: float = 0.0,
        tz: float = 0.0,
        seconds: float | None = None,
    ) -> str:
        """An external wrench on the TCP (base frame, N and Nm) for ``seconds`` of robot time
        (None: until the next push; zeros take it away): ``emu push``."""
        args = " ".join(f"{v:g}" for v in (fx, fy, fz, tx, ty, tz))
        if seconds is not None:
            args += f" {seconds:g}"
        return self.fault("push", args)

    def state(self, timeout: float = 30.0) -> dict[str, Any]:
        """The robot's state, objects and clients: the JSON of ``GET /world``.

        Port 4242 is served by its own process, which may still be starting right after the
        robot came up (seconds on a loaded machine): the request waits for it."""
        with urllib.request.urlopen(f"{self.url}/world", timeout=timeout) as r:
            return json.load(r)

    def wait_for(
        self, predicate: Callable[[dict[str, Any]], bool], timeout: float = 10.0
    ) -> dict[str, Any]:
        """Poll :meth:`state` until ``predicate(state)`` holds; the state that did.

        Raises ``TimeoutError`` with the last state if it never did.
        """
        deadline = time.monotonic() + timeout
        while True:
            s = self.state()
            if predicate(s):
                return s
            if time.monotonic() > deadline:
                raise TimeoutError(f"condition not met in {timeout} s; last state: {s['robot']}")
            time.sleep(0.05)

    def stop(self) -> int | None:
        """SIGTERM, then SIGKILL after 5 s; the exit code."""
        try:
            return stop_process(self.process)
        finally:
            if self._claim is not None:
                self._claim.release()


def start_robot(log_dir: Path, options: RobotOptions = RobotOptions()) -> URRobot:  # noqa: B008
    """Start ``rtde-emu`` on a free loopback address and wait until it serves.

    Raises :class:`RobotDidNotStart` with the emulator's output if it does not.
    """
    last = ""
    for attempt in itertools.count():
        claim = claim_host()
        log_path = log_dir / f"rtde-emu-{claim.host}.log"
        args = ["--host", claim.host, "--log-level", "INFO", *options.argv()]
        robot = URRobot(claim.host, spawn(args, log_path=log_path), log_path, options, claim)
        if wait_serving(robot.process, [robot.host], log_path=log_path):
            return robot
        robot.stop()
        last = log_path.read_text(errors="replace")
        if "already in use" not in last or attempt >= 5:
            break  # not a lost race for a port: a real failure
    raise RobotDidNotStart(f"rtde-emu {' '.join(options.argv())} did not start:\n{last}")


# ---------------------------------------------------------------------------- pytest hooks
def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("rtde_emu", "emulated UR robot (rtde_emu fixtures)")
    g.addoption("--ur-robot", default=None, metavar="MODEL",
                help="arm of ur_robot fixtures, by URSim's model name (default ur3e): "
                + ", ".join(MODELS))  # fmt: skip
    g.addoption("--ur-scene", default=None, help="MJCF scene for ur_robot fixtures")
    g.addoption("--ur-cold-boot", action="store_true", help="ur_robot starts powered off")
    g.addoption("--ur-polyscope-version", default=None, metavar="X.Y.Z",
                help="software version ur_robot reports")  # fmt: skip
    g.addoption("--ur-physics", default=None, choices=("mujoco", "kinematic"),
                help="ur_robot physics (kinematic: no contact, lighter)")  # fmt: skip
    g.addoption("--ur-arg", action="append", default=[], metavar="ARG",
                help="extra rtde-emu argument for ur_robot (repeatable)")  # fmt: skip


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "ur_robot(robot=None, scene=None, cold_boot=False, polyscope_version=None, physics=None, "
        "args=()): "
        "settings of this test's ur_robot (rtde_emu)",
    )


def _base_options(config: pytest.Config) -> RobotOptions:
    scene = config.getoption("--ur-scene", None)
    robot = config.getoption("--ur-robot", None)
    if robot is not None:
        try:
            robot = robot_model(robot).key
        except ValueError as exc:
            raise pytest.UsageError(f"--ur-robot: {exc}") from None
    return RobotOptions(
        robot=robot,
        scene=Path(scene) if scene else None,
        cold_boot=bool(config.getoption("--ur-cold-boot", False)),
        polyscope_version=config.getoption("--ur-polyscope-version", None),
        physics=config.getoption("--ur-physics", None),
        args=tuple(config.getoption("--ur-arg", None) or ()),
    )


def _marked_options(request: pytest.FixtureRequest) -> RobotOptions:
    options = _base_options(request.config)
    marker = request.node.get_closest_marker("ur_robot")
    if marker is not None:
        if marker.args:
            raise TypeError("@pytest.mark.ur_robot takes keyword arguments only")
        options = options.merged(**marker.kwargs)
    return options


def _attach(item: pytest.Item, robot: URRobot) -> None:
    offset = robot.log_path.stat().st_size if robot.log_path.exists() else 0
    item.stash.setdefault(_ROBOTS_KEY, []).append((robot, offset))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome: Any = yield
    report = outcome.get_result()
    robots = item.stash.get(_ROBOTS_KEY, [])
    if not report.failed or not robots:
        return
    # the robot prints its events at 10 Hz: let what the test just caused reach the log
    time.sleep(LOG_SETTLE_S)
    for robot, offset in robots:
        try:
            with robot.log_path.open("rb") as f:
                f.seek(offset)
                text = f.read().decode(errors="replace")
        except OSError as exc:
            text = f"(log unreadable: {exc})"
        lines = text.splitlines()
        if len(lines) > LOG_LINES_ON_FAILURE:
            lines = [f"... {len(lines) - LOG_LINES_ON_FAILURE} earlier lines in {robot.log_path}"]\
                + lines[-LOG_LINES_ON_FAILURE:]  # fmt: skip
        report.sections.append((f"rtde-emu {robot.host} log", "\n".join(lines)))


@pytest.fixture
def ur_robot_factory(
    request: pytest.FixtureRequest, tmp_path: Path
) -> Iterator[Callable[..., URRobot]]:
    """``ur_robot_factory(**settings)`` starts a robot; all stop when the test ends."""
    started: list[URRobot] = []
    base = _marked_options(request)

    def start(**settings: Any) -> URRobot:
        robot = start_robot(tmp_path, base.merged(**settings))
        started.append(robot)
        _attach(request.node, robot)
        return robot

    try:
        yield start
    finally:
        for r in started:
            r.stop()


@pytest.fixture
def ur_robot(ur_robot_factory: Callable[..., URRobot]) -> URRobot:
    """A fresh emulated robot for this test (see the module docstring)."""
    return ur_robot_factory()


@pytest.fixture(scope="session")
def _ur_robot_shared(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[URRobot]:
    robot = start_robot(tmp_path_factory.mktemp("ur_robot_session"), _base_options(request.config))
    try:
        yield robot
    finally:
        robot.stop()


@pytest.fixture
def ur_robot_session(request: pytest.FixtureRequest, _ur_robot_shared: URRobot) -> URRobot:
    """The session's shared robot (booted once; state carries over between tests)."""
    if _ur_robot_shared.process.poll() is not None:
        pytest.fail(f"the session's rtde-emu exited ({_ur_robot_shared.process.returncode})")
    _attach(request.node, _ur_robot_shared)
    return _ur_robot_shared


@pytest.fixture
def ur_robot_clean(ur_robot_session: URRobot) -> URRobot:
    """The session's shared robot, reset to its start state before this test."""
    ur_robot_session.reset()
    return ur_robot_session
