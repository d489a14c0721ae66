"""PolyScope X Robot API (HTTP/JSON, port 80): what replaced the dashboard server on 10.x.

Theory of operation
-------------------
A PolyScope X controller (software 10.x) has no dashboard server on 29999; robot state and
actions, programs and modes are a REST API under ``/universal-robots/robot-api`` on the
robot's port 80. This adapter serves the part UR's client library uses
(``DashboardClientImplX``; its ``dashboard_client_x_tests``), all JSON:

=====================================  ===============================================  ==========
``GET  /openapi.json``                 ``{"openapi": ..., "info": {"version": API}}``    all
``PUT  /robotstate/v1/state``          ``{"action": POWER_ON|POWER_OFF|BRAKE_RELEASE|`` all
                                       ``RESTART_SAFETY|UNLOCK_PROTECTIVE_STOP}``
``GET  /robotstate/v1/robotmode``      ``{"mode": "RUNNING"}`` (dashboard names)        3.1.4
``GET  /robotstate/v1/safetymode``     ``{"mode": "NORMAL"}``                           3.1.4
``PUT  /program/v1/load``              ``{"programName": NAME}``                        before 3.1.4
``PUT|GET /program/v1/loaded``         ``{"name": NAME}``                               3.1.4
``PUT|GET /program/v1/state``          ``{"action": play|pause|resume|stop}`` /
                                       ``{"state": PLAYING|PAUSED|STOPPED}``             all
``GET  /system/v1/controlmode``        ``{"mode": "LOCAL"|"REMOTE"}``                   3.1.4
``GET  /system/v1/operationalmode``    ``{"mode": "AUTOMATIC"|"MANUAL"}``               3.1.4
``GET|POST|PUT /programs/v1/``         program list; upload (400 if the name exists);
                                       update (multipart field ``file``: a ``.urpx``)    3.1.4
``GET  /programs/v1/{name}``           the ``.urpx`` as uploaded (404 if unknown)       3.1.4
=====================================  ===============================================  ==========

``API`` is the Robot API version of the emulated release (``versions.robot_api_version``:
3.1.4 from PolyScope 10.12.0, which is where the client library starts using the 3.1.4 rows).
A ``.urpx`` is PolyScope X's program: JSON whose ``program.programInformation.name`` names it
and whose ``program.urscript.script`` is the URScript that ``play`` runs. Programs come from
``.urpx`` files in ``--programs`` and from uploads (kept in memory, as long as the process);
a fresh controller has "Default program" loaded, an empty program.

Errors answer JSON ``{"message": ...}`` with 400 (bad request, name exists), 404 (unknown
program or path) or 409 (an action the robot's state refuses).
"""

from __future__ import annotations

import asyncio
import json
import logging
import socket
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from aiohttp import web

from rtde_emu import versions
from rtde_emu.server.base import Hub
from rtde_emu.state import RobotMode, RuntimeState, SafetyMode

log = logging.getLogger(__name__)

BASE = "/universal-robots/robot-api"
DEFAULT_PROGRAM = "Default program"
_PROGRAM_STATES = {
    RuntimeState.PLAYING: "PLAYING",
    RuntimeState.RESUMING: "PLAYING",
    RuntimeState.PAUSED: "PAUSED",
    RuntimeState.PAUSING: "PAUSED",
}
_SAFETY_NAMES = {
    SafetyMode.SYSTEM_EMERGENCY_STOP: "EMERGENCY_STOP",
    SafetyMode.ROBOT_EMERGENCY_STOP: "EMERGENCY_STOP",
    SafetyMode.SAFEGUARD_STOP: "PROTECTIVE_STOP",
    SafetyMode.AUTOMATIC_MODE_SAFEGUARD_STOP: "PROTECTIVE_STOP",
    SafetyMode.SYSTEM_THREE_POSITION_ENABLING_STOP: "PROTECTIVE_STOP",
}


def _json(data: Any, status: int = 200) -> web.Response:
    return web.Response(status=status, text=json.dumps(data), content_type="application/json")


def _error(status: int, message: str) -> web.Response:
    return _json({"message": message}, status)


def program_name(urpx: str) -> str:
    """The name a ``.urpx`` declares (``program.programInformation.name``). Raises ValueError."""
    try:
        doc = json.loads(urpx)
        name = doc["program"]["programInformation"]["name"]
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"not a PolyScope X program (.urpx): {exc}") from None
    if not isinstance(name, str) or not name:
        raise ValueError("the program has no name")
    return name


