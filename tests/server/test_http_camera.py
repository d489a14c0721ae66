from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rtde_emu.controller.world import capture_world
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.mujoco_plant import DEFAULT_SCENE, MujocoPlant
from rtde_emu.physics.robots import UR3E
from rtde_emu.server.camera import RenderWorker, gl_backends, spawn_worker

HOME = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
# tool pointing down with the wrist camera (49 mm along tool x, i.e. base -x) over the cube
OVER_CUBE = [
    float(v)
    for v in kin.ik_nearest(
        UR3E,
        [0.049, -0.30, 0.15, 0.0, np.pi, 0.0],
        [1.1, -1.6, 1.8, -1.8, -1.57, -0.45],
        tcp=(0.0, 0.0, 0.15, 0.0, 0.0, 0.0),
    )  # type: ignore[union-attr]
]


@pytest.fixture(scope="module")
def worker() -> Iterator[RenderWorker]:
    w = RenderWorker(DEFAULT_SCENE)
    w.start()
    if not w.available:
        pytest.fail(f"offscreen rendering is unavailable on this machine: {w.error}")
    yield w
    w.close()


def _frame(worker: RenderWorker, q: list[float], **kw: object) -> Image.Image:
    plant = MujocoPlant(DEFAULT_SCENE)
    plant.reset(q)
    args = {"camera": "wrist_camera", "kind": "color", "width": 640, "height": 480, **kw}
    jpeg = worker.frame(capture_world(plant, 0), **args)  # type: ignore[arg-type]
    assert jpeg[:2] == b"\xff\xd8"  # JPEG start of image
    return Image.open(io.BytesIO(jpeg))


def test_wrist_camera_frames_decode_are_not_blank_and_follow_the_arm(worker: RenderWorker) -> None:
    home = _frame(worker, HOME)
    assert (home.format, home.size, home.mode) == ("JPEG", (640, 480), "RGB")
    a = np.asarray(home, dtype=float)
    assert a.std() > 10  # not a blank image
    over = np.asarray(_frame(worker, OVER_CUBE), dtype=float)

    def red(img: np.ndarray) -> int:
        return int(((img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80)).sum())

    assert red(a) < 50  # from home the camera looks at empty table
    assert red(over) > 2000  # above the cube it fills a good part of the view


def test_edges_and_magnitude_are_greyscale_and_other_cameras_and_sizes_work(
    worker: RenderWorker,
) -> None:
    for kind in ("edges", "magnitude"):
        img = _frame(worker, OVER_CUBE, kind=kind)
        assert img.mode == "L"
        assert np.asarray(img).std() > 5
    edges = np.asarray(_frame(worker, OVER_CUBE, kind="edges"))
    assert 0.001 < (edges > 128).mean() < 0.5  # thin lines, not a filled image
    small = _frame(worker, HOME, camera="overview", width=320, height=240)
    assert small.size == (320, 240)
    with pytest.raises(ValueError, match="unknown camera"):
        _frame(worker, HOME, camera="nope")


