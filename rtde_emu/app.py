"""Composition root: builds the plant, the controller, the tick loop and the servers.

Start order: plant -> controller -> listeners (so a taken port fails before anything runs) ->
tick thread -> banner. Stop order (Ctrl-C, SIGTERM, dashboard ``shutdown``): listeners closed,
connections closed, tick thread stopped. The whole stop takes well under a second.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from rtde_emu import __version__, versions
from rtde_emu.config import Config
from rtde_emu.controller.cell import Cell
from rtde_emu.controller.controller import HOME_Q, Controller
from rtde_emu.controller.runner import Runner
from rtde_emu.controller.start_state import describe, read_installation, resolve_start
from rtde_emu.physics.cell import CellWorld
from rtde_emu.physics.plant import Plant
from rtde_emu.physics.robots import robot_model
from rtde_emu.physics.scene import CellArm, cell_spec
from rtde_emu.script import compile_script
from rtde_emu.server import logsummary
from rtde_emu.server.base import CellMember, Hub, PortInUse, listen
from rtde_emu.server.dashboard import DashboardServerConnection
from rtde_emu.server.gripper import GripperConnection
from rtde_emu.server.http_process import HttpProcess, bind_listener
from rtde_emu.server.limits import ConnectionGate, FdPlan, raise_fd_limit
from rtde_emu.server.primary import (
    PrimaryConnection,
    PrimaryReadOnlyConnection,
    RealtimeReadOnlyConnection,
    SecondaryConnection,
    SecondaryReadOnlyConnection,
)
from rtde_emu.server.realtime import RealtimeConnection
from rtde_emu.server.recorder import RecordingError
from rtde_emu.server.rtde import RtdeServerConnection
from rtde_emu.server.script_port import SCRIPT_RECEIVE_BUFFER, BriefScriptConnection
from rtde_emu.server.tools import ToolOptions, Tools
from rtde_emu.server.worker import DaemonWorker, release

if TYPE_CHECKING:
    from rtde_emu.server.robot_api import RobotApi

log = logging.getLogger(__name__)


def build_plant(config: Config) -> Plant:
    arm = robot_model(config.robot)
    if config.physics == "kinematic":
        from rtde_emu.physics.kinematic_plant import KinematicPlant

        return KinematicPlant(model=arm)
    from rtde_emu.physics.mujoco_plant import MujocoPlant

    return MujocoPlant(config.scene, arm=arm)


def software_version(config: Config) -> tuple[int, int, int, int]:
    """``--polyscope-version``, else the arm's default; VersionError if the arm cannot run it."""
    model = robot_model(config.robot)
    version = config.polyscope_version or versions.default_version(model.series)
    versions.check_fits(version, model.series, model.name)
    return version


def build_controller(config: Config, plant: Plant) -> Controller:
    # Build the URScript parser now: its first use costs ~0.1 s, more than URBasic allows
    # between sending a short program and seeing it start (len(program)/50 polls of 50 ms).
    compile_script("sync()")
    model = robot_model(config.robot)
    # the start state: --start-q / --start-pose / --installation over the scene's TCP and
    # payload (raises StartStateError, a ValueError, with what is wrong)
    start = resolve_start(
        model,
        HOME_Q,
        start_q=config.start_q,
        start_pose=config.start_pose,
        installation=read_installation(config.installation) if config.installation else None,
        scene_tcp=getattr(plant, "scene_tcp", None),
        scene_payload=getattr(plant, "scene_payload", None),
    )
    controller = Controller(
        plant,
        model=model,
        cold_boot=config.cold_boot,
        gripper_activated=config.gripper_activated,
        remote_control=not config.local_control,
        programs_dir=config.programs_dir,
        start=start,
    )
    # the software version, and with it the generation (versions.py); refused if the
    # arm cannot run it (a CB3 arm on 5.x, an e-series arm on 3.x)
    controller.software_version = software_version(config)
    controller.script_host = config.host  # where the program's "127.0.0.1" sockets go
    controller.modbus_port = config.modbus_port
    controller.external_control = config.external_control  # a .urp's External Control node
    if config.remote_control_disabled:  # the setting off: local control means nothing
        controller.remote_control_enabled = False
        controller.remote_control = True
    return controller


