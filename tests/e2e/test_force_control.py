"""Force control end to end: ur_rtde 1.6.5's forceMode, freedriveMode, directTorque and
setPayload against a real rtde-emu process in the default scene, the push from the pytest
handle (``emu push``), and the peg-in-hole example's force-mode spiral search."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable, Iterator

import pytest

from tests.e2e.conftest import ROOT, Robot

pytestmark = pytest.mark.e2e

HOME = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]


@pytest.fixture
def ur(robot: Robot) -> Iterator[tuple[object, object, Robot]]:
    import rtde_control
    import rtde_receive

    c = rtde_control.RTDEControlInterface(robot.host)
    r = rtde_receive.RTDEReceiveInterface(robot.host)
    try:
        yield c, r, robot
    finally:
        c.disconnect()
        r.disconnect()


def _over_the_table(c: object, r: object, z: float) -> list[float]:
    pose = list(r.getActualTCPPose())  # type: ignore[attr-defined]
    pose[2] = z
    assert c.moveL(pose, 0.25, 0.5)  # type: ignore[attr-defined]
    return pose


def test_force_mode_presses_10_n_on_the_table(ur: tuple[object, object, Robot]) -> None:
    c, r, robot = ur
    assert c.getTCPOffset() == pytest.approx([0, 0, 0.15, 0, 0, 0])  # type: ignore[attr-defined]
    _over_the_table(c, r, 0.01)  # fingertips 1 cm above the table: no contact
    assert max(abs(f) for f in r.getActualTCPForce()) < 0.1  # type: ignore[attr-defined]
    frame, sel, wrench, limits = (
        [0.0] * 6,
        [0, 0, 1, 0, 0, 0],
        [0, 0, -10.0, 0, 0, 0],
        [0.1, 0.1, 0.1, 1.0, 1.0, 1.0],
    )
    t0 = time.monotonic()
    reached = None
    samples: list[float] = []
    while time.monotonic() - t0 < 3.0:
        t = c.initPeriod()  # type: ignore[attr-defined]
        c.forceMode(frame, sel, wrench, 2, limits)  # type: ignore[attr-defined]
        fz = r.getActualTCPForce()[2]  # type: ignore[attr-defined]
        now = time.monotonic() - t0
        if reached is None and abs(fz - 10.0) < 0.5:
            reached = now
        if reached is not None and now > reached + 0.5:
            samples.append(fz)
        c.waitPeriod(t)  # type: ignore[attr-defined]
    assert c.forceModeStop()  # type: ignore[attr-defined]
    assert reached is not None and reached < 1.0, f"10 N reached after {reached} s"
    assert samples and min(samples) > 9.5 and max(samples) < 10.5  # and held
    assert r.getSafetyMode() == 1  # type: ignore[attr-defined]  # NORMAL: contact, no collision
    assert abs(r.getActualTCPPose()[2]) < 2e-3  # type: ignore[attr-defined]
    _over_the_table(c, r, 0.05)
    assert r.getSafetyMode() == 1  # type: ignore[attr-defined]


def test_a_push_in_freedrive_moves_the_tcp_along_the_free_axis(
    ur: tuple[object, object, Robot],
) -> None:
    c, r, robot = ur
    p0 = list(r.getActualTCPPose())  # type: ignore[attr-defined]
    assert c.freedriveMode([1, 0, 0, 0, 0, 0], [0.0] * 6)  # type: ignore[attr-defined]
    time.sleep(0.1)
    robot.push(20.0, 0.0, 0.0, seconds=0.5)
    time.sleep(1.0)
    p1 = list(r.getActualTCPPose())  # type: ignore[attr-defined]
    assert c.endFreedriveMode()  # type: ignore[attr-defined]
    assert p1[0] - p0[0] > 0.02  # along +x ...
    assert max(abs(p1[i] - p0[i]) for i in (1, 2)) < 1e-3  # ... and only along x
    assert max(abs(p1[i] - p0[i]) for i in (3, 4, 5)) < 1e-2
    assert r.getSafetyMode() == 1  # type: ignore[attr-defined]


def test_direct_torque_zero_holds_the_arm(emulator: Callable[..., Robot]) -> None:
    import rtde_control
    import rtde_receive

    # ur_rtde 1.6.5 sends direct_torque (viscous/coulomb scales) only to PolyScope 5.26+
    robot = emulator("--polyscope-version", "5.26.0")
    c = rtde_control.RTDEControlInterface(robot.host)
    r = rtde_receive.RTDEReceiveInterface(robot.host)
    p0 = list(r.getActualTCPPose())  # type: ignore[attr-defined]
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        t = c.initPeriod()  # type: ignore[attr-defined]
        c.directTorque([0.0] * 6)  # type: ignore[attr-defined]
        c.waitPeriod(t)  # type: ignore[attr-defined]
    p1 = list(r.getActualTCPPose())  # type: ignore[attr-defined]
    safety = r.getSafetyMode()  # type: ignore[attr-defined]
    c.disconnect()  # type: ignore[attr-defined]
    r.disconnect()  # type: ignore[attr-defined]
    assert max(abs(p1[i] - p0[i]) for i in range(3)) < 1e-3
    assert safety == 1


def test_a_payload_1_kg_too_light_reads_9_8_n(ur: tuple[object, object, Robot]) -> None:
    c, r, robot = ur
    assert r.getPayload() == pytest.approx(1.0, abs=1e-3)  # type: ignore[attr-defined]  # the Hand-E
    assert c.setPayload(0.0, [0.0, 0.0, 0.065])  # type: ignore[attr-defined]
    time.sleep(0.1)
    f = r.getActualTCPForce()  # type: ignore[attr-defined]
    assert f[2] == pytest.approx(-9.81, abs=0.1)
    assert c.zeroFtSensor()  # type: ignore[attr-defined]
    time.sleep(0.1)
    assert max(abs(v) for v in r.getActualTCPForce()) < 0.05  # type: ignore[attr-defined]


PEG_EXAMPLE = ROOT / "examples" / "peg_in_hole.py"
HOLE = (-0.10, -0.30)  # the hole's centre in models/scenes/peg_in_hole.xml


def test_a_force_mode_spiral_search_inserts_the_peg(emulator: Callable[..., Robot]) -> None:
    robot = emulator("--scene", "peg_in_hole")
    run = subprocess.run(
        [sys.executable, str(PEG_EXAMPLE), robot.host], capture_output=True, text=True, timeout=150
    )
    assert run.returncode == 0, run.stdout + run.stderr + robot.log()[-3000:]
    with urllib.request.urlopen(f"http://{robot.host}:4242/world", timeout=10) as r:
        world = json.load(r)
    peg = world["objects"]["peg"]
    (x, y, z), (_w, qx, qy, _qz) = peg["position"], peg["quaternion"]
    # in the 22 mm hole (1 mm clearance each side), standing on its bottom, upright
    assert abs(x - HOLE[0]) <= 0.0012 and abs(y - HOLE[1]) <= 0.0012
    assert z == pytest.approx(0.030, abs=0.002)
    assert math.degrees(math.acos(1 - 2 * (qx * qx + qy * qy))) < 3.0
    assert world["robot"]["safety_mode"] == "NORMAL"  # pressing and searching: no collision
