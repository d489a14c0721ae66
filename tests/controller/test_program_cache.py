"""Large compiled programs are kept on disk and read back by the next emulator process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.program_cache import MIN_CHARS, cached_compile, flush
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.script import ScriptSyntaxError, compile_script

ROOT = Path(__file__).resolve().parents[2]


def _big_program(register_value: int) -> str:
    # a driver-sized program: many helper functions, the main one writes a register
    helpers = "".join(
        f"  def helper_{k}(a, b):\n    c = a * {k} + b\n    return c\n  end\n" for k in range(300)
    )
    main = f"  write_output_integer_register(0, helper_1({register_value}, 0))\n"
    text = f"def big():\n{helpers}{main}end\n"
    assert len(text) >= MIN_CHARS
    return text


def _runs(text: str) -> int:
    c = Controller(KinematicPlant())
    loaded = c.load_script(text)
    c.run_for(0.05)
    assert loaded.result(timeout=0) is None
    return c.snapshot().output_int_registers[0]


def _compile_in_new_process(text: str, cache: Path) -> str:
    """Compile ``text`` in a fresh interpreter (as a new emulator would); what it did."""
    code = (
        "import sys, rtde_emu.script.parser as p\n"
        "from rtde_emu.controller.programs import compile_cached\n"
        "compile_cached(sys.stdin.read(), (5, 23, 0, 0))\n"
        "print('parsed' if p._parser.cache_info().currsize else 'loaded')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        input=text,
        capture_output=True,
        text=True,
        timeout=120,
        env={"RTDE_EMU_CACHE": str(cache), "PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        check=True,
    )
    return out.stdout.strip()


def test_a_second_process_reads_the_compiled_program_instead_of_parsing(tmp_path: Path) -> None:
    text = _big_program(7)
    assert _compile_in_new_process(text, tmp_path) == "parsed"
    assert len(list(tmp_path.glob("*.program"))) == 1
    assert _compile_in_new_process(text, tmp_path) == "loaded"  # no parser was even built
    assert _compile_in_new_process(_big_program(8), tmp_path) == "parsed"  # other text


def test_a_program_read_back_runs_as_the_compiled_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RTDE_EMU_CACHE", str(tmp_path))
    text = _big_program(5)
    first = cached_compile(text, (5, 23, 0, 0), compile_script)
    assert flush()
    again = cached_compile(text, (5, 23, 0, 0), compile_script)  # from the file
    assert again == first and again is not first
    assert _runs(text) == 5


def test_a_broken_file_is_compiled_again_and_replaced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RTDE_EMU_CACHE", str(tmp_path))
    text = _big_program(3)
    good = cached_compile(text, None, compile_script)
    assert flush()
    (kept,) = tmp_path.glob("*.program")
    kept.write_bytes(kept.read_bytes()[:100])  # cut short
    assert cached_compile(text, None, compile_script) == good
    assert flush()
    assert cached_compile(text, None, compile_script) == good
    assert kept.stat().st_size > 1000


def test_compile_errors_and_versions_are_never_mixed_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RTDE_EMU_CACHE", str(tmp_path))
    text = _big_program(1).replace("write_output_integer_register(0,", "optimovel_unknown(0,")
    for _ in range(2):  # a program that does not compile is refused every time, kept never
        with pytest.raises(ScriptSyntaxError):
            cached_compile(text, None, compile_script)
    assert flush()
    assert list(tmp_path.glob("*.program")) == []
    # the same text compiled for two versions: two files (availability differs by version)
    ok = _big_program(2)
    cached_compile(ok, (5, 23, 0, 0), compile_script)
    cached_compile(ok, (3, 14, 3, 0), compile_script)
    assert flush()
    assert len(list(tmp_path.glob("*.program"))) == 2


def test_off_keeps_nothing_and_an_unwritable_folder_only_costs_the_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RTDE_EMU_CACHE", "off")
    text = _big_program(4)
    cached_compile(text, None, compile_script)
    assert flush()
    assert list(tmp_path.iterdir()) == []
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("RTDE_EMU_CACHE", str(blocker / "cache"))
    assert cached_compile(text, None, compile_script) == compile_script(text)
