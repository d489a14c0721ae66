"""End-to-end fixtures: the package's own pytest plugin (``rtde_emu.testing``), as users get it.

Real clients hard-code the robot's ports, so each robot gets its own 127.0.0.N address,
claimed with a lock file so that parallel workers and other test runs never share one. The
fixtures below are the plugin's ``ur_robot`` / ``ur_robot_factory`` under the names these
tests use; a failing test's report carries the robot's log. The clients and the launcher are
the test kit's (``tests/support``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from tests.support.launcher import (
    RobotDidNotStart,
    RobotOptions,
    URRobot,
    claim_host,
    spawn,
    stop_process,
    wait_serving,
)
from tests.support.launcher import start_robot as _start
from tests.support.polling import until as until  # re-exported: e2e tests import it from here

ROOT = Path(__file__).resolve().parents[2]
Robot = URRobot


def next_host() -> str:
    """A loopback address with none of the robot's ports taken (for tests that bind them)."""
    claim = claim_host()
    claim.release()
    return claim.host


@contextmanager
def polyscope_x_robot(log_dir: Path, version: str, api_port: int, *args: str) -> Iterator[str]:
    """A UR5e on PolyScope X ``version`` with its Robot API on ``api_port``; yields its address.

    PolyScope X has no dashboard on 29999 (the plugin's robots are awaited there), so this one
    is awaited on the banner. UR's client-library test programs are used when fetched to
    /tmp/urcl.
    """
    claim = claim_host()
    log = log_dir / "rtde-emu.log"
    programs = Path("/tmp/urcl/tests/resources")
    cmd = ["--host", claim.host, "--robot", "ur5e", "--polyscope-version", version,
           "--robot-api-port", str(api_port), "--remote-control-disabled", "--no-camera",
           *args]  # fmt: skip
    if programs.is_dir():
        cmd += ["--programs", str(programs)]
    proc = spawn(cmd, log_path=log)
    try:
        if not wait_serving(proc, [], log_path=log):  # no dashboard: the banner alone
            raise RobotDidNotStart(f"PolyScope X {version} did not start:\n{log.read_text()}")
        yield claim.host
    finally:
        stop_process(proc, timeout=10)
        claim.release()


def start_robot(log_dir: Path, *args: str) -> URRobot:
    """A robot with extra command-line ``args`` (for module-scoped fixtures)."""
    return _start(log_dir, RobotOptions(args=args))


def stop_robot(robot: URRobot) -> int | None:
    return robot.stop()


@pytest.fixture
def emulator(ur_robot_factory: Callable[..., URRobot]) -> Callable[..., URRobot]:
    """Factory: ``emulator(*args)`` starts a robot with extra command-line args."""
    return lambda *args: ur_robot_factory(args=args)


@pytest.fixture
def robot(ur_robot: URRobot) -> URRobot:
    return ur_robot


@pytest.fixture
def cold_robot(ur_robot_factory: Callable[..., URRobot]) -> URRobot:
    return ur_robot_factory(cold_boot=True)
