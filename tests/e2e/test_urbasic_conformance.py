"""ISCoin / URBasic against a real emulator process, through the conformance client.

Every test drives the robot exactly as URBasic would (see ``urbasic_client``) and asserts what
an ISCoin user would notice: the constructor returning, programs reporting "finished", the arm
ending where it was sent, the gripper reporting the positions ISCoin converts to millimetres.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

from rtde_emu.physics.kinematics import fk_tcp, rotvec_to_matrix
from rtde_emu.physics.plant import HANDE_TCP_Z_M
from rtde_emu.physics.robots import UR3E
from tests.e2e.urbasic_client import (
    INPUT_RECIPE,
    OUTPUT_RECIPE,
    ProgramOutcome,
    UrbasicDashboard,
    UrbasicRobot,
    set_tcp_line,
)
from tests.support.polling import until

if TYPE_CHECKING:
    from tests.e2e.conftest import Robot

pytestmark = pytest.mark.e2e

TICK_S = 0.002
GREETING = "Connected: Universal Robots Dashboard Server"
ROBOT_MODE_RUNNING = 7


@pytest.fixture
def ur(robot: Robot) -> Iterator[UrbasicRobot]:
    # URBasic's 0.5 s pauses after connecting change no byte on the wire; only the tests that
    # reproduce the whole ISCoin construction keep them.
    client = UrbasicRobot(robot.host, with_gripper=False, settle_s=0.0)
    try:
        yield client
    finally:
        client.shutdown()


def _max_abs(v: Sequence[float]) -> float:
    return max(abs(x) for x in v)


def _diff(a: Sequence[float], b: Sequence[float]) -> float:
    return max(abs(x - y) for x, y in zip(a, b, strict=True))


def _rot_error(r1: Sequence[float], r2: Sequence[float]) -> float:
    """Angle of the rotation between two rotation vectors (rad)."""
    m = rotvec_to_matrix(r1).T @ rotvec_to_matrix(r2)
    return math.acos(max(-1.0, min(1.0, (float(np.trace(m)) - 1.0) / 2.0)))


def _trapezoid_time(distance: float, a: float, v: float) -> float:
    """Duration of UR's trapezoidal profile for the leading axis."""
    if distance >= v * v / a:
        return distance / v + v / a
    return 2.0 * math.sqrt(distance / a)


def _motion_time(
    packages: list[dict[str, Any]], q0: Sequence[float], target: Sequence[float]
) -> float:
    """RTDE time from leaving ``q0`` to arriving within 1e-3 rad of ``target``."""
    left = [p["timestamp"] for p in packages if _diff(p["actual_q"], q0) > 1e-3]
    assert left, "the arm never moved"
    arrived = [p["timestamp"] for p in packages if _diff(p["actual_q"], target) < 1e-3]
    assert arrived, "the arm never arrived"
    return float(arrived[0] - left[0])


