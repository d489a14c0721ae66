"""What a user checks first on a robot they just started some way (wheel, fleet, container).

Real clients only: ur_rtde moves the arm, HTTP 4242 returns a JPEG (the dashboard: the test
kit's ``tests.support.dashboard``).
"""

from __future__ import annotations

import io
import subprocess
import time
import urllib.request
from pathlib import Path

from tests.support.launcher import wait_serving


def ur_rtde_moves_the_arm(host: str, delta: float = 0.25) -> None:
    """ur_rtde's control interface moves the base joint; its receive interface sees it there."""
    import rtde_control
    import rtde_receive

    receive = rtde_receive.RTDEReceiveInterface(host)
    try:
        q0 = receive.getActualQ()
        goal = [q0[0] + delta, *q0[1:]]
        control = rtde_control.RTDEControlInterface(host)
        try:
            assert control.moveJ(goal, 1.4, 1.05)
        finally:
            control.stopScript()
            control.disconnect()
        deadline = time.monotonic() + 5
        while abs(receive.getActualQ()[0] - goal[0]) > 1e-3 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert abs(receive.getActualQ()[0] - goal[0]) < 1e-3, (q0, receive.getActualQ())
    finally:
        receive.disconnect()


def camera_jpeg(host: str, timeout: float = 60.0) -> tuple[int, int]:
    """GET /current.jpg: a JPEG that decodes; returns its (width, height)."""
    from PIL import Image

    with urllib.request.urlopen(f"http://{host}:4242/current.jpg", timeout=timeout) as r:
        assert r.status == 200 and r.headers["Content-Type"] == "image/jpeg"
        body = r.read()
    assert body[:2] == b"\xff\xd8" and body[-2:] == b"\xff\xd9"
    image = Image.open(io.BytesIO(body))
    assert image.format == "JPEG"
    return image.size


def wait_for_banner(proc: subprocess.Popen[bytes], log: Path, timeout: float = 30.0) -> float:
    """Seconds until the process printed its banner's last line; fails with its log if not."""
    t0 = time.monotonic()
    if wait_serving(proc, [], log_path=log, timeout=timeout):
        return time.monotonic() - t0
    raise AssertionError(
        f"no banner (exit status {proc.poll()}):\n{log.read_text(errors='replace')}"
    )
