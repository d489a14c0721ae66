"""The image built and run in a real container engine (podman), checked with real clients.

Opt-in: ``make container-check`` (installs podman, runc and debootstrap when missing, sets
RTDE_EMU_CONTAINER=1). Without a registry the base image is made here: ``debootstrap`` of the
machine's own Debian release from the mirror its apt sources name, imported into podman, then
``docker/Dockerfile`` is built on it with ``--build-arg BASE=...``. Containers run with host
networking, each robot bound to a loopback address of its own, exactly as users run a classroom
on one machine. Each step prints its figure (build time, image size, start-up time). Everything
made here (containers, pods, images, the root file system) is removed at the end.
``RTDE_EMU_CONTAINER_BASE=python:3.11-slim-bookworm`` builds on that image instead of a
debootstrapped one (where a registry is reachable: the users' default base).

Engine settings and why each is needed: docker/README.md.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from tests.robot_checks import camera_jpeg, ur_rtde_moves_the_arm
from tests.support.dashboard import ask
from tests.support.launcher import claim_host, claimed_block, greets
from tests.support.polling import until

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [
    pytest.mark.container,
    pytest.mark.timeout(900),
    pytest.mark.skipif(
        os.environ.get("RTDE_EMU_CONTAINER") != "1", reason="opt-in: make container-check"
    ),
]

CONTAINERS_CONF = """\
[containers]
default_ulimits = []
[engine]
cgroup_manager = "cgroupfs"
runtime = "runc"
"""


def _figure(text: str) -> None:
    print(f"\ncontainer-check: {text}", file=sys.stderr, flush=True)


@dataclass
class Engine:
    """podman with this machine's settings; remembers what it made so that it can remove it."""

    env: dict[str, str]
    tag: str
    images: list[str] = field(default_factory=list)
    containers: list[str] = field(default_factory=list)
    projects: list[tuple[Path, str, dict[str, str]]] = field(default_factory=list)

    def __call__(
        self,
        *args: str,
        timeout: float = 120,
        check: bool = True,
        env: dict[str, str] | None = None,
    ) -> subprocess.CompletedProcess[str]:
        proc = subprocess.run(
            ["podman", *args],
            env={**self.env, **(env or {})},
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if check and proc.returncode != 0:
            raise AssertionError(
                f"podman {' '.join(args)}: {proc.returncode}\n{proc.stderr[-3000:]}"
            )
        return proc

    def compose(
        self, file: Path, project: str, *args: str, env: dict[str, str], timeout: float = 180
    ) -> subprocess.CompletedProcess[str]:
        exe = Path(sys.executable).parent / "podman-compose"
        proc = subprocess.run(
            [str(exe), "-p", project, "-f", str(file), *args],
            env={**self.env, **env},
            capture_output=True,
            text=True,
            timeout=timeout,
            cwd=ROOT,
        )
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
        return proc

    def cleanup(self) -> None:
        for file, project, env in self.projects:
            subprocess.run(
                [
                    str(Path(sys.executable).parent / "podman-compose"),
                    "-p",
                    project,
                    "-f",
                    str(file),
                    "down",
                    "-t",
                    "5",
                ],
                env={**self.env, **env},
                capture_output=True,
                timeout=120,
                cwd=ROOT,
            )
        for name in self.containers:
            self("rm", "-f", "-t", "5", name, check=False)
        for image in reversed(self.images):
            self("rmi", "-f", image, check=False)


def _debian_mirror() -> tuple[str, str]:
    """(release codename, mirror URI) of this machine's own apt sources."""
    codename = re.search(r"^VERSION_CODENAME=(\w+)", Path("/etc/os-release").read_text(), re.M)
    assert codename, "not a Debian release"
    suite = codename.group(1)
    files = [Path("/etc/apt/sources.list"), *sorted(Path("/etc/apt/sources.list.d").glob("*"))]
    for f in files:
        if not f.is_file():
            continue
        text = f.read_text(errors="replace")
        if f.suffix == ".sources":
            for stanza in re.split(r"\n\s*\n", text):
                fields = dict(re.findall(r"^(\w[\w-]*):\s*(.*)$", stanza, re.M))
                if (
                    "deb" in fields.get("Types", "").split()
                    and suite in fields.get("Suites", "").split()
                ):
                    return suite, fields["URIs"].split()[0]
        elif f.suffix == ".list" or f.name == "sources.list":
            for m in re.finditer(r"^deb\s+(?:\[[^]]*\]\s+)?(\S+)\s+(\S+)", text, re.M):
                if m.group(2) == suite:
                    return suite, m.group(1)
    raise AssertionError(f"no apt source for {suite} on this machine")


def _pip_cert() -> str | None:
    """The CA bundle this machine's pip trusts, if it names one."""
    cert = os.environ.get("PIP_CERT")
    if not cert:
        out = subprocess.run(
            [sys.executable, "-m", "pip", "config", "list"],
            capture_output=True,
            text=True,
            timeout=60,
        ).stdout
        m = re.search(r"cert='([^']+)'", out)
        cert = m.group(1) if m else None
    return cert if cert and Path(cert).is_file() else None


@pytest.fixture(scope="module")
def engine(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Engine]:
    for tool in ("podman", "runc", "debootstrap"):
        assert shutil.which(tool), f"{tool} missing: make container-check installs it"
    conf = tmp_path_factory.mktemp("engine") / "containers.conf"
    conf.write_text(CONTAINERS_CONF)
    e = Engine(env={**os.environ, "CONTAINERS_CONF": str(conf)}, tag=f"check-{os.getpid()}")
    e("info")
    try:
        yield e
    finally:
        e.cleanup()


@pytest.fixture(scope="module")
def base(engine: Engine, tmp_path_factory: pytest.TempPathFactory) -> str:
    given = os.environ.get("RTDE_EMU_CONTAINER_BASE")
    if given:  # e.g. python:3.11-slim-bookworm where a registry is reachable; left in place
        return given
    suite, mirror = _debian_mirror()
    rootfs = tmp_path_factory.mktemp("rootfs")
    name = f"localhost/rtde-emu-base:{engine.tag}"
    t0 = time.monotonic()
    try:
        subprocess.run(
            ["debootstrap", "--variant=minbase", suite, str(rootfs), mirror],
            check=True,
            capture_output=True,
            timeout=600,
        )
        shutil.rmtree(rootfs / "var" / "cache" / "apt" / "archives", ignore_errors=True)
        engine.images.append(name)
        with subprocess.Popen(["tar", "-C", str(rootfs), "-c", "."], stdout=subprocess.PIPE) as tar:
            subprocess.run(
                ["podman", "import", "-", name],
                stdin=tar.stdout,
                env=engine.env,
                check=True,
                capture_output=True,
                timeout=300,
            )
        assert tar.returncode == 0
    finally:
        shutil.rmtree(rootfs, ignore_errors=True)
    _figure(f"Debian {suite} base (debootstrap minbase + import): {time.monotonic() - t0:.0f} s")
    return name


@pytest.fixture(scope="module")
def image(engine: Engine, base: str) -> str:
    name = f"localhost/rtde-emu:{engine.tag}"
    args = [
        "build",
        "--format",
        "docker",
        "--layers=false",
        "--network=host",
        "--build-arg",
        f"BASE={base}",
        "-t",
        name,
        "-f",
        "docker/Dockerfile",
    ]
    cert = _pip_cert()
    if cert:  # mounted at a path of its own: over the image's bundle it breaks ca-certificates
        args += [
            "--volume",
            f"{cert}:/run/host-ca.crt:ro",
            "--build-arg",
            "PIP_CERT=/run/host-ca.crt",
        ]
    t0 = time.monotonic()
    engine.images.append(name)
    proc = subprocess.run(
        ["podman", *args, str(ROOT)], env=engine.env, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    size = int(engine("image", "inspect", "--format", "{{.Size}}", name).stdout)
    _figure(f"image build: {time.monotonic() - t0:.0f} s, image size {size / 1e6:.0f} MB")
    return name


def _wait_for_greeting(host: str, timeout: float = 60) -> float:
    t0 = time.monotonic()
    assert until(lambda: greets(host), timeout, 0.05), (
        f"no dashboard greeting on {host} within {timeout} s"
    )
    return time.monotonic() - t0


def test_image_runs_unprivileged_with_the_dashboard_health_check(
    engine: Engine, image: str
) -> None:
    data = json.loads(engine("image", "inspect", image).stdout)[0]
    config = data["Config"]
    assert config["User"] == "10001:10001"
    health = data.get("Healthcheck") or config.get("Healthcheck")  # podman: beside Config
    assert health and health["Test"] == ["CMD", "python", "-m", "rtde_emu.health"]
    # a shell wrapper puts --robot $RTDE_EMU_ROBOT before the options, then execs rtde-emu
    entry = config["Entrypoint"]
    assert entry[:2] == ["/bin/sh", "-c"] and "exec rtde-emu" in entry[2]
    assert "RTDE_EMU_ROBOT" in entry[2]
    assert "RTDE_EMU_ROBOT=ur3e" in config.get("Env", [])
    assert config["Cmd"] == ["--host", "0.0.0.0"]


@pytest.fixture
def host() -> Iterator[str]:
    """A loopback address of its own, held against other test runs as ur_robot holds it."""
    claim = claim_host()
    try:
        yield claim.host
    finally:
        claim.release()


def test_container_on_host_network_serves_ur_rtde_the_dashboard_and_the_camera(
    engine: Engine, image: str, host: str
) -> None:
    name = f"rtde-emu-{engine.tag}"
    engine.containers.append(name)
    t0 = time.monotonic()
    # read-only root, no capabilities: how the Kubernetes manifests run it
    engine(
        "run",
        "-d",
        "--name",
        name,
        "--network=host",
        "--read-only",
        "--cap-drop=ALL",
        "--security-opt=no-new-privileges",
        image,
        "--host",
        host,
    )
    started = t0 + _wait_for_greeting(host)
    _figure(f"start-up in the container (podman run to dashboard greeting): {started - t0:.2f} s")

    ur_rtde_moves_the_arm(host)
    assert ask(host, "robotmode", "PolyscopeVersion")[0] == "Robotmode: RUNNING"
    assert camera_jpeg(host) == (640, 480)
    _figure(f"{host}: ur_rtde moveJ ok, dashboard ok, camera 640x480 JPEG ok")

    assert engine("exec", name, "id", "-u").stdout.strip() == "10001"
    engine("healthcheck", "run", name)  # checks the --host it was started with, not 127.0.0.1
    assert "Traceback" not in engine("logs", name).stdout + engine("logs", name).stderr

    t1 = time.monotonic()
    engine("stop", "-t", "10", name)
    assert time.monotonic() - t1 < 8
    state = json.loads(engine("inspect", name).stdout)[0]["State"]
    assert state["ExitCode"] == 0


def _compose_env(image: str, host: str = "127.0.0.1") -> dict[str, str]:
    return {"RTDE_EMU_IMAGE": image, "RTDE_EMU_HOST": host}


def test_compose_runs_one_robot_on_the_chosen_address(
    engine: Engine, image: str, host: str
) -> None:
    env = _compose_env(image, host)
    project = f"rtde_emu_{engine.tag.replace('-', '_')}_one"
    file = ROOT / "docker" / "compose.yaml"
    engine.projects.append((file, project, env))
    engine.compose(file, project, "up", "-d", env=env)
    _wait_for_greeting(host)
    assert ask(host, "robotmode") == ["Robotmode: RUNNING"]
    engine("healthcheck", "run", f"{project}_robot_1")
    engine.compose(file, project, "down", "-t", "5", env=env)
    assert project not in engine("ps", "-a", "--format", "{{.Names}}").stdout
    _figure(f"compose, one robot on {host}: up, dashboard, health check, down ok")


def test_compose_classroom_of_three_from_the_fleet_command(
    engine: Engine, image: str, tmp_path: Path
) -> None:
    with claimed_block(3) as hosts:
        _classroom(engine, image, tmp_path, hosts)


def _classroom(engine: Engine, image: str, tmp_path: Path, hosts: list[str]) -> None:
    first = hosts[0]
    file = tmp_path / "classroom.yaml"
    file.write_text(
        subprocess.run(
            [
                sys.executable,
                "-m",
                "rtde_emu",
                "fleet",
                "--count",
                "3",
                "--first",
                first,
                "--compose",
                "--image",
                image,
            ],
            check=True,
            capture_output=True,
            text=True,
            cwd=ROOT,
        ).stdout
    )
    project = f"rtde_emu_{engine.tag.replace('-', '_')}_class"
    env = _compose_env(image)
    engine.projects.append((file, project, env))
    t0 = time.monotonic()
    engine.compose(file, project, "up", "-d", env=env)
    for host in hosts:
        _wait_for_greeting(host)
    _figure(
        f"compose classroom of 3 ({', '.join(hosts)}): all greeting after "
        f"{time.monotonic() - t0:.1f} s"
    )
    for host in hosts:
        assert ask(host, "robotmode") == ["Robotmode: RUNNING"]
    ur_rtde_moves_the_arm(hosts[1])
    for i in (1, 2, 3):
        engine("healthcheck", "run", f"{project}_ur3e-{i}_1")
    engine.compose(file, project, "down", "-t", "5", env=env)
    assert project not in engine("ps", "-a", "--format", "{{.Names}}").stdout
