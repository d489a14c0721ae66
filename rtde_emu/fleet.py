"""``rtde-emu fleet --count N [--robot MODELS] [--first 127.0.0.11] [robot options]``: a classroom.

Starts N robot processes, robot *i* on the *i*-th address from ``--first`` on (127.0.0.11,
127.0.0.12, ...), each with the fixed UR ports, since real clients hard-code them.

``--robot`` picks the arms (URSim's model names, :data:`rtde_emu.physics.robots.MODELS`): one
model for every robot (``--robot ur5e``), or a comma-separated list of ``MODEL`` or
``MODEL:COUNT`` items spelling robot 1, 2, ... in order (``--robot ur5e:20,ur10e:10`` is 20
UR5e then 10 UR10e). With ``--count`` the list is repeated round-robin up to N robots
(``--count 6 --robot ur5e,ur10e`` alternates); without it the list's length is N. The default is
``ur3e`` for every robot. Options the
fleet does not know (``--scene``, ``--cold-boot``, ``--physics kinematic``, ...) go to every
robot. When every robot has printed its banner the fleet prints one table of addresses, then
forwards each robot's later output prefixed with its address. Ctrl-C or SIGTERM stops them all
(SIGTERM to each, SIGKILL to any still running after :data:`STOP_TIMEOUT_S`); the exit status is
0 when every robot stopped cleanly, 1 if one failed to start or died on its own.

With ``--compose`` or ``--kubernetes`` nothing starts: the fleet is printed as a compose file or
as Kubernetes manifests instead (:mod:`rtde_emu.manifests`).

Boots are staggered: at most :data:`BOOTING_PER_CPU` per core at once, so a class of 30 on a
laptop does not make every robot miss its start-up deadline.
"""

from __future__ import annotations

import argparse
import asyncio
import ctypes
import ipaddress
import os
import signal
import sys
from dataclasses import dataclass, field
from typing import Any

from rtde_emu.config import Ports
from rtde_emu.physics.robots import MODELS, robot_model

DEFAULT_FIRST = "127.0.0.11"
BOOT_TIMEOUT_S = 60.0
"""Time one robot has, from its own start, to print its banner."""
STOP_TIMEOUT_S = 10.0
BOOTING_PER_CPU = 2
READY_LINE = "Ctrl-C to stop"
"""The banner's last line (rtde_emu.app.banner): the robot serves on every port."""


@dataclass
class _Robot:
    number: int
    host: str
    robot: str = "ur3e"  # URSim's model name (physics/robots.py MODELS key)
    proc: asyncio.subprocess.Process | None = None
    ready: bool = False
    early_output: list[str] = field(default_factory=list)


