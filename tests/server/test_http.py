"""HTTP 4242 on aiohttp: the bytes ISCoin's camera client reads, the world, the live view."""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager
from dataclasses import dataclass

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.world import WorldSnapshot
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.robots import UR20
from rtde_emu.server.base import Hub, PortInUse, listen
from rtde_emu.server.dashboard import DashboardServerConnection
from rtde_emu.server.http import DEFAULT_CAMERA_SETTINGS, HttpService, RenderWorker
from rtde_emu.server.robot_source import HubSource, live_sample, world_json
from rtde_emu.state import RobotMode

# what ISCoin's CameraSettings.asPost() sends: json.dumps(...).replace(' ', '')
ISCOIN_POST_BODY = b'{"cameraSettings":{"focusAuto":false,"focus":300,"lightingMode":2}}'
ISCOIN_POST = (
    b"POST /setcamerasettings?setManualValuesIfModeChanged=true HTTP/1.1\r\n"
    b"Host: 127.0.0.2:4242\r\nContent-Type: text/plain\r\n"
    b"Content-Length: " + str(len(ISCOIN_POST_BODY)).encode() + b"\r\n\r\n" + ISCOIN_POST_BODY
)
# every key ISCoin's CameraSettings.createFromDict reads from "cameraSettings"
ISCOIN_KEYS = {
    "whiteBalanceAuto", "whiteBalanceRed", "whiteBalanceGreen", "whiteBalanceBlue", "focusAuto",
    "focus", "lightingMode", "lightingValue", "exposureSensitivity", "exposure", "gain",
    "exposureAuto", "brightness", "contrast", "contrastBrightnessAuto", "focusMax", "focusMin",
    "focusSensitivity", "focusStep", "focusStrategy", "focusWindowEnabled", "focusWindowX1",
    "focusWindowX2", "focusWindowY1", "focusWindowY2", "gamma", "gammaAuto", "hue", "hueAuto",
    "pan", "saturation", "saturationAuto", "sharpness", "sharpnessAuto", "tilt", "zoom",
    "whiteBalanceTemp",
}  # fmt: skip


def get(path: str) -> bytes:
    return f"GET {path} HTTP/1.1\r\nHost: 127.0.0.2:4242\r\nAccept: */*\r\n\r\n".encode()


@dataclass
class Reply:
    status_line: str
    headers: dict[str, str]
    body: bytes

    @property
    def status(self) -> int:
        return int(self.status_line.split()[1])

    def json(self) -> dict:  # type: ignore[type-arg]
        return json.loads(self.body)  # type: ignore[no-any-return]


async def read_reply(reader: asyncio.StreamReader) -> Reply:
    head = (await reader.readuntil(b"\r\n\r\n")).decode("latin-1").split("\r\n")
    headers = {}
    for line in head[1:]:
        if line:
            name, _, value = line.partition(":")
            headers[name.strip().lower()] = value.strip()
    body = await reader.readexactly(int(headers.get("content-length", "0")))
    return Reply(head[0], headers, body)


@dataclass
class Served:
    host: str
    port: int
    service: HttpService
    controller: Controller

    async def exchange(self, *chunks: bytes, replies: int = 1) -> list[Reply]:
        """Send ``chunks`` (each its own write) on one connection, read ``replies`` replies."""
        reader, writer = await asyncio.open_connection(self.host, self.port)
        try:
            for c in chunks:
                writer.write(c)
                await writer.drain()
            return [await asyncio.wait_for(read_reply(reader), 10) for _ in range(replies)]
        finally:
            writer.close()

    async def ask(self, raw: bytes) -> Reply:
        return (await self.exchange(raw))[0]


@pytest.fixture
def controller() -> Iterator[Controller]:
    """A ticking kinematic robot (no scene, so no camera)."""
    yield from _ticking(Controller(KinematicPlant()))


@pytest.fixture
def ur20() -> Iterator[Controller]:
    """A ticking kinematic UR20."""
    yield from _ticking(Controller(KinematicPlant(model=UR20), UR20))


def _ticking(c: Controller) -> Iterator[Controller]:
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(0.002):
            c.tick()

    t = threading.Thread(target=tick, daemon=True)
    t.start()
    yield c
    stop.set()
    t.join()


@asynccontextmanager
async def served(controller: Controller) -> AsyncIterator[Served]:
    hub = Hub(controller, asyncio.get_running_loop())
    dash = await listen("127.0.0.1", 0, lambda: DashboardServerConnection(hub))
    dport = dash.sockets[0].getsockname()[1]
    worker = RenderWorker(None)
    worker.start()
    service = HttpService(HubSource(hub), worker, dashboard=("127.0.0.1", dport))
    server = await service.listen("127.0.0.1", 0)
    try:
        yield Served("127.0.0.1", server.sockets[0].getsockname()[1], service, controller)
    finally:
        server.close()
        dash.close()
        hub.close_all()
        await service.close()


