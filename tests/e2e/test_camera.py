"""The wrist camera on HTTP 4242 of a running rtde-emu, read the way ISCoin reads it."""

from __future__ import annotations

import io
import json
import socket
import urllib.error
import urllib.request
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.e2e.conftest import Robot
from tests.support.dashboard import Dashboard
from tests.support.polling import until

pytestmark = pytest.mark.e2e

# tool down, wrist camera (49 mm along tool x) straight over the default scene's red cube
OVER_CUBE = "movel(p[0.049, -0.30, 0.15, 0, 3.14159, 0], a=1.2, v=0.5)"


def _get(host: str, path: str, timeout: float = 30.0) -> tuple[int, bytes, str]:
    try:
        with urllib.request.urlopen(f"http://{host}:4242{path}", timeout=timeout) as r:
            return r.status, r.read(), r.headers.get("Content-Type", "")
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read(), exc.headers.get("Content-Type", "")


def _image(host: str, kind: str = "color") -> np.ndarray:
    status, body, ctype = _get(host, f"/current.jpg?type={kind}")
    assert (status, ctype) == (200, "image/jpeg"), body[:200]
    img = Image.open(io.BytesIO(body))
    assert img.format == "JPEG" and img.size == (640, 480)
    return np.asarray(img, dtype=float)


def _red(img: np.ndarray) -> int:
    return int(((img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80)).sum())


def test_camera_jpeg_decodes_is_not_blank_and_changes_when_the_arm_moves(robot: Robot) -> None:
    home = _image(robot.host)
    assert home.std() > 10
    assert _red(home) < 50
    for kind in ("edges", "magnitude"):
        assert _image(robot.host, kind).std() > 5
    with socket.create_connection((robot.host, 30003), timeout=2) as s:
        s.sendall(f"def look():\n  set_tcp(p[0, 0, 0.15, 0, 0, 0])\n  {OVER_CUBE}\nend\n".encode())

    def arrived() -> bool:
        w = json.loads(_get(robot.host, "/world")[1])
        pose = w["robot"]["actual_TCP_pose"]
        return bool(np.allclose(pose[:3], [0.049, -0.30, 0.15], atol=1e-3))

    assert until(arrived, 15.0)
    assert _red(_image(robot.host)) > 2000  # the red cube below the camera
    status, body, ctype = _get(robot.host, "/getcamerasettings")
    assert status == 200 and ctype == "application/json"
    assert json.loads(body)["cameraSettings"]["focusMax"] == 1023
    world = json.loads(_get(robot.host, "/world")[1])
    assert world["camera"]["available"] and world["camera"]["frames"] >= 4
    assert world["objects"]["cube"]["position"] == pytest.approx([0.0, -0.30, 0.015], abs=1e-3)


def test_the_camera_is_ready_before_its_first_frame_is_asked_for(robot: Robot) -> None:
    # the render worker starts with the robot, not at the first request: /world reports the
    # camera available while no frame has been asked for yet, so the first one comes quickly
    def camera() -> dict[str, object]:
        return dict(json.loads(_get(robot.host, "/world")[1])["camera"])

    assert until(lambda: bool(camera()["available"]), 30.0), camera()
    assert camera()["frames"] == 0 and camera()["backend"] in ("egl", "osmesa")
    assert _image(robot.host).std() > 10


def test_a_robot_stopped_while_its_camera_starts_leaves_no_process_behind(
    emulator: Callable[..., Robot],
) -> None:
    robot = emulator()
    # the render worker starts with the robot: it is there, maybe still starting, at once
    (worker,) = [c for c in _children(robot.process.pid) if "render_worker" in _cmdline(c)]
    (http,) = [c for c in _children(robot.process.pid) if "http_process" in _cmdline(c)]
    robot.stop()
    assert until(lambda: not Path(f"/proc/{worker}").exists(), 10.0)
    assert until(lambda: not Path(f"/proc/{http}").exists(), 10.0)


def test_without_gl_the_camera_answers_503_and_the_robot_still_runs(
    emulator: Callable[..., Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MUJOCO_GL", "off")
    robot = emulator()
    status, body, _ = _get(robot.host, "/current.jpg?type=color")
    assert status == 503
    assert b"wrist camera unavailable: no OpenGL" in body
    assert until(lambda: "rtde-emu: warning: wrist camera off" in robot.log(), 5.0)
    warnings = [ln for ln in robot.log().splitlines() if "wrist camera off" in ln]
    assert len(warnings) == 1
    assert _get(robot.host, "/world")[0] == 200
    with Dashboard(robot.host) as db:
        assert db.raw("robotmode") == b"Robotmode: RUNNING\n"


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


def _cmdline(pid: int) -> str:
    return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()


def test_http_runs_in_its_own_process_and_comes_back_when_it_dies(robot: Robot) -> None:
    import os
    import signal

    assert _get(robot.host, "/world")[0] == 200
    (http_pid,) = [c for c in _children(robot.process.pid) if "http_process" in _cmdline(c)]
    os.kill(http_pid, signal.SIGKILL)

    # the emulator keeps its listening socket and starts the HTTP process again; until the
    # new process serves, a request waits in the listener's backlog (and may time out here)
    def world_answers() -> bool:
        try:
            return _get(robot.host, "/world", timeout=2)[0] == 200
        except OSError:
            return False

    assert until(world_answers, 20)
    (again,) = [c for c in _children(robot.process.pid) if "http_process" in _cmdline(c)]
    assert again != http_pid
    # the robot itself never noticed: its dashboard and stream kept going
    with Dashboard(robot.host) as db:
        assert db.raw("robotmode") == b"Robotmode: RUNNING\n"
