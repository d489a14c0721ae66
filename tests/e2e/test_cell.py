"""A cell of two UR5e in one world, end to end: two ur_rtde clients at once hand a cube from one
gripper to the other; an arm swung into the other is stopped; a URBasic-style client drives one
arm of the cell as it drives a lone robot."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.e2e.conftest import ROOT
from tests.support import dashboard
from tests.support.launcher import RobotDidNotStart, claim_host, spawn, stop_process, wait_serving

pytestmark = pytest.mark.e2e

EXAMPLE = ROOT / "examples" / "cell_handover.py"
CELL_FILE = ROOT / "examples" / "cell_handover.toml"
PEDESTAL = (0.15, -0.35, 0.10)  # the handover scene's pedestal top (world)
LEFT_BASE_X = -0.45


class RunningCell:
    def __init__(self, proc: subprocess.Popen[bytes], log: Path, hosts: list[str]) -> None:
        self.proc, self.log, self.hosts = proc, log, hosts

    def world(self, host: str) -> dict:  # type: ignore[type-arg]
        with urllib.request.urlopen(f"http://{host}:4242/world", timeout=10) as r:
            return json.load(r)  # type: ignore[no-any-return]

    def dashboard(self, host: str, line: str) -> str:
        return dashboard.ask(host, line)[0]


@pytest.fixture
def cell(tmp_path: Path) -> Iterator[RunningCell]:
    claims = [claim_host(), claim_host()]
    hosts = [c.host for c in claims]
    # both addresses in one pass: the first claim may itself be 127.0.0.3
    text = re.sub(
        r'"127\.0\.0\.([23])"',
        lambda m: f'"{hosts[int(m.group(1)) - 2]}"',
        CELL_FILE.read_text(),
    )
    cell_file = tmp_path / "cell.toml"
    cell_file.write_text(text)
    log = tmp_path / "cell.log"
    proc = spawn(["cell", str(cell_file), "--no-camera"], log_path=log, cwd=tmp_path)
    try:
        if not wait_serving(proc, hosts, log_path=log, ready_lines=2):  # a banner an arm
            raise RobotDidNotStart(f"the cell did not start:\n{log.read_text()}")
        for c in claims:
            c.release()  # the cell holds the ports now
        yield RunningCell(proc, log, hosts)
    finally:
        stop_process(proc, timeout=10)
        for c in claims:
            c.release()


def test_two_ur_rtde_clients_hand_the_cube_over_and_it_ends_where_the_second_arm_put_it(
    cell: RunningCell,
) -> None:
    left, right = cell.hosts
    assert cell.dashboard(left, "get robot model") == "UR5"
    assert cell.world(left)["arm"]["name"] == "UR5e"
    listed = cell.world(right)["cell"]  # /world lists every arm of the cell
    assert [(a["name"], a["host"], a["arm"]["key"]) for a in listed] == [
        ("left", left, "ur5e"),
        ("right", right, "ur5e"),
    ]
    assert listed[1]["base"] == {"position": [0.45, 0.0, 0.0], "yaw_deg": 180.0}
    procs = [
        subprocess.Popen([sys.executable, str(EXAMPLE), role, left, right],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for role in ("left", "right")
    ]  # fmt: skip
    outs = [p.communicate(timeout=180)[0] for p in procs]
    for p, out in zip(procs, outs, strict=True):
        assert p.returncode == 0, out + cell.log.read_text()[-3000:]
    x, y, z = cell.world(left)["objects"]["cube"]["position"]  # the left arm's base frame
    world = (x + LEFT_BASE_X, y, z)
    target = (PEDESTAL[0], PEDESTAL[1], PEDESTAL[2] + 0.015)
    assert math.dist(world, target) < 0.002  # within 2 mm of where the right arm set it down
    x2, y2, _ = cell.world(right)["objects"]["cube"]["position"]  # the same cube, seen by right
    assert (x2, y2) == pytest.approx((0.45 - world[0], -world[1]), abs=1e-4)
    for host in cell.hosts:
        assert cell.world(host)["robot"]["safety_mode"] == "NORMAL"


def test_an_arm_swung_into_the_other_gets_a_protective_stop(cell: RunningCell) -> None:
    import rtde_control
    import rtde_receive

    left, right = cell.hosts
    ctrl = rtde_control.RTDEControlInterface(right)
    recv = rtde_receive.RTDEReceiveInterface(right)
    try:
        # stretched towards the left arm: the hand sweeps into it on the way
        assert not ctrl.moveJ([math.pi, -0.6, 0.6, -1.5708, -1.5708, 0.0], 1.4, 1.0)
        deadline = time.monotonic() + 5
        while recv.getSafetyMode() != 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert recv.getSafetyMode() == 3  # PROTECTIVE_STOP
        assert recv.getActualQ()[0] < 3.0  # halted short of the target
    finally:
        recv.disconnect()
        ctrl.disconnect()
    assert cell.dashboard(right, "safetystatus") == "Safetystatus: PROTECTIVE_STOP"
    assert "collision detected" in cell.log.read_text()


def test_a_urbasic_style_client_drives_one_arm_of_the_cell(cell: RunningCell) -> None:
    from tests.e2e.urbasic_client import UrbasicRobot

    left, _ = cell.hosts
    ur = UrbasicRobot(left)  # ISCoin's construction: realtime, RTDE, dashboard, gripper
    try:
        q = [2.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
        ur.movej(q)
        ur.rtde.sync()
        assert list(ur.rtde.get("actual_q")) == pytest.approx(q, abs=1e-3)
        assert ur.gripper is not None
    finally:
        ur.shutdown()
