"""ur_rtde 1.6.5's RTDEControlInterface, unmodified, against a real rtde-emu process.

The robot listens on 127.0.0.N with N >= 2, which is not in the client's exemption list, so
its remote-control check runs. One robot serves the whole module (each start costs seconds);
the tests run in file order and each leaves the arm at rest.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from rtde_emu.physics.kinematics import fk_tcp
from rtde_emu.physics.robots import UR3E
from tests.e2e.conftest import Robot, start_robot, stop_robot
from tests.support import dashboard

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def arm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    robot = start_robot(tmp_path_factory.mktemp("control"))
    try:
        yield robot
    finally:
        stop_robot(robot)


@pytest.fixture(scope="module")
def rtde(arm: Robot) -> Iterator[tuple[object, object]]:
    import rtde_control
    import rtde_receive

    t0 = time.monotonic()
    c = rtde_control.RTDEControlInterface(arm.host)
    assert time.monotonic() - t0 < 5.0  # the constructor completed: script running, ready
    r = rtde_receive.RTDEReceiveInterface(arm.host)
    try:
        yield c, r
    finally:
        c.disconnect()
        r.disconnect()


def _close(a: list[float], b: list[float], tol: float) -> bool:
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) < tol


def _settle(r: object, timeout: float = 3.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if max(abs(v) for v in r.getActualQd()) < 1e-3:  # type: ignore[attr-defined]
            return
        time.sleep(0.01)


def test_constructor_starts_the_control_script(rtde: tuple[object, object]) -> None:
    c, r = rtde
    assert c.isConnected() and c.isProgramRunning()  # type: ignore[attr-defined]
    assert r.getRuntimeState() == 2  # type: ignore[attr-defined]


def test_moves_reach_their_targets(rtde: tuple[object, object]) -> None:
    c, r = rtde
    q0 = r.getActualQ()  # type: ignore[attr-defined]
    q1 = [q0[0] + 0.3, *q0[1:]]
    assert c.moveJ(q1, 1.0, 1.4)  # type: ignore[attr-defined]
    assert _close(r.getActualQ(), q1, 1e-3)  # type: ignore[attr-defined]
    pose = r.getActualTCPPose()  # type: ignore[attr-defined]
    up = [pose[0], pose[1], pose[2] + 0.05, *pose[3:]]
    assert c.moveL(up, 0.25, 1.2)  # type: ignore[attr-defined]
    assert _close(r.getActualTCPPose(), up, 1e-3)  # type: ignore[attr-defined]
    side = [up[0], up[1] + 0.04, *up[2:]]
    assert c.moveJ_IK(side, 1.0, 1.4)  # type: ignore[attr-defined]
    assert _close(r.getActualTCPPose(), side, 1e-3)  # type: ignore[attr-defined]
    assert c.moveL_FK(q0, 0.25, 1.2)  # type: ignore[attr-defined]
    assert _close(r.getActualQ(), q0, 1e-3)  # type: ignore[attr-defined]


def test_kinematics_agree_with_the_emulator(rtde: tuple[object, object]) -> None:
    c, r = rtde
    _settle(r)
    actual = r.getActualTCPPose()  # type: ignore[attr-defined]
    assert _close(c.getForwardKinematics(), actual, 1e-4)  # type: ignore[attr-defined]
    target = [actual[0] + 0.03, actual[1] - 0.02, actual[2] + 0.02, *actual[3:]]
    q = c.getInverseKinematics(target)  # type: ignore[attr-defined]
    # getForwardKinematics(q) makes the script read the TCP offset from input registers
    # 6..11, which this client does not write for that call: a poseTrans with a zero
    # second pose leaves zeros there first, so the answer is the flange's pose (the default
    # scene's TCP is the fingertips, 150 mm further).
    c.poseTrans(actual, [0.0] * 6)  # type: ignore[attr-defined]
    assert _close(c.getForwardKinematics(q), list(fk_tcp(UR3E, q)), 1e-5)  # type: ignore[attr-defined]
    assert _close(list(fk_tcp(UR3E, q, c.getTCPOffset())), target, 1e-5)  # type: ignore[attr-defined]
    assert c.moveJ(q, 1.0, 1.4)  # type: ignore[attr-defined]
    assert _close(r.getActualTCPPose(), target, 1e-3)  # type: ignore[attr-defined]


def test_speed_servo_and_stops(rtde: tuple[object, object]) -> None:
    c, r = rtde
    _settle(r)
    assert c.speedJ([0.2, 0, 0, 0, 0, 0], 0.5, 0.0)  # type: ignore[attr-defined]
    # 0.4 s of ramp at 0.5 rad/s^2 once the command has reached the control script: waited for
    # (on a loaded machine the command can take longer than the ramp), then held
    deadline = time.monotonic() + 10.0
    while r.getActualQd()[0] < 0.19 and time.monotonic() < deadline:  # type: ignore[attr-defined]
        time.sleep(0.02)
    time.sleep(0.2)
    assert r.getActualQd()[0] == pytest.approx(0.2, abs=0.02)  # type: ignore[attr-defined]
    c.speedStop(5.0)  # type: ignore[attr-defined]
    _settle(r)
    assert max(abs(v) for v in r.getActualQd()) < 1e-3  # type: ignore[attr-defined]

    q = r.getActualQ()  # type: ignore[attr-defined]
    t0 = time.monotonic()
    peak = 0.0
    while time.monotonic() - t0 < 2.0:
        start = c.initPeriod()  # type: ignore[attr-defined]
        goal = [q[0] + 0.15 * math.sin(math.pi * (time.monotonic() - t0)), *q[1:]]
        c.servoJ(goal, 0.5, 0.5, 0.002, 0.1, 300)  # type: ignore[attr-defined]
        peak = max(peak, r.getActualQ()[0] - q[0])  # type: ignore[attr-defined]
        c.waitPeriod(start)  # type: ignore[attr-defined]
    assert 0.1 < peak < 0.16  # the arm followed the stream, with a lag
    c.servoStop(2.0)  # type: ignore[attr-defined]
    _settle(r)
    assert max(abs(v) for v in r.getActualQd()) < 1e-3  # type: ignore[attr-defined]

    start_q = r.getActualQ()  # type: ignore[attr-defined]
    far = [start_q[0] + 1.0, *start_q[1:]]
    assert c.moveJ(far, 0.5, 0.5, True)  # type: ignore[attr-defined]
    time.sleep(0.4)
    c.stopJ(2.0)  # type: ignore[attr-defined]
    _settle(r)
    travelled = r.getActualQ()[0] - start_q[0]  # type: ignore[attr-defined]
    assert 0.02 < travelled < 0.5  # stopped well before the target
    assert c.isSteady()  # type: ignore[attr-defined]


def test_tool_payload_and_dynamics(rtde: tuple[object, object]) -> None:
    c, r = rtde
    assert c.poseTrans([0, 0, 0.1, 0, 0, 0], [0.1, 0, 0, 0, 0, 0]) == pytest.approx(  # type: ignore[attr-defined]
        [0.1, 0, 0.1, 0, 0, 0], abs=1e-9
    )
    assert c.setTcp([0, 0, 0.15, 0, 0, 0])  # type: ignore[attr-defined]
    assert c.getTCPOffset() == pytest.approx([0, 0, 0.15, 0, 0, 0])  # type: ignore[attr-defined]
    # getForwardKinematics(q, tcp): 1.6.5 sends it as 100 bytes under the 52-byte recipe 6
    q = r.getActualQ()  # type: ignore[attr-defined]
    tcp = [0.01, -0.02, 0.12, 0.0, 0.3, 0.0]
    expected = fk_tcp(UR3E, q, tcp)
    assert _close(c.getForwardKinematics(q, tcp), list(expected), 1e-5)  # type: ignore[attr-defined]
    assert not _close(list(expected), list(fk_tcp(UR3E, q)), 1e-2)  # the tcp made a difference
    # the Hand-E's own mass (a wrong payload would show in the torques and forces)
    assert c.setPayload(1.0, [0, 0, 0.065])  # type: ignore[attr-defined]
    deadline = time.monotonic() + 1.0  # the receive interface's sample may be a cycle older
    while r.getPayload() != pytest.approx(1.0) and time.monotonic() < deadline:  # type: ignore[attr-defined]
        time.sleep(0.01)
    assert r.getPayload() == pytest.approx(1.0)  # type: ignore[attr-defined]
    # realtime getters read what the script wrote on an earlier cycle: ask twice
    c.getJointTorques()  # type: ignore[attr-defined]
    time.sleep(0.05)
    torques = c.getJointTorques()  # type: ignore[attr-defined]
    assert len(torques) == 6 and max(abs(t) for t in torques) < 1.0  # nothing pushes on the arm
    c.getMassMatrix()  # type: ignore[attr-defined]
    time.sleep(0.05)
    m = c.getMassMatrix()  # type: ignore[attr-defined]
    rows = [m[i * 6 : i * 6 + 6] for i in range(6)]
    assert all(
        rows[i][j] == pytest.approx(rows[j][i], abs=1e-9) for i in range(6) for j in range(6)
    )
    assert all(0.0 < rows[i][i] < 5.0 for i in range(6))
    assert rows[0][0] > rows[5][5]  # the base carries the whole arm, the wrist only the tool
    assert c.setTcp([0, 0, 0, 0, 0, 0])  # type: ignore[attr-defined]


def test_custom_function_stop_script_and_reconnect(arm: Robot, rtde: tuple[object, object]) -> None:
    import rtde_control
    import rtde_io

    c, r = rtde
    assert c.sendCustomScriptFunction(  # type: ignore[attr-defined]
        "custom_fn", 'set_standard_digital_out(5, True)\ntextmsg("custom ran")\n'
    )
    assert r.getActualDigitalOutputBits() & (1 << 5)  # type: ignore[attr-defined]
    q = r.getActualQ()  # type: ignore[attr-defined]
    assert c.moveJ([q[0] - 0.1, *q[1:]], 1.0, 1.4)  # the control script is back

    io = rtde_io.RTDEIOInterface(arm.host)
    try:
        assert io.setStandardDigitalOut(3, True)
        deadline = time.monotonic() + 2
        while not r.getActualDigitalOutputBits() & 8 and time.monotonic() < deadline:  # type: ignore[attr-defined]
            time.sleep(0.01)
        assert r.getActualDigitalOutputBits() & 8  # type: ignore[attr-defined]
    finally:
        io.disconnect()

    c.stopScript()  # type: ignore[attr-defined]
    deadline = time.monotonic() + 2
    while r.getRuntimeState() != 1 and time.monotonic() < deadline:  # type: ignore[attr-defined]
        time.sleep(0.01)
    assert r.getRuntimeState() == 1  # type: ignore[attr-defined]
    c.disconnect()  # type: ignore[attr-defined]

    again = rtde_control.RTDEControlInterface(arm.host)
    try:
        assert again.isProgramRunning()
        assert again.moveJ(q, 1.0, 1.4)
        assert _close(r.getActualQ(), q, 1e-3)  # type: ignore[attr-defined]
    finally:
        again.disconnect()


def test_constructor_and_movej_against_an_older_reported_version(tmp_path: Path) -> None:
    """``--polyscope-version 5.11.0``: the client picks its 5.11 script and recipes."""
    import rtde_control
    import rtde_receive

    robot = start_robot(tmp_path, "--polyscope-version", "5.11.0", "--physics", "kinematic")
    try:
        (version,) = dashboard.ask(robot.host, "PolyscopeVersion")
        assert version.startswith("URSoftware 5.11.0.0 (")
        r = rtde_receive.RTDEReceiveInterface(robot.host)
        c = rtde_control.RTDEControlInterface(robot.host)
        try:
            assert c.isProgramRunning()
            q0 = r.getActualQ()
            q1 = [q0[0] - 0.2, *q0[1:]]
            assert c.moveJ(q1, 1.0, 1.4)
            assert _close(r.getActualQ(), q1, 1e-3)
        finally:
            c.disconnect()
            r.disconnect()
    finally:
        stop_robot(robot)