@dataclass
class Emulator:
    """A running robot: its controller, tick loop and listeners (inside one asyncio loop)."""

    config: Config
    controller: Controller
    hub: Hub
    runner: Runner
    servers: list[asyncio.AbstractServer] = field(default_factory=list)
    http: HttpProcess | None = None
    gates: list[ConnectionGate] = field(default_factory=list)
    fd_plan: FdPlan | None = None

    robot_api: RobotApi | None = None

    def ports(self) -> dict[str, int]:
        p = self.config.ports
        dashboard = versions.serves_dashboard(self.controller.software_version)
        return {
            "RTDE": p.rtde,
            "realtime": p.realtime,
            **({"dashboard": p.dashboard} if dashboard else {"Robot API": p.robot_api}),
            "gripper": p.gripper,
            "primary": p.primary,
            "secondary": p.secondary,
            "primary read-only": p.primary_read_only,
            "secondary read-only": p.secondary_read_only,
            "realtime read-only": p.realtime_read_only,
            "camera/HTTP": p.camera,
        }

    async def close(self) -> None:
        for s in self.servers:
            s.close()
        self.hub.close_all()
        self.runner.stop()
        if isinstance(self.controller.planner, DaemonWorker):
            self.controller.planner.shutdown(wait=False, cancel_futures=True)
        if self.http is not None:
            await self.http.close()
        if self.robot_api is not None:
            await self.robot_api.close()
        # one bound for all listeners together (each waits for its connections to close)
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(asyncio.gather(*(s.wait_closed() for s in self.servers)), 0.3)


async def start(
    config: Config,
    controller: Controller | None = None,
    *,
    camera: bool = True,
    cell: str | None = None,
    tick: bool = True,
) -> Emulator:
    """Bind every port, then start ticking. Raises :class:`PortInUse` if a port is taken.

    For an arm of a cell (:func:`serve_cell`) ``cell`` is the cell's spec for the camera
    (physics/scene.py ``cell_spec``) and ``tick`` is False: the cell's one runner ticks it."""
    p = config.ports
    fd_plan = raise_fd_limit()
    # port 4242 (wrist camera, world endpoint and live view) is an HTTP process of its own (its
    # work would compete with the tick for the GIL); frames render in that process's render
    # worker (the one rtde-emu started at its entry, if it draws this robot: camera.take_early).
    # Both start once the robot is built, right before its ports open: their start-up
    # (about 1.3 s of CPU together) then runs while the ports open and is over soon after,
    # without slowing the build itself, which on two cores it did (by ~0.1 s) when it ran
    # beside it. Port 4242 is bound first, so that a taken port fails before anything runs.
    scene = config.scene if config.physics == "mujoco" and camera else None
    off = "no MuJoCo scene" if camera else "switched off (--no-camera)"
    local = "127.0.0.1" if config.host in ("", "0.0.0.0", "::") else config.host
    http = HttpProcess(
        None,
        bind_listener(config.host, p.camera),
        scene=scene,
        robot=config.robot,
        cell=cell,
        off_reason=off,
        dashboard=(local, p.dashboard),
        limit=fd_plan.limits["camera/HTTP"],
        warn=lambda text: print(f"rtde-emu: warning: {text}", file=sys.stderr, flush=True),
    )
    try:
        if controller is None:
            controller = build_controller(config, build_plant(config))
        http.spawn_early()
        emu = await _open_ports(config, controller, http, fd_plan, tick=tick)
    except BaseException:
        http.discard()
        raise
    return emu