def _observe(seconds: float) -> None:
    """Let the stream run for an observation window (not a wait for motion to end)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.01)


def _log_tail(robot: Robot, lines: int = 30) -> str:
    return "\n".join(robot.log().splitlines()[-lines:])


def test_iscoin_construction_handshake(robot: Robot) -> None:
    ur = UrbasicRobot(robot.host)  # full ISCoin order, gripper included
    try:
        hs = ur.rtde.handshake
        assert hs.connections_opened == 2, "connect, close without sending, connect again"
        assert hs.attempts == 1, f"URBasic had to redo the RTDE setup: {hs}"
        assert hs.sent == ["v", "V", "O", "I", "S"]
        assert hs.received[:5] == ["v", "V", "O", "I", "S"]
        assert hs.late_replies == [], "a reply missed URBasic's single 1 s read after its request"
        assert hs.controller_version is not None and hs.controller_version[0] >= 5
        assert hs.protocol_accepted == 1
        assert hs.output is not None and hs.output.recipe_id is None
        assert hs.output.types == tuple(t for _, t in OUTPUT_RECIPE)
        assert hs.input is not None and hs.input.recipe_id is not None and hs.input.recipe_id >= 1
        assert hs.input.types == tuple(t for _, t in INPUT_RECIPE)
        assert hs.start_accepted is True
        assert [m for m in hs.text_messages if m[0] <= 1] == [], "error text messages during setup"

        pose = ur.rtde.get("actual_TCP_pose")
        assert pose is not None and len(pose) == 6 and all(math.isfinite(x) for x in pose)
        assert 0.05 < math.dist(pose[:3], (0.0, 0.0, 0.0)) < 0.6, f"TCP {pose} out of reach"
        assert ur.rtde.size_mismatches == 0, "v1 data packages must carry no recipe id byte"
        assert ur.rtde.decode_errors == []
        assert ur.rtde.error is None

        # The input recipe id works in U packages: URBasic's set_standard_digital_out.
        ur.set_standard_digital_out(3, True)
        ur.rtde.wait_for(lambda d: d["actual_digital_output_bits"] == 1 << 3, timeout=5.0)
        ur.set_configurable_digital_out(1, True)
        ur.rtde.wait_for(lambda d: d["actual_digital_output_bits"] == 1 << 3 | 1 << 9, timeout=5.0)
        ur.set_standard_digital_out(3, False)
        ur.rtde.wait_for(lambda d: d["actual_digital_output_bits"] == 1 << 9, timeout=5.0)

        assert ur.dashboard.greeting == GREETING
        assert ur.dashboard.raw[0].endswith(b"\n"), "URBasic drops the last byte of each read"
        assert ur.gripper is not None
    finally:
        ur.shutdown()


def test_rtde_stream_is_500hz_on_exact_grid(ur: UrbasicRobot) -> None:
    start = ur.rtde.package_count
    lost_before = ur.rtde.lost_rtde_events
    _observe(2.0)
    ts = [float(p["timestamp"]) for p in ur.rtde.packages_since(start)]
    assert len(ts) > 100, f"only {len(ts)} packages in 2 s"
    diffs = [b - a for a, b in zip(ts, ts[1:], strict=False)]
    steps = [round(d / TICK_S) for d in diffs]
    off_grid = [
        d for d, n in zip(diffs, steps, strict=False) if n < 1 or abs(d - n * TICK_S) > 1e-9
    ]
    assert off_grid == [], f"timestamp differences not whole 2 ms multiples: {off_grid[:5]}"
    assert abs(statistics.median(diffs) - TICK_S) < 1e-9

    expected = round((ts[-1] - ts[0]) / TICK_S)
    missing = expected - len(diffs)
    lost = ur.rtde.lost_rtde_events - lost_before
    print(
        f"\n{len(ts)} packages, {missing} timestamps missing of {expected}, "
        f"{lost} 'Lost some RTDE' events, "
        f"{ur.rtde.discarded_reads} reads with a partial packet discarded"
    )
    # URBasic's reader is a Python thread in this test process: on a loaded machine it falls
    # behind and skips packages (the real client does too). A quarter skipped would be a
    # stream that stalls; the timing figures themselves are bench/rtde_timing.py's.
    assert missing / expected < 0.25
    # loose sanity bound: robot time keeps pace with the wall clock (a loaded machine slows it:
    # the loop skips the ticks it could not serve; CI once saw a third of the pace)
    assert 0.4 < ts[-1] - ts[0] < 2.4, "controller time must follow wall-clock time"
    assert ur.rtde.size_mismatches == 0

    at_rest = ur.rtde.packages_since(start)
    assert max(_max_abs(p["actual_qd"]) for p in at_rest) < 1e-3
    tcp_speed = max(_max_abs(p["actual_TCP_speed"]) for p in at_rest)
    assert tcp_speed < 1e-3, f"get_actual_tcp_speed() reports {tcp_speed:.2e} with the arm at rest"


def test_unread_realtime_socket_blocks_nobody(ur: UrbasicRobot, robot: Robot) -> None:
    second = UrbasicDashboard(robot.host, settle_s=0.0)
    second.connect()
    try:
        assert second.greeting == GREETING
        start = ur.rtde.package_count
        wall0 = time.monotonic()
        ts0 = ur.rtde.get("timestamp")
        answers: list[str] = []
        while time.monotonic() - wall0 < 5.0:
            ur.realtime.send(set_tcp_line([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
            answers.append(second.command("robotmode", timeout=10.0))
            time.sleep(0.3)
        ts1 = ur.rtde.get("timestamp")
        # After 5 s unread, the kernel's buffers for 30003 (about a second of its stream) are
        # full: a loop held by them would have stopped the robot's clock there for good. A
        # loaded machine slows the clock (the loop skips the ticks it could not serve), never
        # stops it; so the test asks for a clock that went on, and still goes on.
        assert ts1 - ts0 > 1.5, f"RTDE time advanced only {ts1 - ts0:.3f} s in 5 s"
        assert until(lambda: ur.rtde.get("timestamp") > ts1 + 0.5, timeout=10.0), (
            f"the robot's clock stopped at {ts1:.3f} s with 30003 unread"
        )
        ts = [float(p["timestamp"]) for p in ur.rtde.packages_since(start)]
        worst_gap = max(b - a for a, b in zip(ts, ts[1:], strict=False))
        # a loop held by the unread socket would stop the robot's clock (checked above) and
        # leave a gap of seconds; a client thread that a loaded machine did not run for a
        # few hundred ms misses the packages of that time (the robot drops frames to a
        # reader that is behind), which is no stall of the robot
        assert worst_gap < 1.0, f"RTDE stalled for {worst_gap:.3f} s while 30003 went unread"
        assert len(answers) >= 5 and all(a == "Robotmode: RUNNING" for a in answers), answers

        ur.realtime.send("write_output_integer_register(1, 4242)\n")
        try:
            ur.rtde.wait_for(lambda d: d["output_int_register_1"] == 4242, timeout=2.0)
        except TimeoutError:
            pytest.fail(f"a line sent after 5 s of not reading 30003 never ran\n{_log_tail(robot)}")
        assert robot.process.poll() is None
    finally:
        second.close()


def test_movej_finishes_on_target_in_trapezoid_time(ur: UrbasicRobot, robot: Robot) -> None:
    q0 = list(ur.rtde.get("actual_q"))
    target = [round(q, 4) for q in q0]
    target[0] += 1.0
    target[1] -= 0.3
    target[2] += 0.4
    target[5] += 0.5
    start = ur.rtde.package_count
    run = ur.movej(target, timeout=15.0)
    assert run.outcome is ProgramOutcome.FINISHED, f"{run}\n{_log_tail(robot)}"
    assert run.sent_text.startswith("def move_j():\n  write_output_boolean_register(0, True)\n")

    q = ur.rtde.get("actual_q")
    assert _diff(q, target) < 1e-3, f"ended at {q}, sent {target}"
    expected = _trapezoid_time(1.0, 1.4, 1.05)
    took = _motion_time(ur.rtde.packages_since(start), q0, target)
    assert 0.7 * expected < took < 1.3 * expected, f"took {took:.3f} s, UR: {expected:.3f} s"


def test_movel_reaches_pose_on_a_straight_line(ur: UrbasicRobot, robot: Robot) -> None:
    p0 = list(ur.rtde.get("actual_TCP_pose"))
    target = [round(x, 4) for x in p0]
    target[0] += 0.03
    target[1] -= 0.02
    target[2] -= 0.05
    start = ur.rtde.package_count
    run = ur.movel(target, timeout=15.0)
    assert run.outcome is ProgramOutcome.FINISHED, f"{run}\n{_log_tail(robot)}"
    assert "movel( p[" in run.sent_text

    pose = ur.rtde.get("actual_TCP_pose")
    assert math.dist(pose[:3], target[:3]) < 1e-3, f"ended at {pose}, sent {target}"
    assert _rot_error(pose[3:], target[3:]) < 1e-3
    a, b = np.array(p0[:3]), np.array(target[:3])
    axis = (b - a) / np.linalg.norm(b - a)
    worst = 0.0
    for p in ur.rtde.packages_since(start):
        rel = np.array(p["actual_TCP_pose"][:3]) - a
        worst = max(worst, float(np.linalg.norm(rel - np.dot(rel, axis) * axis)))
    assert worst < 2e-3, f"TCP left the straight line by {worst * 1e3:.2f} mm"


def test_unreachable_movel_does_not_move_or_finish(ur: UrbasicRobot, robot: Robot) -> None:
    q0 = ur.rtde.get("actual_q")
    start = ur.rtde.package_count
    run = ur.movel([2, 0, 0, 0, 3.14, 0], timeout=15.0)
    assert "movel( p[2.0, 0.0, 0.0, 0.0, 3.14, 0.0], a=1.2, v=0.25,  r=0)" in run.sent_text
    # The program starts (bit 0) and then fails at the movel: URBasic reports "Program Stopped
    # but not finished" (or a safety stop), never "finished" and never "not able to run".
    assert run.outcome in {ProgramOutcome.STOPPED_NOT_FINISHED, ProgramOutcome.SAFETY_STOP}, (
        f"URBasic saw {run.outcome} for an unreachable target\n{_log_tail(robot)}"
    )
    moved = max(_diff(p["actual_q"], q0) for p in ur.rtde.packages_since(start))
    assert moved < 1e-3, f"the arm moved {moved:.4f} rad towards an unreachable pose"


def test_get_inverse_kin_through_output_registers(ur: UrbasicRobot, robot: Robot) -> None:
    q0 = list(ur.rtde.get("actual_q"))
    q_goal = [q + dq for q, dq in zip(q0, (0.3, -0.2, 0.25, 0.1, -0.15, 0.2), strict=False)]
    tcp = (0.0, 0.0, HANDE_TCP_Z_M, 0.0, 0.0, 0.0)  # the default scene's boot TCP (fingertips)
    x = list(fk_tcp(UR3E, q_goal, tcp))
    run, joints = ur.get_inverse_kin(x, qnear=q0)
    assert run.outcome is ProgramOutcome.FINISHED, f"{run}\n{_log_tail(robot)}"
    assert "kin = get_inverse_kin(p[" in run.sent_text
    got = fk_tcp(UR3E, joints, tcp)
    assert math.dist(got[:3], x[:3]) < 1e-6, f"FK of {joints} is {got}, asked {x}"
    assert _rot_error(got[3:], x[3:]) < 1e-6
    assert _diff(ur.rtde.get("actual_q"), q0) < 1e-3, "get_inverse_kin must not move the arm"


def test_stopj_line_stops_a_long_movej(ur: UrbasicRobot, robot: Robot) -> None:
    q0 = list(ur.rtde.get("actual_q"))
    target = [round(q, 4) for q in q0]
    target[0] += 3.0
    run = ur.movej(target, wait=False)
    try:
        ur.rtde.wait_for(lambda d: _max_abs(d["actual_qd"]) > 0.5, timeout=3.0)
    except TimeoutError:
        pytest.fail(f"the movej never got going; URBasic saw {run}\n{_log_tail(robot)}")
    stop_sent = time.monotonic()
    ur.stopj(2.0)
    ur.rtde.wait_for(lambda d: _max_abs(d["actual_qd"]) < 1e-2, timeout=3.0)
    took = time.monotonic() - stop_sent
    assert took < 1.5, f"stopj(2.0) took {took:.2f} s to stop the arm"
    q_stop = ur.rtde.get("actual_q")
    assert abs(q_stop[0] - target[0]) > 0.5, "the arm reached the movej target despite stopj"
    ur.realtime.wait_idle(timeout=5.0)
    assert run.outcome is not ProgramOutcome.FINISHED
    after = ur.rtde.package_count
    _observe(0.3)
    drift = max(_diff(p["actual_q"], q_stop) for p in ur.rtde.packages_since(after))
    assert drift < 1e-3, f"the arm moved {drift:.4f} rad after stopping: it resumed the movej"


def test_cold_boot_reset_error_powers_on(cold_robot: Robot) -> None:
    ur = UrbasicRobot(cold_robot.host, with_gripper=False, settle_s=0.0)
    try:
        assert not ur.rtde.get("robot_status_bits") & 1, "cold boot must start with power off"
        t0 = time.monotonic()
        ur.reset_error()
        assert "Powering on" in ur.dashboard.replies
        assert "Brake releasing" in ur.dashboard.replies
        left = 10.0 - (time.monotonic() - t0)
        d = ur.rtde.wait_for(
            lambda d: d["robot_mode"] == ROBOT_MODE_RUNNING and d["robot_status_bits"] & 1,
            timeout=max(left, 0.0),
        )
        assert d["robot_mode"] == ROBOT_MODE_RUNNING
    finally:
        ur.shutdown()


def test_gripper_activate_close_open(robot: Robot) -> None:
    ur = UrbasicRobot(robot.host, opened_gripper_size_mm=40.0)
    try:
        g = ur.gripper
        assert g is not None
        seen = [g.get_sta()]
        assert g.activate()
        deadline = time.monotonic() + 5.0
        while seen[-1] != 3 and time.monotonic() < deadline:
            sta = g.get_sta()
            if sta != seen[-1]:
                seen.append(sta)
            time.sleep(0.02)
        assert seen == [0, 1, 3], f"STA went {seen}"
        assert g.is_activated()

        assert g.close()
        time.sleep(0.3)  # ISCoin's closeAndCheckSize sleeps before polling OBJ
        g.wait_until_stopped(timeout=5.0)
        assert g.get_obj() == 3, "nothing between the fingers: arrival without contact"
        pos = g.get_position()
        assert 245 <= pos <= 255, f"closed POS {pos}"
        assert g.estimated_position_mm() < 1.0

        assert g.open()
        time.sleep(0.3)
        g.wait_until_stopped(timeout=5.0)
        assert g.get_obj() == 3
        assert g.get_position() <= 15
        assert g.estimated_position_mm() > 37.0
        assert g.get_fault() == (0, 0)
    finally:
        ur.shutdown()
