"""The pick-and-place example and a collision, end to end with ur_rtde and the dashboard."""

from __future__ import annotations

import json
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.e2e.conftest import ROOT, Robot
from tests.support.dashboard import Dashboard

pytestmark = pytest.mark.e2e

PICK_SCENE = ROOT / "rtde_emu" / "models" / "scenes" / "pick_and_place.xml"
EXAMPLE = ROOT / "examples" / "pick_and_place.py"
TARGET = (-0.22, -0.18)  # the place area's centre in models/scenes/pick_and_place.xml


def _world(host: str) -> dict:  # type: ignore[type-arg]
    with urllib.request.urlopen(f"http://{host}:4242/world", timeout=10) as r:
        return json.load(r)  # type: ignore[no-any-return]


def test_the_example_puts_the_cube_on_the_target(
    emulator: Callable[..., Robot], tmp_path: Path
) -> None:
    robot = emulator("--scene", str(PICK_SCENE))
    before = _world(robot.host)["objects"]
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), robot.host], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stdout + run.stderr + robot.log()[-3000:]
    world = _world(robot.host)
    x, y, z = world["objects"]["cube"]["position"]
    assert ((x - TARGET[0]) ** 2 + (y - TARGET[1]) ** 2) ** 0.5 < 0.005
    assert z == pytest.approx(0.015, abs=0.001)  # resting on the table, upright
    assert world["robot"]["safety_mode"] == "NORMAL"
    for other in ("cube_small", "cube_large"):  # the neighbours were not disturbed
        assert world["objects"][other]["position"] == pytest.approx(
            before[other]["position"], abs=0.002
        )


def test_moving_into_the_table_is_a_protective_stop_seen_by_rtde_and_dashboard(
    robot: Robot,
) -> None:
    import rtde_control
    import rtde_receive

    ctrl = rtde_control.RTDEControlInterface(robot.host)
    recv = rtde_receive.RTDEReceiveInterface(robot.host)
    dash = Dashboard(robot.host)
    try:
        assert dash.ask("safetystatus") == "Safetystatus: NORMAL"
        # lower the shoulder: the Hand-E swings down into the table top
        assert not ctrl.moveJ([0.0, -0.2, 1.5708, -1.5708, -1.5708, 0.0], 1.0, 1.4)
        deadline = time.monotonic() + 5
        while recv.getSafetyMode() != 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert recv.getSafetyMode() == 3  # PROTECTIVE_STOP
        assert recv.getSafetyStatusBits() & (1 << 2)  # protective stopped
        assert recv.isProtectiveStopped()
        assert dash.ask("safetystatus") == "Safetystatus: PROTECTIVE_STOP"
        time.sleep(0.3)  # let the stop settle, then the arm must stay where it halted
        q = recv.getActualQ()
        time.sleep(0.3)
        assert recv.getActualQ() == pytest.approx(q, abs=1e-3)
        assert recv.getActualQ()[1] < -0.3  # short of the commanded pose, on the table
        assert dash.ask("unlock protective stop").startswith("Cannot unlock")
        time.sleep(5.2)
        assert dash.ask("unlock protective stop") == "Protective stop releasing"
        deadline = time.monotonic() + 3
        while recv.getSafetyMode() != 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert dash.ask("safetystatus") == "Safetystatus: NORMAL"
    finally:
        dash.close()
        recv.disconnect()
        ctrl.disconnect()
    assert "collision detected" in robot.log()