async def _open_ports(
    config: Config, controller: Controller, http: HttpProcess, fd_plan: FdPlan, *, tick: bool
) -> Emulator:
    loop = asyncio.get_running_loop()
    hub = Hub(controller, loop)
    # movel/movep/movec are planned on a thread of their own, not in the tick
    # (controller/planning.py); a daemon thread: a plan in progress never delays the exit
    controller.planner = DaemonWorker("rtde-emu-planner")
    runner = Runner(
        controller,
        period_s=config.period_s,
        on_tick=hub.on_tick,
        realtime_priority=config.realtime_priority,
    )
    emu = Emulator(config=config, controller=controller, hub=hub, runner=runner)
    p = config.ports
    factories: list[tuple[int, Callable[[], asyncio.Protocol]]] = [
        (p.rtde, lambda: RtdeServerConnection(hub)),
        (p.realtime, lambda: RealtimeConnection(hub)),
        # PolyScope X has no dashboard server: its Robot API (HTTP, port 80) replaces it
        *(
            [(p.dashboard, lambda: DashboardServerConnection(hub))]
            if versions.serves_dashboard(controller.software_version)
            else []
        ),
        (p.gripper, lambda: GripperConnection(hub)),
        (p.primary, lambda: PrimaryConnection(hub, urx_compat=config.urx_compat)),
        (p.secondary, lambda: SecondaryConnection(hub, urx_compat=config.urx_compat)),
        (p.primary_read_only, lambda: PrimaryReadOnlyConnection(hub, urx_compat=config.urx_compat)),
        (
            p.secondary_read_only,
            lambda: SecondaryReadOnlyConnection(hub, urx_compat=config.urx_compat),
        ),
        (p.realtime_read_only, lambda: RealtimeReadOnlyConnection(hub)),
    ]
    # every port admits a bounded number of connections, within the descriptors the process
    # may open (server/limits.py); port 4242's gate is in the HTTP process
    emu.fd_plan = fd_plan
    names = {port: name for name, port in emu.ports().items()}
    names.setdefault(p.dashboard, "dashboard")
    brief = {p.primary, p.secondary, p.realtime}  # script ports: a brief script-only overflow
    emu.gates = [
        ConnectionGate(names[port], fd_plan.limits[names[port]], f,
                       (lambda: BriefScriptConnection(hub)) if port in brief else None)
        for port, f in factories
    ]  # fmt: skip
    try:
        for (port, _), gate in zip(factories, emu.gates, strict=True):
            server = await listen(config.host, port, gate)
            if port in brief:  # script ports: a window for what clients send at once, from
                for sock in server.sockets:  # the first segment on (server/script_port.py)
                    with contextlib.suppress(OSError):
                        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, SCRIPT_RECEIVE_BUFFER)
            emu.servers.append(server)
        if not versions.serves_dashboard(controller.software_version):
            emu.robot_api = await start_robot_api(hub, config)
    except BaseException:
        for s in emu.servers:
            s.close()
        raise
    emu.http = http
    # Everything built so far lives as long as the process (scene, parser tables, codecs):
    # keep it out of the garbage collector's full passes, which would otherwise walk it all
    # and stall the tick thread for milliseconds.
    gc.freeze()
    if tick:
        runner.start()
    http.start(hub)
    return emu


async def start_robot_api(hub: Hub, config: Config) -> RobotApi | None:
    """PolyScope X's Robot API on ``--robot-api-port`` (80). A process that may not bind a
    port below 1024 gets the Robot API nowhere and is told how to fix it; other ports go on."""
    port = config.ports.robot_api
    family = socket.AF_INET6 if ":" in config.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((config.host, port))
    except PermissionError:
        sock.close()
        print(
            f"rtde-emu: warning: no Robot API: this process may not bind port {port} on "
            f"{config.host} (ports below 1024 need privileges). PolyScope X clients (UR's client "
            "library) dial port 80. Fix: run as root, or give the interpreter the right once "
            "(sudo setcap cap_net_bind_service=+ep $(readlink -f $(which python3))), or allow "
            "unprivileged low ports (sudo sysctl net.ipv4.ip_unprivileged_port_start=80), or "
            "serve it elsewhere with --robot-api-port 8080",
            file=sys.stderr,
            flush=True,
        )
        return None
    except OSError as exc:
        sock.close()
        raise PortInUse(config.host, port) from exc
    sock.listen(128)
    from rtde_emu.server.robot_api import RobotApi  # aiohttp: imported on PolyScope X only

    api = RobotApi(hub, config.programs_dir)
    await api.start(sock)
    return api


def _url_host(host: str) -> str:
    """The address a browser on this machine opens: 0.0.0.0 serves 127.0.0.1 too."""
    if host in ("0.0.0.0", ""):
        return "127.0.0.1"
    return f"[{host}]" if ":" in host else host