def run(controller: Controller, scenario) -> None:  # type: ignore[no-untyped-def]
    async def main() -> None:
        async with served(controller) as s:
            await scenario(s)

    asyncio.run(main())


# ---------------------------------------------------------------------------- camera client
def test_camera_settings_round_trip_byte_for_byte_as_iscoin_reads_it(
    controller: Controller,
) -> None:
    async def scenario(s: Served) -> None:
        r = await s.ask(get("/getcamerasettings"))
        assert r.status_line == "HTTP/1.1 200 OK"
        assert r.headers["content-type"] == "application/json"
        assert r.headers["cache-control"] == "no-store"
        # json.dumps spacing, keys in the camera's order: what clients that diff bodies see
        assert r.body == json.dumps({"cameraSettings": DEFAULT_CAMERA_SETTINGS}).encode()
        assert r.body.startswith(b'{"cameraSettings": {"brightness": 0, "contrast": 0, ')
        assert set(r.json()["cameraSettings"]) == ISCOIN_KEYS
        posted = await s.ask(ISCOIN_POST)
        assert (posted.status, posted.headers["content-type"]) == (200, "application/json")
        now = (await s.ask(get("/getcamerasettings"))).json()["cameraSettings"]
        assert (now["focusAuto"], now["focus"], now["lightingMode"]) == (False, 300, 2)
        assert (await s.ask(get("/setdefaultcamerasettings"))).status == 200
        back = (await s.ask(get("/getcamerasettings"))).json()["cameraSettings"]
        assert back == DEFAULT_CAMERA_SETTINGS
        cap = await s.ask(get("/captureimage"))
        assert (cap.status, cap.body) == (200, b'{"status": "ok"}')

    run(controller, scenario)


def test_error_replies_keep_their_status_type_and_text(controller: Controller) -> None:
    async def scenario(s: Served) -> None:
        jpg = await s.ask(get("/current.jpg?type=color"))
        assert jpg.status_line == "HTTP/1.1 503 Service Unavailable"
        assert jpg.headers["content-type"] == "text/plain; charset=utf-8"
        assert jpg.body == b"wrist camera unavailable: no MuJoCo scene\n"
        missing = await s.ask(get("/nothing"))
        assert (missing.status_line, missing.body) == (
            "HTTP/1.1 404 Not Found",
            b"no such resource: /nothing\n",
        )
        wrong = await s.ask(get("/setcamerasettings"))
        assert (wrong.status, wrong.body) == (405, b"setcamerasettings needs POST\n")
        bad = await s.ask(
            b"POST /setcamerasettings HTTP/1.1\r\nHost: h\r\nContent-Length: 5\r\n\r\n{nope"
        )
        assert bad.status == 400 and bad.body.startswith(b"bad camera settings: ")
        assert (await s.ask(get("/world"))).status == 200  # still serving

    run(controller, scenario)


@pytest.mark.parametrize("split", ["whole", "bytewise"])
def test_pipelined_requests_whole_or_byte_by_byte_are_answered_in_order(
    controller: Controller, split: str
) -> None:
    raw = get("/getcamerasettings") + ISCOIN_POST + get("/captureimage")

    async def scenario(s: Served) -> None:
        chunks = [raw] if split == "whole" else [raw[i : i + 1] for i in range(len(raw))]
        replies = await s.exchange(*chunks, replies=3)
        assert [r.status for r in replies] == [200, 200, 200]
        assert replies[0].json()["cameraSettings"]["focus"] == 0  # before the POST
        assert replies[1].json()["cameraSettings"]["focus"] == 300
        assert replies[2].body == b'{"status": "ok"}'

    run(controller, scenario)


def test_a_request_split_mid_body_waits_for_the_rest(controller: Controller) -> None:
    async def scenario(s: Served) -> None:
        reader, writer = await asyncio.open_connection(s.host, s.port)
        writer.write(ISCOIN_POST[:-5])
        await writer.drain()
        await asyncio.sleep(0.1)
        writer.write(ISCOIN_POST[-5:])
        r = await asyncio.wait_for(read_reply(reader), 10)
        writer.close()
        assert r.json()["cameraSettings"]["lightingMode"] == 2

    run(controller, scenario)


def test_garbage_gets_a_400_and_other_clients_are_served(controller: Controller) -> None:
    async def scenario(s: Served) -> None:
        reader, writer = await asyncio.open_connection(s.host, s.port)
        writer.write(b"HELLO\r\n\r\n")
        r = await asyncio.wait_for(read_reply(reader), 10)
        writer.close()
        assert r.status == 400
        assert (await s.ask(get("/getcamerasettings"))).status == 200

    run(controller, scenario)


