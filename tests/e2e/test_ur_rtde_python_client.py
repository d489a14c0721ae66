"""UR's RTDE Python client against each generation: CB3 3.14, e-series 5.23, PolyScope X 10.12.

UR publishes this client as a repository (``UniversalRobots/RTDE_Python_Client_Library``),
not on PyPI, so it is opt-in: point ``UR_RTDE_PYTHON_CLIENT`` at a checkout of it (nothing of
it is stored here), e.g. ``UR_RTDE_PYTHON_CLIENT=/tmp/urrtde .venv/bin/python -m pytest
tests/e2e/test_ur_rtde_python_client.py``.
The client runs in its own process, as a user's program would: it asks the controller version,
sets up outputs at the generation's highest rate and one input register, starts, and reads.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.e2e.conftest import polyscope_x_robot, start_robot, stop_robot

CLIENT = os.environ.get("UR_RTDE_PYTHON_CLIENT", "")

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.timeout(180),
    pytest.mark.skipif(
        not (CLIENT and (Path(CLIENT) / "rtde" / "rtde.py").is_file()),
        reason="UR_RTDE_PYTHON_CLIENT is not a checkout of UR's RTDE Python client",
    ),
]

USER_PROGRAM = """
import json, sys, time
import rtde.rtde as rtde

host, hz = sys.argv[1], float(sys.argv[2])
con = rtde.RTDE(host, 30004)
con.connect()
out = {"version": list(con.get_controller_version())}
# a 5.26.0 field: the controller answers NOT_FOUND, which this client raises on
try:
    con.send_output_setup(["target_base_wrench"], ["VECTOR6D"], frequency=hz)
    out["newer_field"] = "accepted"
except ValueError as exc:
    out["newer_field"] = str(exc)
out["setup"] = con.send_output_setup(
    ["timestamp", "actual_q", "robot_mode", "output_int_register_0"],
    ["DOUBLE", "VECTOR6D", "INT32", "INT32"],
    frequency=hz,
)
inp = con.send_input_setup(["input_int_register_0"], ["INT32"])
out["start"] = con.send_start()
inp.input_int_register_0 = 41
con.send(inp)
stamps = []
while len(stamps) < 100:  # every package, in order (receive() would give the newest only)
    state = con.receive_buffered()
    if state is None:
        time.sleep(0.001)
        continue
    stamps.append(state.timestamp)
out["stamps"] = stamps
out["robot_mode"] = state.robot_mode
out["q"] = list(state.actual_q)
con.send_pause()
con.disconnect()
print(json.dumps(out))
"""

GENERATIONS = {
    "cb3-3.14.3": (("--robot", "ur5", "--polyscope-version", "3.14.3"), 125.0),
    "e-series-5.23.0": (("--robot", "ur5e",), 500.0),
    "polyscopex-10.12.0": ((), 500.0),
}  # fmt: skip


@pytest.fixture(scope="module", params=list(GENERATIONS))
def robot(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[tuple[str, str]]:
    name = request.param
    args, _ = GENERATIONS[name]
    log_dir = tmp_path_factory.mktemp(name)
    if name.startswith("polyscopex"):
        with polyscope_x_robot(log_dir, "10.12.0", 18081) as host:
            yield name, host
        return
    r = start_robot(log_dir, *args, "--no-camera")
    yield name, r.host
    stop_robot(r)


def _run_user_program(host: str, hz: float) -> dict[str, object]:
    done = subprocess.run(
        [sys.executable, "-c", USER_PROGRAM, host, str(hz)],
        env={**os.environ, "PYTHONPATH": CLIENT},
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_client_streams_at_the_generations_rate_with_its_version_and_catalogue(
    robot: tuple[str, str],
) -> None:
    name, host = robot
    _, hz = GENERATIONS[name]
    out = _run_user_program(host, hz)
    version = ".".join(str(n) for n in out["version"][:3])  # type: ignore[index]
    assert name.endswith(version)
    assert out["newer_field"] == "Unknown data type: NOT_FOUND"  # before 5.26.0
    assert out["setup"] is True and out["start"] is True
    stamps = out["stamps"]
    assert isinstance(stamps, list)
    steps = {round(b - a, 4) for a, b in zip(stamps, stamps[1:], strict=False)}
    assert steps == {round(1.0 / hz, 4)}  # every controller cycle, none skipped
    assert out["robot_mode"] in (3, 5, 7)  # power off, idle or running: a real robot mode
    assert len(out["q"]) == 6  # type: ignore[arg-type]
