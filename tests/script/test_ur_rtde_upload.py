"""The control script ur_rtde 1.6.5 uploads, captured at test time, compiles and runs.

The upload depends on the controller version the client reads from RTDE, so it is
captured at 5.23 (the emulator's own), at 5.11 and at CB3 3.14, and compiled for the version
it was made for (URScript by version: ``script/availability.py``). Nothing of it is stored.
"""

from __future__ import annotations

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.script import compile_script
from tests.script.capture import capture_control_script

pytestmark = pytest.mark.e2e


VERSIONS = {"5.23": (5, 23, 0, 0), "5.11": (5, 11, 0, 0), "3.14": (3, 14, 3, 0)}


@pytest.fixture(scope="module")
def uploads() -> dict[str, str]:
    out = {}
    for name, version in VERSIONS.items():
        scripts = capture_control_script(version)
        assert scripts, f"nothing was uploaded at {version}"
        out[name] = scripts[0]
    return out


@pytest.mark.parametrize("version", list(VERSIONS))
def test_upload_compiles_with_its_functions_and_threads(
    uploads: dict[str, str], version: str
) -> None:
    text = uploads[version]
    assert text.startswith("def rtde_control():")
    program = compile_script(text, VERSIONS[version])
    threads = [f for f in program.functions.values() if f.kind.value == "thread"]
    assert len(threads) == 8
    assert len(program.functions) - len(threads) >= 25


def test_upload_is_filtered_by_the_reported_version(uploads: dict[str, str]) -> None:
    assert "get_mass_matrix()" in uploads["5.23"]
    assert "get_mass_matrix()" not in uploads["5.11"]
    assert len(uploads["5.23"]) > len(uploads["5.11"]) + 5000
    assert "set_target_payload(" in uploads["5.11"]
    assert "set_target_payload(" not in uploads["3.14"]  # a CB3 has none


@pytest.mark.parametrize("version", list(VERSIONS))
def test_upload_runs_and_signals_ready(uploads: dict[str, str], version: str) -> None:
    c = Controller(KinematicPlant())
    c.software_version = VERSIONS[version]
    loaded = c.load_script(uploads[version])
    c.run_for(0.02)
    assert loaded.result(timeout=0) is None
    snap = c.snapshot()
    assert snap.runtime_state == 2
    assert snap.output_int_registers[0] == 1  # "ready" for the first command
    # the client's first command: setTcp through the registers (cmd 29, recipe 6)
    c.apply_rtde_inputs(
        {"input_int_register_0": 29, **{f"input_double_register_{i}": v
                                       for i, v in enumerate((0, 0, 0.1, 0, 0, 0))}}
    )  # fmt: skip
    c.run_for(0.02)
    assert c.snapshot().output_int_registers[0] == 2  # done
    assert c.snapshot().tcp_offset == (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
