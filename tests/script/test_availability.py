"""URScript by software version: a builtin that came later is unknown to an older controller."""

from __future__ import annotations

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.script import ScriptSyntaxError, compile_script
from rtde_emu.script.availability import SCRIPT_SINCE
from rtde_emu.script.builtins import BUILTINS
from rtde_emu.state import MessageKind, RuntimeState
from rtde_emu.versions import Since, Version, e_series_equivalent

CB3_3_14 = (3, 14, 3, 0)
E_5_9 = (5, 9, 4, 0)
E_5_23 = (5, 23, 0, 0)
X_10_7 = (10, 7, 0, 0)
X_10_13 = (10, 13, 0, 0)


def _call(name: str) -> str:
    """A program calling ``name`` with its required arguments (numbers; the compiler checks
    only their count)."""
    required = [p.name for p in BUILTINS[name].params if p.required]
    return f"def prog():\n  {name}({', '.join('0' for _ in required)})\nend\n"


def _refusal(text: str, version: Version) -> ScriptSyntaxError:
    with pytest.raises(ScriptSyntaxError) as info:
        compile_script(text, version)
    return info.value


def test_every_row_names_a_builtin() -> None:
    assert set(SCRIPT_SINCE) <= set(BUILTINS)


def test_set_target_payload_is_unknown_on_cb3_and_before_5_10_at_its_line_and_column() -> None:
    text = "def prog():\n  set_payload(1.0)\n  set_target_payload(1.0, [0, 0, 0])\nend\n"
    for version in (CB3_3_14, E_5_9):
        err = _refusal(text, version)
        assert (err.message, err.line, err.column) == (
            "compile_error_name_not_found:set_target_payload:",
            3,
            3,
        )
    compile_script(text, (5, 10, 0, 0))
    compile_script(text, X_10_7)


def test_optimove_follows_the_5x_release_polyscope_x_tracks() -> None:
    text = "optimovej([0, -1.57, 0, -1.57, 0, 0], 0.3, 0.3)\n"
    assert _refusal(text, (5, 20, 0, 0)).message == "compile_error_name_not_found:optimovej:"
    compile_script(text, (5, 21, 0, 0))
    assert _refusal(text, X_10_7).message == "compile_error_name_not_found:optimovej:"
    compile_script(text, (10, 8, 0, 0))


def test_direct_torque_is_unknown_before_5_23_and_10_11() -> None:
    text = "direct_torque([0, 0, 0, 0, 0, 0])\n"
    for version in (CB3_3_14, (5, 22, 2, 0), (10, 10, 0, 0)):
        assert _refusal(text, version).message == "compile_error_name_not_found:direct_torque:"
    for version in (E_5_23, (10, 11, 0, 0), X_10_13):
        compile_script(text, version)


def test_a_cb3_release_may_have_a_function_before_the_e_series_release_that_brought_it() -> None:
    text = "ft_rtde_input_enable(True)\n"
    assert _refusal(text, (3, 14, 0, 0)).message.endswith(":ft_rtde_input_enable:")
    compile_script(text, (3, 14, 1, 0))
    assert _refusal(text, (5, 9, 0, 0)).message.endswith(":ft_rtde_input_enable:")
    compile_script(text, (5, 9, 1, 0))


def test_a_program_may_define_a_function_of_a_later_name_itself() -> None:
    text = "def prog():\n  def direct_torque(t):\n    textmsg(t)\n  end\n  direct_torque(1)\nend\n"
    compile_script(text, CB3_3_14)


def test_no_version_and_the_default_version_know_every_builtin() -> None:
    for name in SCRIPT_SINCE:
        compile_script(_call(name))
        compile_script(_call(name), E_5_23)


def _first(row: Since, generation: str) -> Version | None:
    if generation == "cb3":
        return row.cb3
    return row.e_series


@pytest.mark.parametrize("name", sorted(SCRIPT_SINCE))
@pytest.mark.parametrize("generation", ["cb3", "e-series"])
def test_each_row_compiles_from_its_first_release_and_not_before(
    name: str, generation: str
) -> None:
    row = SCRIPT_SINCE[name]
    first = _first(row, generation)
    newest_without = (3, 15, 8, 0) if generation == "cb3" else (5, 26, 0, 0)
    if first is None:
        assert _refusal(_call(name), newest_without).message.endswith(f":{name}:")
        return
    compile_script(_call(name), (*first, 0))
    major, minor, bugfix = first
    before = (major, minor, bugfix - 1, 0) if bugfix else (major, minor - 1, 99, 0)
    if before[1] >= 0 and (major, minor) != (5, 0):
        assert _refusal(_call(name), before).message.endswith(f":{name}:")


def test_polyscope_x_rows_follow_their_5x_release() -> None:
    for name, row in SCRIPT_SINCE.items():
        assert row.e_series is not None
        expected = e_series_equivalent(X_10_7) >= row.e_series
        try:
            compile_script(_call(name), X_10_7)
            compiled = True
        except ScriptSyntaxError:
            compiled = False
        assert compiled == expected, name


def test_a_cb3_controller_refuses_a_later_function_as_a_runtime_exception_with_line() -> None:
    c = Controller(KinematicPlant())
    c.software_version = CB3_3_14
    seq = c.last_message_seq
    text = "def prog():\n  textmsg(1)\n  optimovel(p[0, 0.3, 0.3, 0, 3.14, 0])\nend\n"
    reply = c.load_script(text)
    c.run_for(0.02)
    assert reply.result(timeout=0) == "compile_error_name_not_found:optimovel:"
    errors = [m for m in c.drain_messages(seq) if m.kind is MessageKind.RUNTIME_EXCEPTION]
    assert [(m.text, m.line, m.column) for m in errors] == [
        ("compile_error_name_not_found:optimovel:", 3, 3)
    ]
    assert c.snapshot().runtime_state is RuntimeState.STOPPED  # nothing runs
    c.software_version = E_5_23
    started = c.load_script("optimovel(p[0, 0.3, 0.3, 0, 3.14, 0])\n")
    c.run_for(0.02)
    assert started.result(timeout=0) is None