def banner(emu: Emulator) -> str:
    s = emu.controller.snapshot()
    ports = "  ".join(f"{name} {port}" for name, port in emu.ports().items())
    control = "remote control" if emu.controller.remote_control else "local control"
    scene = emu.config.scene.name if emu.config.physics == "mujoco" else "kinematic plant"
    start = describe(emu.controller.start, HOME_Q)
    start_line = f"  start    {start}\n" if start else ""
    return (
        f"rtde_emu {__version__}\n"
        f"  address  {emu.config.host}\n"
        f"  ports    {ports}\n"
        f"  robot    {emu.controller.model.name} "
        f"({emu.controller.model.reach_m * 1000:.0f} mm reach, "
        f"{emu.controller.model.payload_kg:g} kg payload) + Robotiq Hand-E ({scene})\n"
        f"  state    {s.robot_mode.name}, safety {s.safety_mode.name}, {control}\n"
        f"{start_line}"
        f"  live     http://{_url_host(emu.config.host)}:{emu.config.ports.camera}/\n"
        f"  Ctrl-C to stop"
    )


def start_viewer(emu: Emulator) -> None:
    """MuJoCo's own viewer on the live simulation, synced between two ticks at about 30 Hz."""

    def warn(text: str) -> None:
        print(f"rtde-emu: warning: --viewer: {text}", file=sys.stderr, flush=True)

    plant = emu.controller.plant
    if not (hasattr(plant, "model") and hasattr(plant, "data")):
        return warn("the kinematic plant has no MuJoCo world to show")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return warn("no display (DISPLAY is not set); running without the viewer")
    try:
        import mujoco.viewer

        handle = mujoco.viewer.launch_passive(plant.model, plant.data)
    except Exception as exc:  # noqa: BLE001 - the emulator runs on without its viewer
        return warn(f"cannot open the viewer: {exc}")

    def sync() -> None:
        handle.sync()  # may write the user's perturbations into the simulation
        if hasattr(plant, "wake"):
            plant.wake()  # a plant at rest must step again to feel them

    def refresh() -> None:  # the sync itself runs in the tick thread, between two ticks
        while handle.is_running() and emu.runner.alive:
            try:
                emu.controller.submit(sync).result(timeout=1.0)
            except Exception:  # noqa: BLE001 - viewer closed meanwhile
                return
            time.sleep(1 / 30)

    threading.Thread(target=refresh, name="rtde-emu-viewer", daemon=True).start()


async def serve(
    config: Config,
    *,
    viewer: bool = False,
    camera: bool = True,
    tools: ToolOptions | None = None,
    log_filters: list[logsummary.RepeatFilter] | None = None,
) -> int:
    log_filters = log_filters or []
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, stop.set)
        except (NotImplementedError, RuntimeError):
            pass
    try:
        emu = await start(config, camera=camera)
    except PortInUse as exc:
        print(f"rtde-emu: {exc}", file=sys.stderr)
        return 2
    if stop.is_set():  # a signal arrived while starting
        await emu.close()
        return 0
    emu.hub.shutdown_requested = stop.set
    print(banner(emu), flush=True)
    if emu.fd_plan is not None and (note := emu.fd_plan.warning()):
        print(f"rtde-emu: warning: {note}", file=sys.stderr, flush=True)
    extras = Tools(emu.hub, tools or ToolOptions())  # terminal events, recordings
    try:
        extras.start()
    except RecordingError as exc:
        print(f"rtde-emu: cannot record: {exc}", file=sys.stderr)
        await extras.close()
        await emu.close()
        return 2
    if viewer:
        start_viewer(emu)

    async def watch_runner() -> None:
        n = 0
        while not stop.is_set():
            if not emu.runner.alive:
                print(f"rtde-emu: control loop stopped: {emu.runner.error!r}", file=sys.stderr)
                stop.set()
            await asyncio.sleep(0.2)
            retired = emu.controller.take_retired()
            if retired:  # programs the tick let go of: freed off the tick (server/worker.py)
                emu.hub.script_worker.submit(release, retired)
            n += 1
            if n % 5 == 0:
                for f in log_filters:
                    f.flush()  # the summary of repeated log messages, when a window closed

    watcher = asyncio.ensure_future(watch_runner())
    await stop.wait()
    watcher.cancel()
    await extras.close()
    await emu.close()
    return 1 if emu.runner.error is not None else 0