def parse_args(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    p = argparse.ArgumentParser(
        prog="rtde-emu fleet",
        description="Start N emulated robots on consecutive addresses (or print them as a compose "
        "file or Kubernetes manifests). Other options are passed to every robot.",
        allow_abbrev=False,  # an abbreviation must not swallow a robot's option
    )
    p.add_argument(
        "--count",
        type=int,
        default=None,
        help="number of robots (default: as many as --robot lists)",
    )
    p.add_argument(
        "--robot",
        default=None,
        metavar="MODEL[:N],...",
        help="the arms, by URSim's model name (case-insensitive; default ur3e): one "
        "model for all (ur5e), or a comma-separated list for robot 1, 2, ... in order, "
        "MODEL:N standing for N robots of MODEL (ur5e:20,ur10e:10); with --count the "
        "list repeats round-robin (--count 6 --robot ur5e,ur10e alternates). Models: "
        + ", ".join(MODELS),
    )
    p.add_argument(
        "--first",
        default=None,
        help=f"address of the first robot; the others follow it (default {DEFAULT_FIRST})",
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument(
        "--compose",
        action="store_true",
        help="print a compose file for the fleet (host networking) instead of starting it",
    )
    out.add_argument(
        "--kubernetes",
        action="store_true",
        help="print Kubernetes manifests (one pod and one Service per robot) instead",
    )
    p.add_argument("--image", default=None, help="container image for --compose/--kubernetes")
    p.add_argument(
        "--service-type",
        choices=("ClusterIP", "LoadBalancer"),
        default=None,
        help="--kubernetes: type of each robot's Service (default ClusterIP)",
    )
    a, robot_args = p.parse_known_args(argv)
    try:
        listed = robot_list(a.robot) if a.robot is not None else None
    except ValueError as exc:
        p.error(f"--robot: {exc}")
    if a.count is None:
        if listed is None:
            p.error("give --count N, or --robot with the robots' models")
        a.count = len(listed)
    if a.count < 1:
        p.error("--count must be at least 1")
    listed = listed or ["ur3e"]
    a.robots = [listed[i % len(listed)] for i in range(a.count)]
    if any(x == "--host" or x.startswith("--host=") for x in robot_args):
        p.error("each robot's --host comes from --first; give --first instead")
    if a.kubernetes and a.first is not None:
        p.error("--first has no meaning on Kubernetes: each pod has an address of its own")
    if not (a.compose or a.kubernetes) and a.image is not None:
        p.error("--image goes with --compose or --kubernetes")
    if not a.kubernetes and a.service_type is not None:
        p.error("--service-type goes with --kubernetes")
    try:
        a.hosts = addresses(a.first or DEFAULT_FIRST, a.count)
    except ValueError as exc:
        p.error(str(exc))
    return a, robot_args


def robot_list(text: str) -> list[str]:
    """``ur5e:2,UR10e`` -> ``["ur5e", "ur5e", "ur10e"]``: each robot's model key, in order."""
    out: list[str] = []
    for item in text.split(","):
        name, colon, n = item.strip().partition(":")
        if not name:
            raise ValueError(f"empty model name in {text!r}")
        if colon and not (n.isdigit() and int(n) >= 1):
            raise ValueError(f"{item.strip()!r}: the count after ':' must be a whole number >= 1")
        out += [robot_model(name).key] * (int(n) if colon else 1)
    return out


def addresses(first: str, count: int) -> list[str]:
    """``count`` consecutive IPv4 addresses from ``first`` (a concrete address, not 0.0.0.0)."""
    try:
        start = ipaddress.IPv4Address(first)
    except ValueError:
        raise ValueError(f"--first: not an IPv4 address: {first!r}") from None
    if start.is_unspecified or start.is_multicast:
        raise ValueError(f"--first: {first} cannot be a robot's own address")
    last = "127.255.255.254" if start.is_loopback else "255.255.255.254"
    if int(start) + count - 1 > int(ipaddress.IPv4Address(last)):
        raise ValueError(f"{count} robots from {first} run past {last}")
    return [str(start + i) for i in range(count)]


def describe(robots: list[str]) -> str:
    """``3 UR3e + Hand-E robots``; ``4 robots with a Hand-E each (2 UR5e, 2 UR10e)`` (the same
    words as the manifests' headers, :func:`rtde_emu.manifests.describe`)."""
    if len(set(robots)) == 1:
        return f"{len(robots)} {MODELS[robots[0]].name} + Hand-E robots"
    counts: dict[str, int] = {}
    for key in robots:
        counts[key] = counts.get(key, 0) + 1
    models = ", ".join(f"{n} {MODELS[key].name}" for key, n in counts.items())
    return f"{len(robots)} robots with a Hand-E each ({models})"


def table(
    hosts: list[str], pids: list[int | None] | None = None, robots: list[str] | None = None
) -> str:
    """The address table printed once every robot serves (``robots``: each one's model key)."""
    p = Ports()
    robots = robots or ["ur3e"] * len(hosts)
    lines = [
        f"rtde-emu fleet: {describe(robots)}, each on its own address",
        f"  ports    dashboard {p.dashboard}, primary {p.primary}, secondary {p.secondary}, "
        f"realtime {p.realtime}, RTDE {p.rtde}, gripper {p.gripper}, camera {p.camera}",
        f"  {'robot':<6} {'model':<9} {'address':<16} {'pid':<8} live view",
    ]
    for i, host in enumerate(hosts):
        pid = "" if pids is None or pids[i] is None else str(pids[i])
        model = MODELS[robots[i]].name
        lines.append(f"  {i + 1:<6} {model:<9} {host:<16} {pid:<8} http://{host}:{p.camera}/")
    lines.append("  Ctrl-C to stop them all")
    return "\n".join(lines)


class Fleet:
    """N ``python -m rtde_emu`` children; see the module docstring."""

    def __init__(
        self, hosts: list[str], robot_args: list[str], robots: list[str] | None = None
    ) -> None:
        models = robots or ["ur3e"] * len(hosts)
        self.robots = [
            _Robot(i + 1, h, m) for i, (h, m) in enumerate(zip(hosts, models, strict=True))
        ]
        self.robot_args = robot_args
        self.failed = False
        self._stop = asyncio.Event()
        self._all_ready = asyncio.Event()

    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, self._stop.set)
        booting = asyncio.Semaphore(BOOTING_PER_CPU * (os.cpu_count() or 1))
        watchers = [asyncio.create_task(self._watch(r, booting)) for r in self.robots]
        stop_wait = asyncio.create_task(self._stop.wait())
        ready_wait = asyncio.create_task(self._all_ready.wait())
        everyone_done = asyncio.gather(*watchers)
        waits: set[asyncio.Future[Any]] = {stop_wait, ready_wait, everyone_done}
        done, _ = await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
        if ready_wait in done and not self._stop.is_set():
            print(
                table(
                    [r.host for r in self.robots],
                    [r.proc.pid if r.proc else None for r in self.robots],
                    [r.robot for r in self.robots],
                ),
                flush=True,
            )
            rest: set[asyncio.Future[Any]] = {stop_wait, everyone_done}
            await asyncio.wait(rest, return_when=asyncio.FIRST_COMPLETED)
        self._stop.set()
        await self._terminate_all()
        await everyone_done
        for t in (stop_wait, ready_wait):
            t.cancel()
        return 1 if self.failed else 0

    async def _watch(self, robot: _Robot, booting: asyncio.Semaphore) -> None:
        async with booting:
            if self._stop.is_set():
                return
            robot.proc = await asyncio.create_subprocess_exec(
                sys.executable,
                "-m",
                "rtde_emu",
                "--host",
                robot.host,
                "--robot",
                robot.robot,
                *self.robot_args,
                stdin=asyncio.subprocess.DEVNULL,
                stdout=asyncio.subprocess.PIPE,
                stderr=asyncio.subprocess.STDOUT,
                start_new_session=True,  # a terminal's Ctrl-C reaches the fleet, which stops them
                preexec_fn=_die_with_parent,
            )
            assert robot.proc.stdout is not None
            try:
                await asyncio.wait_for(self._read_until_ready(robot), BOOT_TIMEOUT_S)
            except TimeoutError:
                robot.early_output.append(f"no banner within {BOOT_TIMEOUT_S:.0f} s")
        if not robot.ready:
            if not self._stop.is_set():
                self._report(robot, "did not start")
                self.failed = True
                self._stop.set()
            if robot.proc.returncode is None:
                robot.proc.terminate()
            await robot.proc.wait()
            return
        if all(r.ready for r in self.robots):
            self._all_ready.set()
        async for raw in robot.proc.stdout:
            print(f"[{robot.host}] {raw.decode(errors='replace').rstrip()}", flush=True)
        code = await robot.proc.wait()
        if not self._stop.is_set():
            print(
                f"rtde-emu fleet: robot {robot.number} ({robot.host}) exited with status {code}; "
                "the others keep running",
                file=sys.stderr,
                flush=True,
            )
            if code != 0:
                self.failed = True
        elif code not in (0, -signal.SIGTERM, -signal.SIGINT):
            print(
                f"rtde-emu fleet: robot {robot.number} ({robot.host}) stopped with status {code}",
                file=sys.stderr,
                flush=True,
            )
            self.failed = True

    async def _read_until_ready(self, robot: _Robot) -> None:
        assert robot.proc is not None and robot.proc.stdout is not None
        async for raw in robot.proc.stdout:
            line = raw.decode(errors="replace").rstrip()
            robot.early_output.append(line)
            if READY_LINE in line:
                robot.ready = True
                return

    def _report(self, robot: _Robot, what: str) -> None:
        print(f"rtde-emu fleet: robot {robot.number} ({robot.host}) {what}:", file=sys.stderr)
        for line in robot.early_output[-20:]:
            print(f"  {line}", file=sys.stderr)
        sys.stderr.flush()

    async def _terminate_all(self) -> None:
        running = [r.proc for r in self.robots if r.proc is not None and r.proc.returncode is None]
        for proc in running:
            proc.send_signal(signal.SIGTERM)
        if not running:
            return
        _, late = await asyncio.wait(
            [asyncio.create_task(p.wait()) for p in running], timeout=STOP_TIMEOUT_S
        )
        if late:
            for proc in running:
                if proc.returncode is None:
                    proc.kill()
            await asyncio.gather(*(p.wait() for p in running))


def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the fleet dies, even by SIGKILL (Linux only)."""
    if _LIBC is not None:
        _LIBC.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _load_libc() -> ctypes.CDLL | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


_LIBC = _load_libc()


def main(argv: list[str]) -> int:
    a, robot_args = parse_args(argv)
    if a.compose or a.kubernetes:
        from rtde_emu import manifests

        if a.kubernetes:
            text = manifests.kubernetes(
                a.count,
                robot_args,
                image=a.image,
                service_type=a.service_type or "ClusterIP",
                robots=a.robots,
                robot_option=a.robot,
            )
        else:
            text = manifests.compose(
                a.hosts, robot_args, image=a.image, robots=a.robots, robot_option=a.robot
            )
        sys.stdout.write(text)
        return 0
    return asyncio.run(Fleet(a.hosts, robot_args, a.robots).run())