def program_script(urpx: str) -> str:
    """The URScript of a ``.urpx`` (``program.urscript.script``; empty if it has none)."""
    try:
        script = json.loads(urpx)["program"]["urscript"]["script"]
    except (ValueError, KeyError, TypeError):
        return ""
    return script if isinstance(script, str) else ""


def _info(urpx: str) -> dict[str, Any]:
    info = json.loads(urpx)["program"].get("programInformation", {})
    return {
        "name": info.get("name", ""),
        "description": info.get("description", ""),
        "createdDate": info.get("createdDate", 0) or 0,
        "lastModifiedDate": info.get("lastModifiedDate"),
        "lastSavedDate": info.get("lastSavedDate"),
        "programState": info.get("programState", "FINAL"),
    }


class RobotApi:
    """The Robot API of one emulated PolyScope X robot (runs in the emulator's event loop)."""

    def __init__(self, hub: Hub, programs_dir: Path | None) -> None:
        self.hub = hub
        self.controller = hub.controller
        self.api_version = versions.robot_api_version(self.controller.software_version)
        self.programs: dict[str, str] = {}  # name -> .urpx text
        if programs_dir is not None and programs_dir.is_dir():
            for path in sorted(programs_dir.glob("*.urpx")):
                try:
                    text = path.read_text(encoding="utf-8")
                    self.programs[program_name(text)] = text
                except (OSError, ValueError) as exc:
                    log.warning("skipping %s: %s", path, exc)
        self.loaded = DEFAULT_PROGRAM
        self._runner: web.AppRunner | None = None

    @property
    def _new_api(self) -> bool:
        return tuple(int(x) for x in self.api_version.split(".")) >= (3, 1, 4)

    # ------------------------------------------------------------------ server
    def app(self) -> web.Application:
        app = web.Application(client_max_size=16 * 1024 * 1024)
        r = app.router
        r.add_get(BASE + "/openapi.json", self.openapi)
        r.add_put(BASE + "/robotstate/v1/state", self.robot_state_action)
        r.add_put(BASE + "/program/v1/state", self.program_state_action)
        r.add_get(BASE + "/program/v1/state", self.program_state)
        if self._new_api:
            r.add_get(BASE + "/robotstate/v1/robotmode", self.robot_mode)
            r.add_get(BASE + "/robotstate/v1/safetymode", self.safety_mode)
            r.add_put(BASE + "/program/v1/loaded", self.load)
            r.add_get(BASE + "/program/v1/loaded", self.get_loaded)
            r.add_get(BASE + "/system/v1/controlmode", self.control_mode)
            r.add_get(BASE + "/system/v1/operationalmode", self.operational_mode)
            r.add_get(BASE + "/programs/v1/", self.list_programs)
            r.add_post(BASE + "/programs/v1/", self.upload)
            r.add_put(BASE + "/programs/v1/", self.update)
            r.add_get(BASE + "/programs/v1/{name}", self.download)
        else:
            r.add_put(BASE + "/program/v1/load", self.load)
        return app

    async def start(self, sock: socket.socket) -> None:
        self._runner = web.AppRunner(self.app(), access_log=None, handle_signals=False)
        await self._runner.setup()
        await web.SockSite(self._runner, sock).start()

    async def close(self) -> None:
        if self._runner is not None:
            await self._runner.cleanup()

    # ------------------------------------------------------------------ helpers
    async def _wait(self, fut: Future[Any], timeout: float = 10.0) -> Any:
        return await asyncio.wait_for(asyncio.wrap_future(fut), timeout)

    async def _body(self, request: web.Request) -> dict[str, Any]:
        try:
            data = await request.json()
        except ValueError:
            raise web.HTTPBadRequest(
                text=json.dumps({"message": "body is not JSON"}), content_type="application/json"
            ) from None
        if not isinstance(data, dict):
            raise web.HTTPBadRequest(
                text=json.dumps({"message": "body must be a JSON object"}),
                content_type="application/json",
            )
        return data

    # ------------------------------------------------------------------ endpoints
    async def openapi(self, request: web.Request) -> web.Response:
        paths = sorted({str(r.resource.canonical)[len(BASE) :] for r in request.app.router.routes()
                        if r.resource is not None})  # fmt: skip
        return _json({
            "openapi": "3.1.0",
            "info": {"title": "Robot API", "version": self.api_version},
            "servers": [{"url": BASE}],
            "paths": {p: {} for p in paths},
        })  # fmt: skip

    async def robot_state_action(self, request: web.Request) -> web.Response:
        action = str((await self._body(request)).get("action", ""))
        c = self.controller
        calls = {
            "POWER_ON": c.power_on,
            "POWER_OFF": c.power_off,
            "BRAKE_RELEASE": c.brake_release,
            "RESTART_SAFETY": c.restart_safety,
            "UNLOCK_PROTECTIVE_STOP": c.unlock_protective_stop,
        }
        call = calls.get(action.upper())
        if call is None:
            return _error(400, f"unknown action {action!r}; one of {', '.join(calls)}")
        ok = await self._wait(call())
        if ok is False:
            return _error(409, f"{action} refused in the robot's current state")
        return _json({"action": action.upper()})

    async def robot_mode(self, request: web.Request) -> web.Response:
        return _json({"mode": RobotMode(self.controller.snapshot().robot_mode).name})

    async def safety_mode(self, request: web.Request) -> web.Response:
        mode = SafetyMode(self.controller.snapshot().safety_mode)
        return _json({"mode": _SAFETY_NAMES.get(mode, mode.name)})

    async def control_mode(self, request: web.Request) -> web.Response:
        remote = self.controller.remote_control_enabled and self.controller.policy.in_remote_control
        return _json({"mode": "REMOTE" if remote else "LOCAL"})

    async def operational_mode(self, request: web.Request) -> web.Response:
        mode = self.controller.policy.operational_mode
        return _json({"mode": mode if mode in ("MANUAL", "AUTOMATIC") else "AUTOMATIC"})

    async def load(self, request: web.Request) -> web.Response:
        body = await self._body(request)
        name = str(body.get("name", body.get("programName", "")))
        if name != DEFAULT_PROGRAM and name not in self.programs:
            return _error(404, f"program not found: {name}")
        if self.controller.snapshot().runtime_state != RuntimeState.STOPPED:
            await self._wait(self.controller.stop_program())
        self.loaded = name
        return _json({"name": name})

    async def get_loaded(self, request: web.Request) -> web.Response:
        return _json({"name": self.loaded})

    async def program_state(self, request: web.Request) -> web.Response:
        state = RuntimeState(self.controller.snapshot().runtime_state)
        return _json({"state": _PROGRAM_STATES.get(state, "STOPPED"), "name": self.loaded})

    async def program_state_action(self, request: web.Request) -> web.Response:
        action = str((await self._body(request)).get("action", "")).lower()
        c = self.controller
        if action == "play":
            script = program_script(self.programs.get(self.loaded, "")) or "sync()"
            err = await self._wait(c.load_script(script))
            if err is not None:
                return _error(409, f"the program does not compile: {err}")
        elif action == "pause":
            if not await self._wait(c.pause_program()):
                return _error(409, "no program is running")
        elif action == "resume":
            if not await self._wait(c.play_program()):
                return _error(409, "the program cannot resume")
        elif action == "stop":
            await self._wait(c.stop_program())
        else:
            return _error(400, f"unknown action {action!r}; one of play, pause, resume, stop")
        await self._next_snapshot()
        return _json({"action": action})

    async def _next_snapshot(self) -> None:
        step = self.controller.snapshot().step
        for _ in range(100):
            if self.controller.snapshot().step > step + 1:
                return
            await asyncio.sleep(0.002)

    async def list_programs(self, request: web.Request) -> web.Response:
        return _json({"programs": [_info(text) for text in self.programs.values()]})

    async def _upload_text(self, request: web.Request) -> str | web.Response:
        try:
            form = await request.post()
        except ValueError:
            return _error(400, "expected multipart/form-data with a 'file' field")
        item = form.get("file")
        if item is None:
            return _error(400, "missing the 'file' field")
        data = item.file.read() if isinstance(item, web.FileField) else str(item).encode()
        try:
            text = data.decode("utf-8")
            program_name(text)
        except (UnicodeDecodeError, ValueError) as exc:
            return _error(400, str(exc))
        return text

    async def upload(self, request: web.Request) -> web.Response:
        text = await self._upload_text(request)
        if isinstance(text, web.Response):
            return text
        name = program_name(text)
        if name in self.programs:
            return _error(400, f"a program named {name!r} exists")
        self.programs[name] = text
        return _json({"programName": name})

    async def update(self, request: web.Request) -> web.Response:
        text = await self._upload_text(request)
        if isinstance(text, web.Response):
            return text
        name = program_name(text)
        if name not in self.programs:
            return _error(404, f"program not found: {name}")
        self.programs[name] = text
        return _json({"programName": name})

    async def download(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        text = self.programs.get(name)
        if text is None:
            return _error(404, f"program not found: {name}")
        return web.Response(text=text, content_type="application/json")