def run(
    config: Config, *, viewer: bool = False, camera: bool = True, tools: ToolOptions | None = None
) -> int:
    """Run the emulator until Ctrl-C or SIGTERM; returns the process exit code."""
    # The tick thread shares the GIL with the servers, the script compiler and the recorder: a
    # thread that wants the GIL waits up to one switch interval for it. 0.2 ms (instead of
    # Python's 5 ms) bounds what a busy thread can delay a tick by; it costs only while two
    # threads compete.
    sys.setswitchinterval(0.0002)
    # repeated log messages are counted and summarised, never written without bound
    filters = logsummary.install()
    try:
        return asyncio.run(
            serve(config, viewer=viewer, camera=camera, tools=tools, log_filters=filters)
        )
    except KeyboardInterrupt:
        return 0
    except Exception as exc:  # noqa: BLE001 - a clear one-line error instead of a traceback
        log.debug("startup failed", exc_info=True)
        print(f"rtde-emu: {exc}", file=sys.stderr)
        return 1
    finally:
        logsummary.uninstall(filters)


# ---------------------------------------------------------------------------- cells
async def serve_cell(
    scene: Path,
    arms: list[CellArm],
    configs: list[Config],
    *,
    camera: bool = True,
    log_filters: list[logsummary.RepeatFilter] | None = None,
) -> int:
    """Several arms in one world, each a full controller with all its ports on its own address
    (controller/cell.py, physics/cell.py); one runner ticks them all. Runs until a signal."""
    log_filters = log_filters or []
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    world = CellWorld(scene, arms, tick_s=configs[0].period_s)
    cell = Cell(world.step)
    emus: list[Emulator] = []
    try:
        for arm, cfg, plant in zip(arms, configs, world.plants, strict=True):
            controller = build_controller(cfg, plant)
            spec = cell_spec(scene, arms, arm.name)
            emu = await start(cfg, controller, camera=camera, cell=spec, tick=False)
            emus.append(emu)
            cell.add(controller, emu.hub.on_tick)
    except PortInUse as exc:
        print(f"rtde-emu: {exc}", file=sys.stderr)
        for e in emus:
            await e.close()
        return 2
    members = [
        CellMember(a.name, c.host, a.pos, a.yaw, e.controller)
        for a, c, e in zip(arms, configs, emus, strict=True)
    ]
    for e in emus:
        e.hub.cell = members  # /world lists every arm of the cell
    runner = Runner(
        cell=cell, period_s=configs[0].period_s, realtime_priority=configs[0].realtime_priority
    )
    for e in emus:
        e.runner = runner
        e.hub.shutdown_requested = stop.set
    runner.start()
    names = ", ".join(
        f"{a.name} = {a.arm.name} on {c.host}" for a, c in zip(arms, configs, strict=True)
    )
    print(f"rtde_emu cell: {len(arms)} arms in one world ({scene.name}): {names}", flush=True)
    for e in emus:
        print(banner(e), flush=True)
    while not stop.is_set():
        if not runner.alive:
            print(f"rtde-emu: control loop stopped: {runner.error!r}", file=sys.stderr)
            break
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), 0.2)
        for e in emus:
            retired = e.controller.take_retired()
            if retired:
                e.hub.script_worker.submit(release, retired)
        for f in log_filters:
            f.flush()
    for e in emus:
        await e.close()
    return 1 if runner.error is not None else 0


def run_cell(
    scene: Path, arms: list[CellArm], configs: list[Config], *, camera: bool = True
) -> int:
    """Run a cell until Ctrl-C or SIGTERM (see :func:`serve_cell`); the process exit code."""
    sys.setswitchinterval(0.0002)
    filters = logsummary.install()
    try:
        return asyncio.run(serve_cell(scene, arms, configs, camera=camera, log_filters=filters))
    except KeyboardInterrupt:
        return 0
    except Exception as exc:  # noqa: BLE001 - a clear one-line error instead of a traceback
        log.debug("cell startup failed", exc_info=True)
        print(f"rtde-emu: {exc}", file=sys.stderr)
        return 1
    finally:
        logsummary.uninstall(filters)