def test_a_taken_port_is_port_in_use(controller: Controller) -> None:
    async def scenario(s: Served) -> None:
        with pytest.raises(PortInUse):
            await s.service.listen(s.host, s.port)

    run(controller, scenario)


# ---------------------------------------------------------------------------- world, live view
def test_world_reports_robot_state_and_the_page_and_assets_are_served(
    controller: Controller,
) -> None:
    async def scenario(s: Served) -> None:
        world = (await s.ask(get("/world"))).json()
        assert world["robot"]["robot_mode"] == "RUNNING"
        assert world["robot"]["actual_q"] == pytest.approx(
            [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
        )
        assert world["objects"] == {} and world["camera"]["available"] is False
        assert world["arm"] == {
            "name": "UR3e",
            "key": "ur3e",
            "series": "e-series",
            "reach_m": 0.5,
            "payload_kg": 3.0,
            "dashboard_model": "UR3",
        }
        page = await s.ask(get("/"))
        assert page.headers["content-type"] == "text/html; charset=utf-8"
        assert b"/live.js" in page.body and b'data-cmd="power off"' in page.body
        assert b'id="arm"' in page.body  # the arm's name, from the live samples
        js = await s.ask(get("/live.js"))
        assert js.status == 200 and b"EventSource" in js.body and b'set("arm", s.arm)' in js.body
        assert (await s.ask(get("/live.css"))).status == 200

    run(controller, scenario)


def test_world_json_reports_object_poses(controller: Controller) -> None:
    cube = (0.1, -0.2, 0.015, 1.0, 0.0, 0.0, 0.0)
    snap = WorldSnapshot(step=7, objects={"cube": cube}, qpos=None)
    world = world_json(controller.snapshot(), snap, [{"interface": "rtde", "peer": "x"}])
    assert world["objects"] == {
        "cube": {"position": [0.1, -0.2, 0.015], "quaternion": [1.0, 0.0, 0.0, 0.0]}
    }
    assert world["step"] == 7 and world["clients"] == [{"interface": "rtde", "peer": "x"}]


def test_world_and_live_samples_name_the_arm_of_the_robot(ur20: Controller) -> None:
    """Another arm's controller: /world's arm and the live view's name follow it."""

    async def scenario(s: Served) -> None:
        world = (await s.ask(get("/world"))).json()
        assert world["arm"] == {
            "name": "UR20",
            "key": "ur20",
            "series": "e-series",
            "reach_m": UR20.reach_m,
            "payload_kg": UR20.payload_kg,
            "dashboard_model": UR20.dashboard_model,
        }
        assert world["arm"]["reach_m"] == pytest.approx(1.75)
        assert world["arm"]["payload_kg"] == pytest.approx(20.0)
        assert live_sample(s.controller.snapshot(), UR20)["arm"] == "UR20"
        assert (await s.service.source.live())["arm"] == "UR20"

    run(ur20, scenario)


def test_event_stream_sends_live_samples_with_modes_and_clients(controller: Controller) -> None:
    async def scenario(s: Served) -> None:
        reader, writer = await asyncio.open_connection(s.host, s.port)
        writer.write(get("/events"))
        head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), 10)
        assert b"200 OK" in head and b"text/event-stream" in head
        samples = []
        while len(samples) < 3:
            line = await asyncio.wait_for(reader.readline(), 10)
            if line.startswith(b"data: "):
                samples.append(json.loads(line[6:]))
        writer.close()
        first = samples[0]
        assert first["arm"] == "UR3e"
        assert first["mode"] == "RUNNING" and first["safety"] == "NORMAL"
        assert len(first["q"]) == 6 and len(first["tcp"]) == 6
        assert "clients" in first  # the first sample carries the client list
        assert samples[2]["t"] > samples[0]["t"]  # live, not one snapshot repeated

    run(controller, scenario)


def test_dashboard_button_runs_the_command_on_the_robot(controller: Controller) -> None:
    def post(body: bytes, ctype: str = "application/json") -> bytes:
        return (
            f"POST /dashboard HTTP/1.1\r\nHost: h\r\nContent-Type: {ctype}\r\n"
            f"Content-Length: {len(body)}\r\n\r\n"
        ).encode() + body

    async def scenario(s: Served) -> None:
        r = await s.ask(post(b'{"command": "power off"}'))
        assert r.json() == {"command": "power off", "reply": "Powering off"}
        assert s.controller.snapshot().robot_mode is RobotMode.POWER_OFF
        assert (await s.ask(post(b'{"command": "shutdown"}'))).status == 403
        # a cross-site form cannot set this content type without a CORS pre-flight
        assert (await s.ask(post(b"command=power+on", "text/plain"))).status == 415
        assert s.controller.snapshot().robot_mode is RobotMode.POWER_OFF

    run(controller, scenario)
