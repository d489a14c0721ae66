"""The wheel a user installs: it carries the scenes and starts outside the checkout.

The wheel is built from a copy of the sources with pip's build isolation (the build system a
user's pip runs), installed with ``--no-deps`` into a fresh venv in a temporary folder, and the
venv reaches the dependencies through a ``.pth`` file naming this test venv's site-packages.
That keeps the test at a few seconds and offline: a full ``pip install`` would download mujoco
and numpy again, which says nothing about our wheel. A ``.pth`` path, unlike the test venv's
own site-packages, does not run the editable install's import hook, so ``rtde_emu`` can only come
from the wheel (the first test shows it does).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import urllib.request
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from rtde_emu.testing import claim_host
from tests.robot_checks import camera_jpeg, ur_rtde_moves_the_arm, wait_for_banner
from tests.support.dashboard import Dashboard

pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(
        ROOT / "rtde_emu", src / "rtde_emu", ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
    )
    dist = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (built,) = dist.glob("rtde_emu-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    home = tmp_path_factory.mktemp("user") / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(home)], check=True, timeout=60
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(home / "bin" / "python"),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    site = subprocess.run(
        [
            str(home / "bin" / "python"),
            "-c",
            "import sysconfig; print(sysconfig.get_paths()['purelib'])",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    (Path(site) / "test-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return home


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}


@pytest.fixture
def start(tmp_path: Path) -> Iterator[Callable[..., str]]:
    procs: list[subprocess.Popen[bytes]] = []
    claims = []

    def run(*command: str) -> str:
        claim = claim_host()  # held while the robot runs, as the ur_robot fixtures do
        claims.append(claim)
        host = claim.host
        log = tmp_path / f"{host}.log"
        with log.open("wb") as out:
            proc = subprocess.Popen(
                [*command, "--host", host],
                cwd=tmp_path,
                env=_env(),
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        procs.append(proc)
        wait_for_banner(proc, log)
        return host

    try:
        yield run
    finally:
        codes = []
        for proc in procs:
            proc.send_signal(signal.SIGTERM)
            codes.append(proc.wait(timeout=10))
        for claim in claims:
            claim.release()
    assert codes == [0] * len(procs)


def test_the_wheel_carries_the_scenes_the_grammar_and_the_command(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for scene in ("default", "pick_and_place"):
        assert f"rtde_emu/models/scenes/{scene}.xml" in names
    assert {
        "rtde_emu/models/hande/hande.xml",
        "rtde_emu/script/urscript.lark",
        "rtde_emu/py.typed",
        "rtde_emu/server/live/index.html",
    } <= names  # the live view's page
    assert not any(n.startswith(("tests/", "models/", "bench/")) for n in names)
    entry_points = zipfile.ZipFile(wheel).read("rtde_emu-0.1.0.dist-info/entry_points.txt")
    assert b"rtde-emu = rtde_emu.__main__:main" in entry_points


def test_the_installed_package_is_the_wheel_not_the_checkout(venv: Path, tmp_path: Path) -> None:
    out = subprocess.run(
        [
            str(venv / "bin" / "python"),
            "-c",
            "import rtde_emu.config as c; print(c.__file__); print(c.DEFAULT_SCENE.is_file())",
        ],
        cwd=tmp_path,
        env=_env(),
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert out[0].startswith(str(venv)) and out[1] == "True"


def _world(host: str) -> dict:  # type: ignore[type-arg]
    with urllib.request.urlopen(f"http://{host}:4242/world", timeout=10) as r:
        return json.load(r)  # type: ignore[no-any-return]


def test_console_script_serves_ur_rtde_with_a_builtin_scene_by_name(
    venv: Path, start: Callable[..., str]
) -> None:
    host = start(str(venv / "bin" / "rtde-emu"), "--scene", "pick_and_place")
    ur_rtde_moves_the_arm(host)
    objects = _world(host)["objects"]
    assert len(objects) == 3  # the three cubes of the packaged pick_and_place.xml


def test_python_m_serves_the_dashboard_and_the_camera(
    venv: Path, start: Callable[..., str]
) -> None:
    host = start(str(venv / "bin" / "python"), "-m", "rtde_emu")
    with Dashboard(host, timeout=5) as db:
        assert db.greeting == b"Connected: Universal Robots Dashboard Server\n"
        assert db.ask("robotmode") == "Robotmode: RUNNING"
    assert camera_jpeg(host) == (640, 480)  # the render worker found the packaged scene too
