"""ur_rtde moveL with a path list and blend radii (issue: motion that matches the real UR3e)."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator

import pytest

from tests.e2e.conftest import Robot, start_robot, stop_robot
from tests.support.rtde import RtdeClient

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def arm(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    robot = start_robot(tmp_path_factory.mktemp("path"))
    try:
        yield robot
    finally:
        stop_robot(robot)


def test_movel_path_with_blends_passes_the_corners_without_stopping(arm: Robot) -> None:
    import rtde_control
    import rtde_receive

    c = rtde_control.RTDEControlInterface(arm.host)
    r = rtde_receive.RTDEReceiveInterface(arm.host)
    try:
        p0 = r.getActualTCPPose()
        v, a, blend = 0.2, 1.2, 0.02
        corners = [
            [p0[0] + 0.08, p0[1], p0[2], *p0[3:]],
            [p0[0] + 0.08, p0[1] - 0.08, p0[2], *p0[3:]],
            [p0[0], p0[1] - 0.08, p0[2], *p0[3:]],
        ]
        path = [[*corners[0], v, a, blend], [*corners[1], v, a, blend], [*corners[2], v, a, 0.0]]
        # every frame of the robot's own 500 Hz stream, read on a socket of its own: the kernel
        # keeps the frames while this process waits for a core, so a loaded machine leaves no
        # hole in the path (a thread polling ur_rtde's latest pose would skip the corners then)
        stream = RtdeClient(arm.host).subscribe(["actual_TCP_pose", "actual_TCP_speed"])
        samples: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
        done = threading.Event()

        def sample() -> None:
            while not done.is_set():
                d = stream.data()
                samples.append((d["actual_TCP_pose"], d["actual_TCP_speed"]))

        t = threading.Thread(target=sample)
        t.start()
        try:
            assert c.moveL(path)
        finally:
            time.sleep(0.05)  # the frames of the move's last ticks
            done.set()
            t.join()
            stream.close()
        end = r.getActualTCPPose()
        assert math.dist(end[:3], corners[2][:3]) < 1e-3
        for corner in corners[:2]:
            d = [math.dist(p[:3], corner[:3]) for p, _ in samples]
            i = min(range(len(d)), key=d.__getitem__)
            assert 1e-3 < d[i] < blend  # cut inside the blend radius, not visited
            speed = math.hypot(*samples[i][1][:3])
            assert speed > 0.3 * v  # no stop at the blended corner
    finally:
        c.disconnect()
        r.disconnect()
