"""Port 4242 in its own process: the HTTP service runs beside the emulator, not in it.

Theory of operation
-------------------
The wrist camera is read back to back by ISCoin users (30 frames/s of 640x480 JPEG) while the
same robot streams RTDE at 500 Hz. Serving frames costs Python work for every request (HTTP
parsing and replies, moving tens of kilobytes), and in the emulator's process that work
competes for the GIL with the tick thread: measured, it doubled the streams' p99 jitter. So
the HTTP service (:class:`~rtde_emu.server.http.HttpService`, aiohttp) runs in a child
process of its own, at the lowest CPU priority, and draws its frames in the render worker:

    emulator ──socketpair── HTTP process ──pipes── render worker (GL)
      │ binds 4242, passes the listening socket
      ├ answers the HTTP process's questions about the robot (the bridge)
      └ starts the render worker beside the HTTP process and hands it the worker's pipes

*The bridge* (:class:`HttpProcess` in the emulator, :class:`BridgeSource` in the child) is a
socketpair carrying length-prefixed JSON messages (server/framing.py), a request id in each. The
child asks for what a page or a frame needs, and only when it needs it: ``qpos`` (the last
tick's simulation state, which every snapshot already holds: no tick-thread round trip),
``world`` (``/world``), ``live`` (a live view sample, 25/s while a page is open) and
``clients``. Each answer costs the emulator's event loop tens of microseconds; a frame's
rendering, encoding and sending cost it nothing.

*Life cycle.* The emulator binds 4242 itself (a taken port fails its start like any other),
starts the child with the listening socket and its end of the socketpair, and stops it on
close. A child that dies is started again (its listening socket never closed), at most
``MAX_RESTARTS`` times, each logged. The child exits when the bridge closes, so it never
outlives the emulator.

*The render worker* (server/camera.py) needs about 0.8 s of CPU to start (MuJoCo, a GL
context, llvmpipe's shaders), more than a client waits for its first frame. So the emulator
hands the child a worker already starting: the one ``rtde-emu`` started at its entry, before
its imports (``camera.take_early``), else one it starts together with the child (app.py: once
the robot is built, right before its ports open), rather than the child at its first request
or at its own start (0.15-0.2 s later). The child talks to it over the pipes it was handed
(``--worker``). It is the emulator's child, so the emulator
waits for it, and stops it when the HTTP process ends (with a restarted process comes a new
worker). Where it cannot start (no GL, say) the child finds out and says why, as before.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtde_emu.server import framing
from rtde_emu.server.camera import gl_backends, launch_from_args, spawn_worker, take_early
from rtde_emu.server.limits import PORT_LIMITS, ConnectionGate
from rtde_emu.server.robot_source import CAMERA_PORT, HubSource, RobotSource

if TYPE_CHECKING:
    from rtde_emu.server.base import Hub  # the robot: 0.3 s of imports the child does not need
    from rtde_emu.server.camera import RenderWorker

log = logging.getLogger(__name__)

MAX_RESTARTS = 5
BRIDGE_TIMEOUT_S = 10.0
MAX_MESSAGE_BYTES = 4 * 1024 * 1024
BRIDGE_LIMITS = {"max_header": MAX_MESSAGE_BYTES, "max_payload": MAX_MESSAGE_BYTES}


def bind_listener(host: str, port: int = CAMERA_PORT) -> socket.socket:
    """The listening socket of port 4242, bound in the emulator (PortInUse if taken)."""
    from rtde_emu.server.base import PortInUse

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise PortInUse(host, port) from exc
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


# ---------------------------------------------------------------------------- emulator side
class HttpProcess:
    """The emulator's side: starts the HTTP process and answers it (see the module docstring)."""

    def __init__(
        self,
        hub: Hub | None,
        listener: socket.socket,
        *,
        scene: Path | None,
        robot: str = "ur3e",
        cell: str | None = None,
        off_reason: str,
        dashboard: tuple[str, int],
        warn: Callable[[str], None],
        limit: int | None = None,
    ) -> None:
        self.hub = hub
        self.listener = listener
        self.scene = scene
        self.robot = robot
        self.cell = cell
        self.off_reason = off_reason
        self.dashboard = dashboard
        self.warn = warn
        self.limit = PORT_LIMITS["camera/HTTP"] if limit is None else limit
        self.source = None if hub is None else HubSource(hub)
        self.restarts = 0
        self._proc: subprocess.Popen[bytes] | None = None
        self._worker: subprocess.Popen[bytes] | None = None  # its render worker, started here
        self._early: socket.socket | None = None  # our end of a bridge spawned before start()
        self._task: asyncio.Task[None] | None = None
        self._closing = False

    @property
    def port(self) -> int:
        return int(self.listener.getsockname()[1])

    def spawn_early(self) -> None:
        """Start the HTTP process and its render worker now, before the robot's ports open:
        they come up while the emulator opens them, and the process's questions wait on the
        bridge until :meth:`start`. :meth:`discard` undoes it."""
        ours, theirs = socket.socketpair()
        try:
            self._proc = self._spawn(theirs)
        except BaseException:
            ours.close()
            raise
        finally:
            theirs.close()
        self._early = ours

    def discard(self) -> None:
        """Stop a process that :meth:`spawn_early` started, when start-up failed after it."""
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        self._stop_worker()
        if self._early is not None:
            self._early.close()
            self._early = None
        self.listener.close()

    def start(self, hub: Hub | None = None) -> None:
        if hub is not None:
            self.hub, self.source = hub, HubSource(hub)
        self._task = asyncio.ensure_future(self._run())

    async def _run(self) -> None:
        while not self._closing:
            if self._early is not None:
                ours, self._early = self._early, None
            else:
                ours, theirs = socket.socketpair()
                try:
                    self._proc = self._spawn(theirs)
                finally:
                    theirs.close()
            try:
                await self._serve(ours)
            finally:
                ours.close()
                await self._reap()
            if self._closing:
                return
            self.restarts += 1
            if self.restarts > MAX_RESTARTS:
                self.warn(f"HTTP {self.port} is down: its process failed {self.restarts} times")
                return
            log.warning("HTTP %s process ended; starting it again", self.port)
            await asyncio.sleep(0.5)

    def _spawn(self, bridge: socket.socket) -> subprocess.Popen[bytes]:
        args = [
            sys.executable, "-c", "from rtde_emu.server.http_process import main; main()",
            "--listen-fd", str(self.listener.fileno()),
            "--bridge-fd", str(bridge.fileno()),
            "--dashboard", f"{self.dashboard[0]}:{self.dashboard[1]}",
            "--off-reason", self.off_reason,
            "--limit", str(self.limit),
        ]  # fmt: skip
        fds = [self.listener.fileno(), bridge.fileno()]
        worker = None
        if self.scene is not None:
            args += ["--scene", str(self.scene), "--robot", self.robot]
            if self.cell is not None:
                args += ["--cell", self.cell]
            # The render worker starts here, beside the HTTP process rather than by it (which
            # would be 0.15-0.2 s later): its start-up, about 0.8 s of CPU, then runs while
            # this process opens the robot's ports, and the process gets the ends of its pipes.
            backends = gl_backends()
            started: subprocess.Popen[bytes] | str = ""
            if backends:  # the one the program's entry started, else a new one
                early = take_early(self.scene, self.robot, self.cell, backends[0])
                started = early or spawn_worker(self.scene, self.robot, self.cell, backends[0])
            if not isinstance(started, str):
                worker = started
                ends = (worker.stdin.fileno(), worker.stdout.fileno())  # type: ignore[union-attr]
                args += ["--worker", f"{backends[0]}:{worker.pid}:{ends[0]}:{ends[1]}"]
                fds += ends
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])  # this rtde_emu, installed or not
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
        try:
            proc = subprocess.Popen(args, pass_fds=fds, stdin=subprocess.DEVNULL, env=env)
        except BaseException:
            if worker is not None:
                worker.kill()
                worker.wait()
            raise
        finally:
            if worker is not None:  # the HTTP process's now; ours would keep them open
                worker.stdin.close()  # type: ignore[union-attr]
                worker.stdout.close()  # type: ignore[union-attr]
        self._worker = worker
        return proc

    def _stop_worker(self) -> None:
        """The render worker of an HTTP process that ended: of no use without it."""
        worker, self._worker = self._worker, None
        if worker is not None:
            worker.kill()
            worker.wait()

    async def _serve(self, sock: socket.socket) -> None:
        reader, writer = await asyncio.open_connection(sock=sock)
        try:
            while True:
                try:
                    header, _ = await framing.read(reader, **BRIDGE_LIMITS)
                except (asyncio.IncompleteReadError, ConnectionError, ValueError):
                    return
                writer.write(await self._answer(header))
        finally:
            writer.close()

    async def _answer(self, header: dict[str, Any]) -> bytes:
        rid, op = header.get("id"), header.get("op")
        assert self.source is not None, "answered from start(), which has the hub"
        try:
            if op == "qpos":
                qpos = await self.source.qpos()
                return framing.encode({"id": rid, "none": qpos is None}, qpos or b"")
            if op == "world":
                return framing.encode({"id": rid, "value": await self.source.world()})
            if op == "live":
                return framing.encode({"id": rid, "value": await self.source.live()})
            if op == "clients":
                return framing.encode({"id": rid, "value": await self.source.clients()})
            if op == "warn":
                self.warn(str(header.get("text", "")))
                return framing.encode({"id": rid, "value": None})
            return framing.encode({"id": rid, "error": f"unknown request {op!r}"})
        except Exception as exc:  # noqa: BLE001 - answered to the child, never raised here
            return framing.encode({"id": rid, "error": repr(exc)})

    async def _reap(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        for _ in range(20):
            if proc.poll() is not None:
                break
            await asyncio.sleep(0.05)
        else:
            proc.kill()
            proc.wait()
        self._stop_worker()

    async def close(self) -> None:
        self._closing = True
        proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.terminate()  # the child dies at once (it ignores only SIGINT)
            for _ in range(40):
                if proc.poll() is not None:
                    break
                await asyncio.sleep(0.025)
            else:
                proc.kill()
        self._stop_worker()
        if self._task is not None:
            # not waiting for the bridge's end of stream: the render worker, the child's own
            # child, may hold the bridge open for a moment after the child is gone
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._task
        self.listener.close()


# ---------------------------------------------------------------------------- the child
class BridgeSource(RobotSource):
    """The HTTP process's view of the robot: questions over the bridge to the emulator."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._reader, self._writer = reader, writer
        self._next = 0
        self._waiting: dict[int, asyncio.Future[tuple[dict[str, Any], bytes]]] = {}
        self.closed = asyncio.Event()
        self._task = asyncio.ensure_future(self._receive())

    async def _receive(self) -> None:
        try:
            while True:
                header, payload = await framing.read(self._reader, **BRIDGE_LIMITS)
                fut = self._waiting.pop(int(header.get("id", -1)), None)
                if fut is not None and not fut.done():
                    fut.set_result((header, payload))
        except (asyncio.IncompleteReadError, ConnectionError, ValueError):
            pass
        finally:
            self.closed.set()
            for fut in self._waiting.values():
                if not fut.done():
                    fut.set_exception(RuntimeError("the emulator is gone"))

    async def _ask(self, op: str, **fields: Any) -> tuple[dict[str, Any], bytes]:
        if self.closed.is_set():
            raise RuntimeError("the emulator is gone")
        self._next += 1
        rid = self._next
        fut: asyncio.Future[tuple[dict[str, Any], bytes]] = (
            asyncio.get_running_loop().create_future()
        )
        self._waiting[rid] = fut
        self._writer.write(framing.encode({"id": rid, "op": op, **fields}))
        header, payload = await asyncio.wait_for(fut, BRIDGE_TIMEOUT_S)
        if "error" in header:
            raise RuntimeError(str(header["error"]))
        return header, payload

    async def qpos(self) -> bytes | None:
        header, payload = await self._ask("qpos")
        return None if header.get("none") else payload

    async def world(self) -> dict[str, Any]:
        return dict((await self._ask("world"))[0]["value"])

    async def live(self) -> dict[str, Any]:
        return dict((await self._ask("live"))[0]["value"])

    async def clients(self) -> list[dict[str, str]]:
        return list((await self._ask("clients"))[0]["value"])

    async def warn(self, text: str) -> None:
        await self._ask("warn", text=text)


async def _child(args: Any, worker: RenderWorker) -> None:
    from rtde_emu.server.http import HttpService  # aiohttp: in this process only

    loop = asyncio.get_running_loop()
    bridge = socket.socket(fileno=args.bridge_fd)
    listener = socket.socket(fileno=args.listen_fd)
    reader, writer = await asyncio.open_connection(sock=bridge)
    source = BridgeSource(reader, writer)
    host, _, port = args.dashboard.rpartition(":")
    service = HttpService(source, worker, dashboard=(host, int(port)))

    def warn(text: str) -> None:
        asyncio.ensure_future(source.warn(text))

    # at most ``--limit`` connections at a time; beyond, a 503 and a close (server/limits.py)
    gate = ConnectionGate("camera/HTTP", args.limit, service.protocol_factory)
    server = await loop.create_server(gate, sock=listener)
    service.start_camera(warn)  # waits in the background for the worker main() has
    # The lowest priority from here on: the control loop and the streams come first. Not
    # during the start-up (imports, a second of CPU): at nice 19 beside two busy cores that
    # took a restarted process more than 20 s, with its clients' requests waiting. The render
    # worker lowers its own priority once it is up.
    with contextlib.suppress(OSError):
        os.nice(19)
    await source.closed.wait()  # the emulator closed the bridge: stop
    server.close()
    await service.close()


def main() -> None:
    """Entry point of the HTTP process (started by :class:`HttpProcess`)."""
    import argparse

    ap = argparse.ArgumentParser(prog="rtde-emu-http")
    ap.add_argument("--listen-fd", type=int, required=True)
    ap.add_argument("--bridge-fd", type=int, required=True)
    ap.add_argument("--dashboard", required=True)
    ap.add_argument("--off-reason", default="no MuJoCo scene")
    ap.add_argument("--scene", default=None)
    ap.add_argument("--robot", default="ur3e")
    ap.add_argument("--cell", default=None)
    ap.add_argument("--limit", type=int, default=PORT_LIMITS["camera/HTTP"])
    ap.add_argument("--worker", default=None, help="the render worker the emulator started")
    args = ap.parse_args()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the emulator, which stops us
    # the render worker first (the emulator's, handed over; else started here): it starts up
    # while this process imports aiohttp
    worker = launch_from_args(sys.argv[1:])
    logging.basicConfig(
        level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    from rtde_emu.server import logsummary

    logsummary.install()  # refusals and errors here are summarised like the emulator's own
    with contextlib.suppress(KeyboardInterrupt):
        asyncio.run(_child(args, worker))
