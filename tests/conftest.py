"""Suite-wide collection rule for ``make test``'s two pytest-xdist workers.

Every test that runs a robot process and talks to it over its ports (marked ``e2e``, and the
fuzz and fault tests under ``tests/fuzz``), and the in-process tests that run a controller in
real time against real servers on loopback (Modbus, XML-RPC), go to one worker, one after the
other (``--dist loadgroup``); the other in-process tests share both workers. Two robots
moving at once beside a second worker's tests leave a 2-core machine too little for the real
clients' own timeouts (ur_rtde waits 5 s for its script to start, urx 0.5 s for a read); one
robot at a time beside in-process tests does not. Without xdist the marker changes nothing.
"""

from __future__ import annotations

from pathlib import Path

import pytest

_HERE = Path(__file__).parent
_FUZZ = _HERE / "fuzz"
# in-process, but in real time against servers on loopback: a robot's wall-clock waits
_REAL_TIME = {
    _HERE / "controller" / name
    for name in ("test_script_modbus.py", "test_script_corpus_net.py", "test_script_xmlrpc.py")
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        if (
            item.get_closest_marker("e2e") is not None
            or _FUZZ in item.path.parents
            or item.path in _REAL_TIME
        ):
            item.add_marker(pytest.mark.xdist_group("robots"))
