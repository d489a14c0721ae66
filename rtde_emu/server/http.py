"""HTTP on port 4242: the Robotiq wrist camera, the world endpoint and the live view.

Theory of operation
-------------------
A Robotiq wrist camera on a UR robot serves its images over HTTP on port 4242 of the robot's
address; ISCoin reads it there (clients.md, "Wrist camera"). This adapter serves:

==============================================  ============================================
``GET /current.jpg?type=color|edges|magnitude``  wrist camera JPEG (640x480 by default;
                                                ``camera=overview``, ``width``, ``height``)
``GET /view.jpg``                               the same, from the overview camera
``GET /getcamerasettings``                      ``{"cameraSettings": {...}}``
``GET /setdefaultcamerasettings``               back to the defaults
``POST /setcamerasettings?...``                 body ``{"cameraSettings": {...}}`` (text/plain)
``GET /captureimage``                           accepted (the emulated camera is always live)
``GET /world``                                  JSON: the arm, robot state, object poses, clients
``GET /``                                       live view page (``live/`` beside this file)
``GET /events``                                 live view stream (Server-Sent Events, 25/s)
``POST /dashboard``                             live view buttons: ``{"command": "power off"}``
==============================================  ============================================

*Server.* The HTTP/1.1 protocol (parsing, keep-alive, pipelining, limits) is aiohttp's low-level
server, bound through :func:`~rtde_emu.server.base.listen` like every other port (so a taken
4242 is a :class:`~rtde_emu.server.base.PortInUse`). Replies keep the exact status lines,
``Content-Type`` values and JSON bodies ISCoin's ``RobotiqWristCamera`` reads
(``application/json``, ``image/jpeg``, ``json.dumps`` spacing), plus ``Cache-Control: no-store``.

*Off the emulator's process.* The service runs in a process of its own
(:mod:`rtde_emu.server.http_process`): the emulator binds 4242 and answers this service's
questions about the robot (a :class:`RobotSource`) over a socketpair. A frame asks for the
last tick's ``qpos`` and hands it to the render worker **process**
(:class:`~rtde_emu.server.camera.RenderWorker`, pipe I/O in this event loop); frames are paced
to at most ``MAX_FRAMES_PER_S`` over all clients. The live stream asks for a sample every
``LIVE_PERIOD_S`` from one task that runs only while a page is open.

*No GL.* If no GL backend can render, ``/current.jpg`` answers 503 with the reason; the world
endpoint, the settings and the live page keep working, and the app prints one warning line.

*Buttons.* ``POST /dashboard`` passes one command of :data:`PAGE_COMMANDS` to this robot's own
dashboard server (29999) and answers its reply line, so a click behaves exactly like the
dashboard command. It needs ``Content-Type: application/json``: a form on another web site
cannot send that without a CORS pre-flight, which this server never grants.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aiohttp import web
from aiohttp.http_exceptions import HttpProcessingError

from rtde_emu.physics.render import IMAGE_TYPES
from rtde_emu.server.camera import RenderWorker
from rtde_emu.server.robot_source import CAMERA_PORT, FRAME_TIMEOUT_S, RobotSource

log = logging.getLogger(__name__)

MAX_FRAMES_PER_S = 30.0
"""Frame rate cap over all clients: the Robotiq camera streams at most 30 frames/s."""
LIVE_PERIOD_S = 0.04
"""Live view sample period (25 samples/s): smooth plots, a few kB/s per open page."""
LIVE_CLIENTS_EVERY = 12
"""The connected-clients list goes out every 12th live sample (about twice a second)."""
LIVE_QUEUE = 64
DASHBOARD_TIMEOUT_S = 10.0
ASSETS = Path(__file__).with_name("live")

DEFAULT_CAMERA_SETTINGS: dict[str, Any] = {
    "brightness": 0,
    "contrast": 0,
    "contrastBrightnessAuto": True,
    "exposure": 1,
    "exposureAuto": True,
    "exposureSensitivity": 1,
    "focus": 0,
    "focusAuto": True,
    "focusMax": 1023,
    "focusMin": 150,
    "focusSensitivity": 10,
    "focusStep": 24,
    "focusStrategy": 0,
    "focusWindowEnabled": 3,
    "focusWindowX1": 192,
    "focusWindowX2": 448,
    "focusWindowY1": 144,
    "focusWindowY2": 336,
    "gain": 1,
    "gamma": 0,
    "gammaAuto": True,
    "hue": 0,
    "hueAuto": True,
    "lightingMode": 1,
    "lightingValue": 43,
    "pan": -1,
    "saturation": 0,
    "saturationAuto": True,
    "sharpness": 0,
    "sharpnessAuto": True,
    "tilt": -1,
    "whiteBalanceAuto": True,
    "whiteBalanceBlue": 2048,
    "whiteBalanceGreen": 2048,
    "whiteBalanceRed": 2048,
    "whiteBalanceTemp": 5,
    "zoom": -1,
}
"""The camera settings a fresh wrist camera reports (every key ISCoin's CameraSettings reads)."""

PAGE_COMMANDS = re.compile(
    r"power on|power off|brake release|unlock protective stop|stop|pause|play"
    r"|close safety popup|emu (protective|safeguard|emergency) stop( [\w .-]{1,60})?"
    r"|emu safeguard reset|emu emergency release|emu drop connections( [a-z]+)?"
    r"|emu delay rtde [0-9.]+|emu record start|emu record stop"
)
"""Dashboard commands the live view's buttons may send (whole-line match)."""


class HttpService:
    """Port 4242 of one robot: camera worker, camera settings, world JSON and the live view."""

    def __init__(
        self,
        source: RobotSource,
        worker: RenderWorker,
        *,
        dashboard: tuple[str, int] | None = None,
    ) -> None:
        self.source = source
        self.worker = worker
        self.dashboard = dashboard  # where the live view's buttons send their commands
        self.camera_settings: dict[str, Any] = dict(DEFAULT_CAMERA_SETTINGS)
        self.frames = 0
        self._warn: Callable[[str], None] | None = None
        self._warned = False
        self._next_frame_at = 0.0
        self._assets = {name: (ASSETS / name).read_bytes() for name in _ASSET_TYPES}
        self._live: set[asyncio.Queue[bytes | None]] = set()
        self._sampler: asyncio.Task[None] | None = None
        self._starter: asyncio.Future[None] | None = None
        # aiohttp's request limits apply: 8190-byte header lines, 1 MiB bodies (its default)
        self._server = web.Server(self._dispatch, access_log=None, logger=_WIRE_LOG)
        self._routes: dict[str, Callable[[web.BaseRequest], Any]] = {
            "/current.jpg": lambda r: self._image(r, "wrist_camera"),
            "/view.jpg": lambda r: self._image(r, "overview"),
            "/getcamerasettings": self._get_settings,
            "/setdefaultcamerasettings": self._default_settings,
            "/setcamerasettings": self._set_settings,
            "/captureimage": lambda r: _json(200, {"status": "ok"}),
            "/world": self._world,
            "/world.json": self._world,
            "/events": self._events,
            "/dashboard": self._dashboard,
            "/": lambda r: self._asset("index.html"),
            "/index.html": lambda r: self._asset("index.html"),
            "/live": lambda r: self._asset("index.html"),
            "/live.js": lambda r: self._asset("live.js"),
            "/live.css": lambda r: self._asset("live.css"),
        }

    # ------------------------------------------------------------------ life cycle
    @property
    def protocol_factory(self) -> Callable[[], asyncio.Protocol]:
        """aiohttp's connection factory, for :func:`~rtde_emu.server.base.listen`."""
        return self._server

    async def listen(self, host: str, port: int = CAMERA_PORT) -> asyncio.AbstractServer:
        """Bind ``host:port``; raises :class:`~rtde_emu.server.base.PortInUse` if taken."""
        from rtde_emu.server.base import listen  # imports the controller: not at module level

        return await listen(host, port, self.protocol_factory)

    async def close(self) -> None:
        """End the live streams and open connections, stop the render worker."""
        for q in list(self._live):
            q.put_nowait(None)
        for task in (self._sampler, self._starter):
            if task is not None:
                task.cancel()
        with contextlib.suppress(Exception):
            await self._server.shutdown(0.2)
        self.worker.close()

    def start_camera(self, warn: Callable[[str], None]) -> None:
        """Start the render worker now, in the background; ``warn`` gets one line if frames
        cannot be rendered (no GL library, or no backend that draws).

        Started with the service, not at the first request: its set-up (about a second of
        CPU, server/camera.py) is then over by the time a client asks, which its first frame
        would otherwise wait for. In the HTTP process it is under way already: the emulator
        started it beside that process (server/http_process.py).
        """
        self._warn = warn
        if self.worker.launch() is not None:
            self._warn_off()
            return
        self._starter = asyncio.ensure_future(self._start_worker())

    async def _start_worker(self) -> None:
        await asyncio.get_running_loop().run_in_executor(None, self.worker.start)
        if not self.worker.available:
            self._warn_off()

    def _warn_off(self) -> None:
        if not self._warned and self._warn is not None:
            self._warned = True
            self._warn(f"wrist camera off, HTTP {CAMERA_PORT} answers 503: {self.worker.error}")

    # ------------------------------------------------------------------ dispatch
    async def _dispatch(self, request: web.BaseRequest) -> web.StreamResponse:
        route = request.path.rstrip("/") or "/"
        handler = self._routes.get(route)
        if handler is None:
            return _text(404, f"no such resource: {request.path}\n")
        try:
            reply = handler(request)
            if asyncio.iscoroutine(reply):
                reply = await reply
            return reply
        except Exception as exc:  # noqa: BLE001 - a failed request answers 500, never hangs
            log.exception("http %s %s", request.method, request.path_qs)
            return _text(500, f"internal error: {exc!r}\n")

    # ------------------------------------------------------------------ camera
    async def _image(self, req: web.BaseRequest, default_camera: str) -> web.Response:
        kind = req.query.get("type", "color")
        if kind not in IMAGE_TYPES:
            kind = "color"  # the Robotiq server answers unknown types with the colour image
        camera = req.query.get("camera", default_camera)
        try:
            width = int(req.query.get("width", "640"))
            height = int(req.query.get("height", "480"))
        except ValueError:
            return _text(400, "width and height must be integers\n")
        loop = asyncio.get_running_loop()
        if not self.worker.ready.is_set():
            await loop.run_in_executor(None, self.worker.start)
        if not self.worker.available:
            self._warn_off()
            return _text(503, f"wrist camera unavailable: {self.worker.error}\n")
        now = loop.time()
        slot = max(now, self._next_frame_at)
        self._next_frame_at = slot + 1.0 / MAX_FRAMES_PER_S
        if slot > now:
            await asyncio.sleep(slot - now)
        try:
            jpeg = await self.worker.frame_async(
                await self.source.qpos(),
                camera=camera, kind=kind, width=width, height=height, timeout=FRAME_TIMEOUT_S,
            )  # fmt: skip
        except ValueError as exc:
            return _text(400, f"{exc}\n")
        except RuntimeError as exc:
            return _text(503, f"wrist camera unavailable: {exc}\n")
        self.frames += 1
        return _reply(200, jpeg, "image/jpeg")

    def _get_settings(self, req: web.BaseRequest) -> web.Response:
        return _json(200, {"cameraSettings": self.camera_settings})

    def _default_settings(self, req: web.BaseRequest) -> web.Response:
        self.camera_settings = dict(DEFAULT_CAMERA_SETTINGS)
        return _json(200, {"cameraSettings": self.camera_settings})

    async def _set_settings(self, req: web.BaseRequest) -> web.Response:
        if req.method != "POST":
            return _text(405, "setcamerasettings needs POST\n")
        raw = await req.read()
        try:
            body = json.loads(raw.decode("utf-8") or "{}")
            values = body.get("cameraSettings", body)
            if not isinstance(values, dict):
                raise ValueError("cameraSettings is not an object")
        except (ValueError, UnicodeDecodeError, AttributeError) as exc:
            return _text(400, f"bad camera settings: {exc}\n")
        for key, value in values.items():
            if key in DEFAULT_CAMERA_SETTINGS and isinstance(value, bool | int | float):
                self.camera_settings[key] = value
        return _json(200, {"cameraSettings": self.camera_settings})

    # ------------------------------------------------------------------ world
    async def _world(self, req: web.BaseRequest) -> web.Response:
        world = await self.source.world()
        world["camera"] = {
            "available": self.worker.available,
            "backend": self.worker.backend,
            "error": self.worker.error,
            "frames": self.frames,
        }
        return _json(200, world)

    # ------------------------------------------------------------------ live view
    def _asset(self, name: str) -> web.Response:
        return _reply(200, self._assets[name], _ASSET_TYPES[name])

    async def _events(self, req: web.BaseRequest) -> web.StreamResponse:
        resp = web.StreamResponse(
            headers={"Content-Type": "text/event-stream", "Cache-Control": "no-store"}
        )
        await resp.prepare(req)
        queue: asyncio.Queue[bytes | None] = asyncio.Queue(LIVE_QUEUE)
        self._live.add(queue)
        if self._sampler is None or self._sampler.done():
            self._sampler = asyncio.ensure_future(self._sample())
        try:
            while (chunk := await queue.get()) is not None:
                await resp.write(chunk)
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            self._live.discard(queue)
        return resp

    async def _sample(self) -> None:
        """While a live page is open: the latest snapshot, every LIVE_PERIOD_S, to each page."""
        n = 0
        while self._live:
            sample = await self.source.live()
            if n % LIVE_CLIENTS_EVERY == 0:
                clients = await self.source.clients()
                sample["clients"] = [f"{c['interface']} {c['peer']}" for c in clients]
                sample["camera"] = self.worker.error if self.worker.error else "ok"
            chunk = b"data: " + json.dumps(sample, separators=(",", ":")).encode() + b"\n\n"
            for q in list(self._live):
                if q.full():  # a page that does not read loses samples, never slows the others
                    continue
                q.put_nowait(chunk)
            n += 1
            await asyncio.sleep(LIVE_PERIOD_S)

    async def _dashboard(self, req: web.BaseRequest) -> web.Response:
        if req.method != "POST":
            return _text(405, "dashboard needs POST\n")
        if req.content_type != "application/json":
            return _text(415, "dashboard needs Content-Type: application/json\n")
        try:
            command = str(json.loads(await req.read())["command"]).strip()
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            return _text(400, 'expected {"command": "..."}\n')
        if not PAGE_COMMANDS.fullmatch(command):
            return _text(403, f"not a live view command: {command!r}\n")
        if self.dashboard is None:
            return _text(503, "no dashboard server\n")
        host, port = self.dashboard
        try:
            reply = await asyncio.wait_for(_ask_dashboard(host, port, command), DASHBOARD_TIMEOUT_S)
        except (OSError, TimeoutError, EOFError) as exc:
            return _text(502, f"dashboard server did not answer: {exc!r}\n")
        return _json(200, {"command": command, "reply": reply})


async def _ask_dashboard(host: str, port: int, command: str) -> str:
    reader, writer = await asyncio.open_connection(host, port)
    try:
        await reader.readline()  # greeting
        writer.write(command.encode() + b"\n")
        line = await reader.readline()
        if not line:
            raise EOFError("connection closed")
        return line.decode(errors="replace").rstrip("\n")
    finally:
        writer.close()


class _BadRequestsAtInfo(logging.LoggerAdapter):
    """aiohttp logs a malformed request with a traceback at ERROR; it is the peer's error."""

    def exception(self, msg: object, *args: object, exc_info: Any = True, **kw: Any) -> None:
        if isinstance(exc_info, HttpProcessingError):
            self.logger.info("bad HTTP request: %s", exc_info.message)
        else:
            self.logger.error(msg, *args, exc_info=exc_info, **kw)


_WIRE_LOG = _BadRequestsAtInfo(log, {})

_ASSET_TYPES = {
    "index.html": "text/html; charset=utf-8",
    "live.js": "text/javascript; charset=utf-8",
    "live.css": "text/css; charset=utf-8",
}


def _reply(status: int, body: bytes, content_type: str) -> web.Response:
    # the header is set verbatim: aiohttp's content_type= would append a charset to JSON
    return web.Response(
        status=status,
        body=body,
        headers={"Content-Type": content_type, "Cache-Control": "no-store"},
    )


def _json(status: int, obj: object) -> web.Response:
    return _reply(status, json.dumps(obj).encode(), "application/json")


def _text(status: int, text: str) -> web.Response:
    return _reply(status, text.encode(), "text/plain; charset=utf-8")
