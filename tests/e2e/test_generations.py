"""Real clients of each controller generation, end to end.

CB3 (``--robot ur5 --polyscope-version 3.14.3``): python-urx 0.11 (written for CB3: its
``wait=True`` needs the 3.x 46-byte RobotModeData, no ``--urx-compat``), ur_rtde 1.6.5, the
realtime stream's 3.x length and the 3.x dashboard. PolyScope X (``--polyscope-version
10.12.0``): no dashboard on 29999, the Robot API with plain HTTP requests, ur_rtde's receive
interface over RTDE.
"""

from __future__ import annotations

import json
import math
import socket
import struct
import time
import urllib.error
import urllib.request
from collections.abc import Iterator

import pytest

from rtde_emu.__main__ import parse_args
from tests.e2e.conftest import Robot, polyscope_x_robot
from tests.support.polling import until

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.timeout(180),
    pytest.mark.filterwarnings("ignore:notifyAll:DeprecationWarning"),
]

CB3 = ("--robot", "ur5", "--polyscope-version", "3.14.3")
TARGET_Q = [0.4, -1.5708, 1.5708, -1.5708, -1.5708, 0.3]


def _dist(a: list[float], b: list[float]) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)))


@pytest.fixture(scope="module")
def cb3(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    from tests.e2e.conftest import start_robot, stop_robot

    robot = start_robot(tmp_path_factory.mktemp("cb3"), *CB3)
    yield robot
    stop_robot(robot)


# ------------------------------------------------------------------ start-up check


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--robot", "ur5", "--polyscope-version", "5.9.4"], "CB3 arm"),
        (["--robot", "ur5e", "--polyscope-version", "3.14.3"], "e-series arm"),
        (["--polyscope-version", "7.0.0"], "no UR controller"),
    ],  # fmt: skip
)
def test_a_version_the_arm_cannot_run_is_refused_at_start(
    args: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        parse_args(args)
    assert info.value.code == 2
    assert words in capsys.readouterr().err


# ------------------------------------------------------------------ CB3 / PolyScope 3.14


def test_urx_on_a_cb3_moves_with_wait_true_and_sees_3x_packages(cb3: Robot) -> None:
    urx = pytest.importorskip("urx")
    r = urx.URRobot(cb3.host)
    try:
        assert r.is_running()
        assert r.secmon._parser.version == (3, 2)  # urx's own reading of the 46-byte package
        r.movej(TARGET_Q, acc=1.0, vel=1.0, wait=True)
        assert _dist(r.getj(), TARGET_Q) < 0.01
        p = r.getl()
        p[2] += 0.03
        r.movel(p, acc=0.5, vel=0.1, wait=True)
        assert abs(r.getl()[2] - p[2]) < 0.005
        data = r.secmon.get_all_data()
        assert data["RobotModeData"]["size"] == 46
    finally:
        r.close()


def test_ur_rtde_on_a_cb3_reads_and_moves(cb3: Robot) -> None:
    rtde_control = pytest.importorskip("rtde_control")
    rtde_receive = pytest.importorskip("rtde_receive")
    rr = rtde_receive.RTDEReceiveInterface(cb3.host)
    rc = rtde_control.RTDEControlInterface(cb3.host)
    try:
        q0 = rr.getActualQ()
        target = list(q0)
        target[0] += 0.2
        assert rc.moveJ(target, 1.0, 1.0)
        assert _dist(rr.getActualQ(), target) < 0.01
        assert rr.getRobotMode() == 7
        stamps = []
        for _ in range(3):
            stamps.append(rr.getTimestamp())
            time.sleep(0.05)
        assert stamps[-1] > stamps[0]
    finally:
        rc.stopScript()
        rc.disconnect()
        rr.disconnect()


def test_realtime_on_a_cb3_is_the_1116_byte_message_at_125_hz(cb3: Robot) -> None:
    with socket.create_connection((cb3.host, 30003), timeout=5) as s:
        buf = b""
        t0 = time.monotonic()
        while len(buf) < 1116 * 26:
            buf += s.recv(65536)
        elapsed = time.monotonic() - t0
    assert struct.unpack_from(">i", buf)[0] == 1116
    times = [struct.unpack_from(">d", buf, 1116 * i + 4)[0] for i in range(25)]
    steps = {round(b - a, 4) for a, b in zip(times, times[1:], strict=False)}
    assert steps == {0.008}, steps  # one message per 8 ms CB3 cycle
    assert elapsed > 0.1


def test_the_cb3_dashboard_speaks_3x(cb3: Robot) -> None:
    assert cb3.dashboard("PolyscopeVersion").startswith("URSoftware 3.14.3.")
    assert cb3.dashboard("setUserRole PROGRAMMER") == "Setting user role: PROGRAMMER"
    assert cb3.dashboard("getUserRole") == "PROGRAMMER"
    assert cb3.dashboard("setUserRole NONE") == "Setting user role: NONE"
    assert cb3.dashboard("safetystatus") == "could not understand: 'safetystatus'"
    assert cb3.dashboard("is in remote control") == "could not understand: 'is in remote control'"
    assert cb3.dashboard("safetymode") == "Safetymode: NORMAL"
    assert cb3.dashboard("get robot model") == "UR5"


# ------------------------------------------------------------------ PolyScope X 10.12


API_PORT = 18080  # an unprivileged port for the test (the controller's, and the default, is 80)


@pytest.fixture(scope="module")
def px(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A PolyScope X 10.12 robot (no dashboard: awaited on its banner, driven by its Robot API)."""
    with polyscope_x_robot(tmp_path_factory.mktemp("px"), "10.12.0", API_PORT) as host:
        yield host


def _api(host: str, method: str, path: str, body: object = None) -> tuple[int, object]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        f"http://{host}:{API_PORT}/universal-robots/robot-api{path}", data=data, method=method,
        headers={"Content-Type": "application/json"},
    )  # fmt: skip
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as exc:
        with exc:
            return exc.code, json.loads(exc.read() or b"null")


def test_polyscope_x_has_no_dashboard_server(px: str) -> None:
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((px, 29999), timeout=2).close()


def test_robot_api_openapi_and_state(px: str) -> None:
    status, doc = _api(px, "GET", "/openapi.json")
    assert status == 200 and doc["info"]["version"] == "3.1.4"  # type: ignore[index]
    assert _api(px, "GET", "/program/v1/loaded") == (200, {"name": "Default program"})
    assert _api(px, "GET", "/system/v1/controlmode") == (200, {"mode": "LOCAL"})
    assert _api(px, "GET", "/system/v1/operationalmode")[1] in ({"mode": "AUTOMATIC"},
                                                                {"mode": "MANUAL"})  # fmt: skip
    assert _api(px, "GET", "/robotstate/v1/safetymode") == (200, {"mode": "NORMAL"})


def test_robot_api_power_cycle(px: str) -> None:
    mode = lambda: _api(px, "GET", "/robotstate/v1/robotmode")[1]["mode"]  # type: ignore[index]  # noqa: E731
    assert _api(px, "PUT", "/robotstate/v1/state", {"action": "POWER_OFF"})[0] == 200
    assert until(lambda: mode() == "POWER_OFF"), "robot mode POWER_OFF"
    assert _api(px, "PUT", "/robotstate/v1/state", {"action": "POWER_ON"})[0] == 200
    assert until(lambda: mode() == "IDLE"), "robot mode IDLE"
    assert _api(px, "PUT", "/robotstate/v1/state", {"action": "BRAKE_RELEASE"})[0] == 200
    assert until(lambda: mode() == "RUNNING"), "robot mode RUNNING"
    assert _api(px, "PUT", "/robotstate/v1/state", {"action": "JUMP"})[0] == 400


def test_robot_api_programs_upload_load_play_and_download(px: str) -> None:
    urpx = {"program": {"programInformation": {"name": "wait here", "description": "",
                                               "createdDate": 1, "lastSavedDate": None,
                                               "lastModifiedDate": None, "programState": "FINAL"},
                        "urscript": {"script": "sleep(30)\n"}}}  # fmt: skip
    boundary = "xyzzy"
    body = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="p.urpx"\r\n'
        f"Content-Type: text/plain\r\n\r\n{json.dumps(urpx)}\r\n--{boundary}--\r\n"
    ).encode()
    req = urllib.request.Request(
        f"http://{px}:{API_PORT}/universal-robots/robot-api/programs/v1/", data=body, method="POST",
        headers={"Content-Type": f"multipart/form-data; boundary={boundary}"})  # fmt: skip
    with urllib.request.urlopen(req, timeout=10) as r:
        assert json.loads(r.read()) == {"programName": "wait here"}
    with pytest.raises(urllib.error.HTTPError) as again:
        urllib.request.urlopen(req, timeout=10)
    assert again.value.code == 400  # the name exists
    again.value.close()
    names = [p["name"] for p in _api(px, "GET", "/programs/v1/")[1]["programs"]]  # type: ignore[index]
    assert "wait here" in names
    assert _api(px, "GET", "/programs/v1/wait here".replace(" ", "%20"))[1] == urpx
    assert _api(px, "GET", "/programs/v1/nothing")[0] == 404
    _api(px, "PUT", "/robotstate/v1/state", {"action": "POWER_ON"})
    _api(px, "PUT", "/robotstate/v1/state", {"action": "BRAKE_RELEASE"})
    assert _api(px, "PUT", "/program/v1/loaded", {"name": "wait here"}) == (
        200,
        {"name": "wait here"},
    )
    state = lambda: _api(px, "GET", "/program/v1/state")[1]["state"]  # type: ignore[index]  # noqa: E731
    assert _api(px, "PUT", "/program/v1/state", {"action": "play"})[0] == 200
    assert until(lambda: state() == "PLAYING"), "program state PLAYING"
    assert _api(px, "PUT", "/program/v1/state", {"action": "pause"})[0] == 200
    assert until(lambda: state() == "PAUSED"), "program state PAUSED"
    assert _api(px, "PUT", "/program/v1/state", {"action": "resume"})[0] == 200
    assert until(lambda: state() == "PLAYING"), "program state PLAYING"
    assert _api(px, "PUT", "/program/v1/state", {"action": "stop"})[0] == 200
    assert until(lambda: state() == "STOPPED"), "program state STOPPED"


def test_ur_rtde_receives_from_polyscope_x(px: str) -> None:
    rtde_receive = pytest.importorskip("rtde_receive")
    rr = rtde_receive.RTDEReceiveInterface(px)
    try:
        assert len(rr.getActualQ()) == 6
        t0 = rr.getTimestamp()
        time.sleep(0.1)
        assert rr.getTimestamp() > t0
    finally:
        rr.disconnect()


def test_polyscope_x_primary_reports_10x(px: str) -> None:
    from rtde_emu.protocol import primary

    with socket.create_connection((px, 30001), timeout=5) as s:
        buf = b""
        while len(buf) < 60:
            buf += s.recv(4096)
    (msg, *_) = primary.decode_all(buf[: struct.unpack_from(">i", buf)[0]])
    assert isinstance(msg, primary.VersionMessage)
    assert (msg.major, msg.minor, msg.bugfix) == (10, 12, 0)
