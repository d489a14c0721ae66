"""Suite-wide collection rule for ``make test``'s two pytest-xdist workers.

Every test that runs a robot process and talks to it over its ports (marked ``e2e``, and the
fuzz and fault tests under ``tests/fuzz``), and the in-process tests that run a controller in
real time against real servers on loopback (Modbus, XML-RPC), runs one after the other in one
of two groups (``--dist loadgroup``: a group goes to one worker); the other in-process tests
share both workers.

* ``robots``: the real drivers and moving arms (ur_rtde waits 5 s for its script to start,
  urx 0.5 s for a read), the fault floods and the cells: at most one of them at a time, beside
  one in-process test or one ``robots-calm`` test.
* ``robots-calm`` (:data:`_CALM`): robots mostly at rest, asked over their own sockets with
  generous timeouts (dashboard, CLI, camera, fleets, the package, the plugin). A worker
  running one of them loads the machine no more than one running an in-process test does
  (the port fuzz does not qualify: its robot works flat out on the flood).

Without xdist the markers change nothing.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

_HERE = Path(__file__).parent

# compiled programs the suite's robots keep (controller/program_cache.py) go to a folder of
# the suite's own, not to the user's cache; the robot processes inherit the setting
os.environ.setdefault(
    "RTDE_EMU_CACHE", str(Path(tempfile.gettempdir()) / f"rtde-emu-test-cache-{os.getuid()}")
)
_FUZZ = _HERE / "fuzz"
# in-process, but in real time against servers on loopback: a robot's wall-clock waits
_REAL_TIME = {
    _HERE / "controller" / name
    for name in ("test_script_modbus.py", "test_script_corpus_net.py", "test_script_xmlrpc.py")
}


_CALM = {
    _HERE / "e2e" / name
    for name in (
        "test_dashboard_programs.py",
        "test_camera.py",
        "test_cli.py",
        "test_health.py",
        "test_reset.py",
    )
} | {_HERE / name for name in ("test_fleet.py", "test_packaging.py", "test_testing_plugin.py")}


_SLOW = os.environ.get("RTDE_EMU_SLOW") == "1"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("slow") is not None and not _SLOW:
            item.add_marker(pytest.mark.skip(reason="opt-in: RTDE_EMU_SLOW=1"))
        if item.get_closest_marker("xdist_group") is not None:
            continue
        if (
            item.get_closest_marker("e2e") is not None
            or _FUZZ in item.path.parents
            or item.path in _REAL_TIME
        ):
            group = "robots-calm" if item.path in _CALM else "robots"
            item.add_marker(pytest.mark.xdist_group(group))