def test_without_gl_the_camera_is_unavailable_with_a_one_line_reason(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("MUJOCO_GL", "off")
    w = RenderWorker(DEFAULT_SCENE)
    w.start()
    assert not w.available
    assert w.error is not None and "no OpenGL" in w.error and "\n" not in w.error
    plant = MujocoPlant(DEFAULT_SCENE)
    with pytest.raises(RuntimeError, match="no OpenGL"):
        w.frame(capture_world(plant, 0), camera="wrist_camera", kind="color", width=64, height=48)


def test_the_start_up_probe_warns_without_starting_a_worker(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("MUJOCO_GL", "off")
    w = RenderWorker(DEFAULT_SCENE)
    assert w.probe() == "no OpenGL for offscreen rendering (MUJOCO_GL=off)"
    assert w.ready.is_set() and not w.available
    monkeypatch.setenv("MUJOCO_GL", "egl")
    w = RenderWorker(DEFAULT_SCENE)
    assert w.probe() is None  # libEGL is there; launch() or start() starts the worker
    assert not w.ready.is_set()


def _children() -> set[int]:
    out: set[int] = set()
    for task in Path("/proc/self/task").iterdir():
        with contextlib.suppress(FileNotFoundError):  # a thread that just ended
            out |= {int(c) for c in (task / "children").read_text().split()}
    return out


def test_a_launched_worker_starts_in_the_background_and_close_stops_one_still_starting() -> None:
    # launch() returns at once with the worker process started: the HTTP process does its
    # own start-up meanwhile, and the worker is ready when the first frame is asked for
    before = _children()
    w = RenderWorker(DEFAULT_SCENE)
    assert w.launch() is None
    (pid,) = _children() - before
    assert not w.ready.is_set()
    w.start()
    assert w.available, w.error
    assert _children() - before == {pid}  # start() used the launched process, no second one
    w.close()
    assert not _children() - before
    # a robot stopped while its camera is still starting leaves no render process behind
    w = RenderWorker(DEFAULT_SCENE)
    w.launch()
    (pid,) = _children() - before
    w.close()
    assert not Path(f"/proc/{pid}").exists()  # stopped and reaped
    w.start()  # after close, nothing starts again
    assert not w.available and not _children() - before


def test_a_worker_started_elsewhere_and_handed_over_draws_and_ends_with_its_pipes() -> None:
    # the emulator starts the HTTP process's worker and hands it over (server/http_process.py):
    # here this process plays both parts, handing over copies of the pipes' ends
    proc = spawn_worker(DEFAULT_SCENE, "ur3e", None, gl_backends()[0])
    assert not isinstance(proc, str), proc
    assert proc.stdin is not None and proc.stdout is not None
    # at the lowest priority from its start: its set-up never takes a core from a robot
    assert os.getpriority(os.PRIO_PROCESS, proc.pid) == 19
    w = RenderWorker(DEFAULT_SCENE)
    w.adopt(gl_backends()[0], proc.pid, os.dup(proc.stdin.fileno()), os.dup(proc.stdout.fileno()))
    proc.stdin.close()
    proc.stdout.close()
    before = _children()
    assert w.launch() is None and _children() == before  # it starts no second worker
    w.start()
    assert w.available, w.error
    assert np.asarray(_frame(w, HOME), dtype=float).std() > 10
    w.close()  # its pipes closed: the worker ends, and its parent waits for it
    assert proc.wait(timeout=10) is not None


def test_a_worker_started_at_the_program_entry_is_handed_over_once_and_only_for_its_scene(
    tmp_path: Path,
) -> None:
    # rtde-emu starts the render worker before its imports (__main__.start_camera_early); the
    # HTTP process gets it only if it draws the robot's scene, arm and cell, and only once
    from rtde_emu.__main__ import start_camera_early
    from rtde_emu.server import camera

    backend = gl_backends()[0]
    before = _children()
    start_camera_early(["--no-camera"])
    start_camera_early(["--physics", "kinematic"])
    start_camera_early(["fleet", "--robots", "2"])
    assert _children() == before and camera.take_early(DEFAULT_SCENE, "ur3e", None, backend) is None
    start_camera_early(["--robot", "UR5E", "--host", "127.0.0.9"])  # the arm as a user spells it
    (pid,) = _children() - before
    proc = camera.take_early(DEFAULT_SCENE, "ur5e", None, backend)
    assert proc is not None and proc.pid == pid
    assert camera.take_early(DEFAULT_SCENE, "ur5e", None, backend) is None  # taken
    w = RenderWorker(DEFAULT_SCENE, robot="ur5e")
    assert proc.stdin is not None and proc.stdout is not None
    w.adopt(backend, proc.pid, os.dup(proc.stdin.fileno()), os.dup(proc.stdout.fileno()))
    proc.stdin.close()
    proc.stdout.close()
    w.start()
    assert w.available, w.error
    w.close()
    assert proc.wait(timeout=10) is not None
    # one started for another scene is stopped, not used
    other = tmp_path / "other.xml"
    other.write_text(DEFAULT_SCENE.read_text())
    start_camera_early(["--scene", str(other)])
    (pid,) = _children() - before
    assert camera.take_early(DEFAULT_SCENE, "ur3e", None, backend) is None
    assert not Path(f"/proc/{pid}").exists()  # stopped and reaped
