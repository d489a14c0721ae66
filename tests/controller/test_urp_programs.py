"""PolyScope ``.urp`` programs loaded from the programs folder and run by the controller.

Every program here is written for these tests (PolyScope's XML vocabulary, our own content);
they run tick by tick on the kinematic plant, so each second of robot time costs little.
"""

from __future__ import annotations

import gzip
import html
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.external_control import parse_endpoint
from rtde_emu.controller.programs import ProgramInvalid, ProgramNotFound
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.physics.kinematics import fk_tcp
from rtde_emu.physics.robots import UR3E
from rtde_emu.state import MessageKind, RobotMessage, RuntimeState

# ---------------------------------------------------------------------- program builders


def chars(text: str) -> str:
    return "".join(f'<ExpressionChar character="{html.escape(c, quote=True)}"/>' for c in text)


def expr(text: str, tag: str = "expression") -> str:
    return f"<{tag}>{chars(text)}</{tag}>"


def script(line: str) -> str:
    return f'<Script type="Line">{expr(line)}</Script>'


def assign(var: str, value: str) -> str:
    return (
        f'<Assignment valueSource="Expression"><variable name="{var}" '
        f'prefersPersistentValue="false"/>{expr(value)}</Assignment>'
    )


def waypoint(q: list[float], name: str = "Waypoint_1", params: str = "") -> str:
    angles = ", ".join(repr(v) for v in q)
    return (
        f'<Waypoint type="Fixed" name="{name}" kinematicsFlags="4"><motionParameters {params}/>'
        f'<position><JointAngles angles="{angles}"/>'
        '<TCPOffset pose="0.0, 0.0, 0.0, 0.0, 0.0, 0.0"/></position>'
        '<BaseToFeature pose="0.0, 0.0, 0.0, 0.0, 0.0, 0.0"/></Waypoint>'
    )


def program(main: str, *, once: bool = True, before: str = "", after: str = "") -> str:
    seq = (
        f'<SpecialSequence type="BeforeStart"><children>{before}</children></SpecialSequence>'
        if before
        else ""
    )
    return (
        '<URProgram name="cell test" installation="default" directory="/programs">'
        '<kinematics status="NOT_INITIALIZED" validChecksum="false"/>'
        f"<children><InitVariablesNode/>{seq}"
        f'<MainProgram runOnlyOnce="{str(once).lower()}" InitVariablesNode="true">'
        f"<children>{main}</children></MainProgram>{after}</children></URProgram>"
    )


Q1 = [0.3, -1.4, 1.4, -1.5708, -1.5708, 0.0]
Q2 = [0.6, -1.2, 1.2, -1.5708, -1.5708, 0.2]


# ---------------------------------------------------------------------- running them


def controller(folder: Path) -> Controller:
    return Controller(KinematicPlant(), programs_dir=folder)  # type: ignore[arg-type]


def write(folder: Path, name: str, xml: str, *, compress: bool = True) -> None:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(gzip.compress(xml.encode()) if compress else xml.encode())


def load(c: Controller, name: str) -> None:
    fut = c.load_program(name)
    c.tick()
    fut.result(timeout=0)


def play(c: Controller, seconds: float = 10.0) -> list[RobotMessage]:
    """Play the loaded program and tick until it stops (bounded); its messages."""
    seq = c.last_message_seq
    fut = c.play_program()
    deadline = time.monotonic() + 10  # an External Control fetch runs on its own thread
    while not fut.done() and time.monotonic() < deadline:
        c.tick()
        time.sleep(0.0005)
    assert fut.result(timeout=0) is True
    for _ in range(int(seconds * 500)):
        c.tick()
        if c.snapshot().runtime_state is RuntimeState.STOPPED:
            break
    return c.drain_messages(seq)


def texts(msgs: list[RobotMessage], kind: MessageKind = MessageKind.TEXT) -> list[str]:
    return [m.text for m in msgs if m.kind is kind]


def run(
    tmp_path: Path, xml: str, seconds: float = 10.0, **kw: bool
) -> tuple[Controller, list[RobotMessage]]:
    write(tmp_path, "p.urp", xml, **kw)
    c = controller(tmp_path)
    load(c, "p.urp")
    return c, play(c, seconds)


# ---------------------------------------------------------------------- file forms and lookup


@pytest.mark.parametrize("compress", [True, False], ids=["gzip", "plain-xml"])
def test_a_program_runs_from_gzip_and_from_plain_xml(tmp_path: Path, compress: bool) -> None:
    c, msgs = run(tmp_path, program(script('textmsg("hello from urp")')), compress=compress)
    assert texts(msgs) == ["hello from urp"]
    keys = [m.title for m in msgs if m.kind is MessageKind.KEY]
    assert keys == ["PROGRAM_XXX_STARTED", "PROGRAM_XXX_STOPPED"]
    assert [m.text for m in msgs if m.kind is MessageKind.KEY] == ["cell_test", "cell_test"]


def test_ursim_absolute_paths_and_sub_folders_map_into_the_programs_folder(tmp_path: Path) -> None:
    write(tmp_path, "cell/pick.urp", program(script('textmsg("pick")')))
    c = controller(tmp_path)
    load(c, "/ursim/programs/cell/pick.urp")
    assert c.loaded_program is not None
    assert c.loaded_program.path == "/ursim/programs/cell/pick.urp"
    assert c.loaded_program.file_name == "pick.urp"
    assert texts(play(c)) == ["pick"]
    load(c, "cell/pick.urp")
    load(c, "/programs/cell/pick.urp")


def test_files_outside_the_programs_folder_are_refused(tmp_path: Path) -> None:
    inside = tmp_path / "programs"
    inside.mkdir()
    write(tmp_path, "secret.urp", program(script('textmsg("outside")')))
    (inside / "link.urp").symlink_to(tmp_path / "secret.urp")
    c = controller(inside)
    for name in (
        "../secret.urp",
        str(tmp_path / "secret.urp"),
        "link.urp",
        "/ursim/programs/../secret.urp",
    ):
        with pytest.raises(ProgramNotFound):
            c.load_program(name)


def test_a_urp_name_without_a_urp_file_runs_the_script_of_the_same_stem(tmp_path: Path) -> None:
    (tmp_path / "legacy.script").write_text('def legacy():\n  textmsg("script")\nend\n')
    c = controller(tmp_path)
    load(c, "legacy.urp")
    assert texts(play(c)) == ["script"]


# ---------------------------------------------------------------------- node kinds


def test_init_variables_before_start_and_a_looping_main_program(tmp_path: Path) -> None:
    init = (
        '<variable name="count" prefersPersistentValue="false">'
        f"{expr('10', 'initializeExpression')}</variable>"
    )
    main = (
        assign("count", "count + 1")
        + script('textmsg("count=", count)')
        + f'<If type="If" checkContinuously="false">{expr("count ≥ 13")}'
        "<children><Halt/></children></If>" + '<Wait type="Sleep"><waitTime>0.05</waitTime></Wait>'
    )
    xml = program(main, once=False, before=script('textmsg("before start")')).replace(
        "<InitVariablesNode/>",
        f"<InitVariablesNode><children>{init}</children></InitVariablesNode>",
    )
    _, msgs = run(tmp_path, xml)
    assert texts(msgs) == ["before start", "count=11", "count=12", "count=13"]


def test_if_elseif_else_with_polyscope_comparison_characters(tmp_path: Path) -> None:
    def branch(kind: str, cond: str, out: int) -> str:
        e = expr(cond) if cond else "<expression/>"
        return (
            f'<If type="{kind}" checkContinuously="false">{e}<children>'
            f'<Set type="DigitalOutput"><pin referencedName="digital_out[{out}]"/>'
            "<digitalValue>1</digitalValue></Set></children></If>"
        )

    chain = (
        branch("If", "x ≟ 1", 0)
        + branch("ElseIf", "x ≤ 2 and x ≠ 0", 1)
        + branch("ElseIf", "x ≥ 3", 2)
        + branch("Else", "", 3)
    )
    for x, bit in ((1, 0), (2, 1), (7, 2), (0, 3)):
        c, _ = run(tmp_path, program(assign("x", str(x)) + chain))
        assert c.snapshot().actual_digital_output_bits == 1 << bit, x


def test_loops_counting_while_and_forever(tmp_path: Path) -> None:
    main = (
        '<Loop type="Counting" count="3"><loopVariable name="Loop_1"/><children>'
        + script('textmsg("count ", Loop_1)')
        + "</children></Loop>"
        + assign("n", "0")
        + f'<Loop type="While" checkContinuously="false">{expr("n < 2")}<children>'
        + assign("n", "n + 1")
        + script('textmsg("while ", n)')
        + "</children></Loop>"
        + '<Loop type="Forever"><children>'
        + script('textmsg("forever")')
        + "<Halt/></children></Loop>"
        + script('textmsg("never")')
    )
    _, msgs = run(tmp_path, program(main))
    assert texts(msgs) == ["count 0", "count 1", "count 2", "while 1", "while 2", "forever"]


def test_move_j_l_and_p_reach_their_waypoints(tmp_path: Path) -> None:
    main = (
        '<Move motionType="MoveJ" speed="2.5" acceleration="8.0" '
        'useActiveTCP="true" positionType="JointAngles"><feature referencedName="Base"/><children>'
        + waypoint(Q1, params='blendRadius="0.01"')
        + waypoint(Q2, "Waypoint_2")
        + "</children></Move>"
        + '<Move motionType="MoveL" speed="0.25" acceleration="1.2" useActiveTCP="true"><children>'
        + waypoint(Q1, "Waypoint_3", params='cartesianSpeed="0.1"')
        + "</children></Move>"
        + script("textmsg(get_actual_joint_positions())")
        + '<Move motionType="MoveP" speed="0.5" acceleration="3.0" blendRadius="0.0"><children>'
        + waypoint(Q2, "Waypoint_4")
        + "</children></Move>"
    )
    c, msgs = run(tmp_path, program(main), seconds=30)
    assert not texts(msgs, MessageKind.RUNTIME_EXCEPTION)
    after_movel = [float(v) for v in texts(msgs)[0].strip("[]").split(",")]
    np.testing.assert_allclose(after_movel, Q1, atol=2e-3)
    np.testing.assert_allclose(c.snapshot().actual_q, Q2, atol=2e-3)
    pose = fk_tcp(UR3E, np.array(Q2), (0.0,) * 6)
    np.testing.assert_allclose(c.snapshot().actual_TCP_pose[:3], pose[:3], atol=1e-3)


def test_set_digital_analog_and_tool_outputs(tmp_path: Path) -> None:
    def set_d(pin: str, v: int) -> str:
        return (
            f'<Set type="DigitalOutput"><pin referencedName="{pin}"/>'
            f"<digitalValue>{v}</digitalValue></Set>"
        )

    main = (
        set_d("digital_out[2]", 1)
        + set_d("tool_out[1]", 1)
        + set_d("configurable_out[0]", 1)
        + '<Set type="AnalogOutput"><pin referencedName="analog_out[0]"/>'
        "<analogValue>12.0</analogValue></Set>"
    )
    c, _ = run(tmp_path, program(main))
    s = c.snapshot()
    assert s.actual_digital_output_bits == (1 << 2) | (1 << 17) | (1 << 8)
    assert s.standard_analog_output0 == pytest.approx(0.012)  # 12 mA


def test_waits_for_a_digital_input_and_for_an_expression(tmp_path: Path) -> None:
    main = (
        '<Wait type="DigitalInput"><pin referencedName="digital_in[2]"/>'
        "<digitalValue>1</digitalValue></Wait>"
        + script('textmsg("input high")')
        + f'<Wait type="Condition">{expr("read_input_boolean_register(64) ≟ True")}</Wait>'
        + script('textmsg("register set")')
    )
    write(tmp_path, "w.urp", program(main))
    c = controller(tmp_path)
    load(c, "w.urp")
    seq = c.last_message_seq
    c.play_program()
    c.run_for(0.5)
    assert texts(c.drain_messages(seq)) == []
    c.registers.digital_in |= 1 << 2  # the wire on DI2 closes
    c.run_for(0.1)
    assert texts(c.drain_messages(seq)) == ["input high"]
    c.apply_rtde_inputs({"input_bit_register_64": True})
    c.run_for(0.1)
    assert texts(c.drain_messages(seq)) == ["input high", "register set"]
    assert c.snapshot().runtime_state is RuntimeState.STOPPED


def test_popup_comment_folder_and_halt(tmp_path: Path) -> None:
    main = (
        '<Comment comment="pick the part"/>'
        '<Folder name="Approach" keepHidden="false"><children>'
        + script('textmsg("in folder")')
        + "<Placeholder/></children></Folder>"
        '<SuppressedNode><suppressedNode class="Popup"/></SuppressedNode>'
        '<Popup type="Warning" haltProgram="true" message="Check the gripper" inputType="Text"/>'
        + script('textmsg("after halt")')
    )
    _, msgs = run(tmp_path, program(main))
    assert texts(msgs) == ["in folder"]
    popups = [m for m in msgs if m.kind is MessageKind.POPUP]
    assert [(m.text, m.title, m.level) for m in popups] == [("Check the gripper", "Warning", 2)]


def test_subprograms_and_a_thread(tmp_path: Path) -> None:
    sub = (
        '<SubProgram name="Greet" keepHidden="false" keepSynchronizedWithDisk="false"><children>'
        + script('textmsg("greet ", ticks > 0)')
        + "</children></SubProgram>"
    )
    thread = (
        '<Thread name="Counter" runOnlyOnce="false"><children>'
        + assign("ticks", "ticks + 1")
        + script("sync()")
        + "</children></Thread>"
    )
    main = (
        '<CallSubProgram><subprogram reference="../../../../SubProgram"/></CallSubProgram>'
        '<Wait type="Sleep"><waitTime>0.1</waitTime></Wait>'
        '<CallSubProgram><subprogram reference="../../CallSubProgram/subprogram"/></CallSubProgram>'
    )
    xml = program(main, before=assign("ticks", "0"), after=sub + thread)
    _, msgs = run(tmp_path, xml)
    assert texts(msgs) == ["greet False", "greet True"]


def test_a_played_program_starts_with_the_installations_tcp_and_payload(tmp_path: Path) -> None:
    # PolyScope's translation of a program begins with the installation's set_tcp and
    # set_payload; a TCP a script sent earlier is gone when a program from the folder plays
    write(tmp_path, "p.urp", program(script("textmsg(to_str(get_tcp_offset()))")))
    c = controller(tmp_path)
    stray = "set_tcp(p[0.1, 0.2, 0.3, 0.4, 0.5, 0.6])\nset_payload(2.5, [0, 0, 0.1])\n"
    assert c.load_script(stray) is not None
    c.run_for(0.1)
    assert c.snapshot().tcp_offset == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    load(c, "p.urp")
    msgs = play(c)
    assert texts(msgs) == ["p[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"]
    assert c.snapshot().tcp_offset == pytest.approx([0.0] * 6)
    assert c.snapshot().payload == pytest.approx(0.0)
    # a script sent to the robot has no such header: it keeps the TCP the last one set
    assert c.load_script(stray) is not None
    c.run_for(0.1)
    assert c.load_script("textmsg(to_str(get_tcp_offset()))\n") is not None
    c.run_for(0.1)
    assert c.snapshot().tcp_offset == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])


def test_script_file_nodes_use_the_cached_copy_or_the_file_in_the_folder(tmp_path: Path) -> None:
    (tmp_path / "helper.script").write_text('textmsg("from file")\n')
    main = (
        '<Script type="File"><file>/programs/helper.script</file>'
        "<cachedContents>textmsg(&quot;cached 1&quot;)\ntextmsg(&quot;cached 2&quot;)"
        "</cachedContents></Script>"
        '<Script type="File"><file>/ursim/programs/helper.script</file></Script>'
    )
    _, msgs = run(tmp_path, program(main))
    assert texts(msgs) == ["cached 1", "cached 2", "from file"]


def test_a_continuously_checked_if_is_abandoned_when_its_condition_turns_false(
    tmp_path: Path,
) -> None:
    main = (
        assign("go", "True")
        + f'<If type="If" checkContinuously="true">{expr("go")}<children>'
        + script('textmsg("body starts")')
        + '<Wait type="Sleep"><waitTime>5</waitTime></Wait>'
        + script('textmsg("body ends")')
        + "</children></If>"
        + script('textmsg("after if")')
    )
    thread = (
        '<Thread name="Stopper" runOnlyOnce="true"><children>'
        '<Wait type="Sleep"><waitTime>0.2</waitTime></Wait>'
        + assign("go", "False")
        + "</children></Thread>"
    )
    c, msgs = run(tmp_path, program(main, after=thread), seconds=3)
    assert texts(msgs) == ["body starts", "after if"]
    assert c.time_s < 2.0


# ---------------------------------------------------------------------- errors


def _load_error(tmp_path: Path, data: bytes) -> str:
    (tmp_path / "bad.urp").write_bytes(data)
    c = controller(tmp_path)
    with pytest.raises(ProgramInvalid) as info:
        c.load_program("bad.urp")
    return str(info.value)


def test_an_unknown_node_fails_the_load_naming_the_node_and_its_position(tmp_path: Path) -> None:
    xml = program(script("sync()") + "\n<Teleport destination='moon'/>")
    msg = _load_error(tmp_path, gzip.compress(xml.encode()))
    assert msg == "unknown node: node 'Teleport' at line 2, column 1"


def test_an_unknown_urcap_node_is_refused(tmp_path: Path) -> None:
    xml = program('<Contributed strategyClass="com.example.Vacuum"><dataModel/></Contributed>')
    msg = _load_error(tmp_path, xml.encode())
    assert "unknown URCap node" in msg and "com.example.Vacuum" in msg


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"<URProgram><children>", "not well-formed XML"),
        (b"\x1f\x8b\x08\x00garbage", "not a valid gzip file"),
        (b"<Program/>", "the root element is Program"),
        (b'<!DOCTYPE x [<!ENTITY a "aaaa">]><URProgram/>', "DOCTYPE is not allowed"),
        (b"\xff\xfe<URProgram/>", "not UTF-8"),
        (program('<Wait type="Undefined"/>').encode(), "unknown or undefined wait"),
        (program('<Move motionType="MoveJ"><children><Waypoint type="Fixed" name="w" '
                 'kinematicsFlags="-1"><motionParameters/></Waypoint></children></Move>').encode(),
         "has not been taught"),
        (program(script("movej(")).encode(), "syntax_error_on_line"),
    ],
    ids=["truncated-xml", "bad-gzip", "not-urprogram", "doctype", "not-utf8", "undefined-wait",
         "untaught-waypoint", "script-syntax-error"],
)  # fmt: skip
def test_bad_files_fail_the_load_with_the_reason(tmp_path: Path, data: bytes, reason: str) -> None:
    assert reason in _load_error(tmp_path, data)


def test_the_source_map_leads_from_a_runtime_error_back_to_its_node(tmp_path: Path) -> None:
    from rtde_emu.script.urp import translate

    xml = program(script('textmsg("a")') + '<Wait type="Sleep"><waitTime>0.1</waitTime></Wait>'
                  + script("x = [1, 2][5]"))  # fmt: skip
    urp = translate(xml)
    _, msgs = run(tmp_path, xml)
    (err,) = [m for m in msgs if m.kind is MessageKind.RUNTIME_EXCEPTION]
    assert urp.node_at(err.line) == "children/MainProgram/children/Script[2]"
    wait_line = urp.line_of("children/MainProgram/children/Wait")
    assert wait_line is not None and "sleep(0.1)" in urp.script.split("\n")[wait_line - 1]


# ---------------------------------------------------------------------- External Control


EC_NODE = (
    '<Contributed strategyClass="com.fzi.externalcontrol.ExternalControlNode" '
    'strategyProgramNodeType="External Control"><dataModel/></Contributed>'
)

DRIVER_SCRIPT = """# HEADER_BEGIN
global greeting = "driver header"
def report(x):
  textmsg(x)
end
# HEADER_END
report(greeting)
textmsg("control loop")
"""


@pytest.fixture
def driver() -> Iterator[tuple[int, list[bytes]]]:
    """A stand-in for the driver's ScriptSender: answers ``request_program`` and keeps the
    connection open, as the real one does."""
    srv = socket.create_server(("127.0.0.1", 0))
    requests: list[bytes] = []
    stop = threading.Event()

    def serve() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except TimeoutError:
                continue
            with conn:
                conn.settimeout(2)
                requests.append(conn.recv(100))
                conn.sendall(DRIVER_SCRIPT.encode() + b"\n")
                stop.wait(1.0)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield srv.getsockname()[1], requests
    stop.set()
    t.join(2)
    srv.close()


def test_external_control_node_runs_the_script_the_driver_serves(
    tmp_path: Path, driver: tuple[int, list[bytes]]
) -> None:
    port, requests = driver
    write(tmp_path, "external_control.urp", program(script('textmsg("before")') + EC_NODE))
    c = controller(tmp_path)
    c.external_control = ("127.0.0.1", port)
    load(c, "external_control.urp")
    msgs = play(c)
    assert requests == [b"request_program\n"]
    assert texts(msgs) == ["before", "driver header", "control loop"]
    # played again, it asks again
    assert texts(play(c)) == ["before", "driver header", "control loop"]
    assert len(requests) == 2


def test_external_control_without_a_driver_runs_the_urcaps_error_popup(tmp_path: Path) -> None:
    probe = socket.create_server(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    write(tmp_path, "ec.urp", program(EC_NODE))
    c = controller(tmp_path)
    c.external_control = ("127.0.0.1", port)
    load(c, "ec.urp")
    msgs = play(c)
    (popup,) = [m for m in msgs if m.kind is MessageKind.POPUP]
    assert popup.title == "Receive program failed"
    assert f"127.0.0.1:{port} could not be established" in popup.text


@pytest.mark.parametrize(
    ("text", "want"),
    [("127.0.0.1:50002", ("127.0.0.1", 50002)), ("localhost:6000", ("127.0.0.1", 6000)),
     ("[::1]:50002", ("::1", 50002)), ("127.0.0.42:1", ("127.0.0.42", 1))],
    ids=["default", "localhost", "ipv6", "other-loopback"],
)  # fmt: skip
def test_external_control_endpoints(text: str, want: tuple[str, int]) -> None:
    assert parse_endpoint(text) == want


@pytest.mark.parametrize(
    "text", ["10.0.0.5:50002", "example.org:50002", "127.0.0.1", "127.0.0.1:0", "127.0.0.1:x"],
    ids=["private-range", "name", "no-port", "port-0", "port-nan"],
)  # fmt: skip
def test_external_control_refuses_non_loopback_and_malformed_endpoints(text: str) -> None:
    with pytest.raises(ValueError):
        parse_endpoint(text)


def test_stop_while_the_driver_script_is_on_its_way_cancels_the_play(tmp_path: Path) -> None:
    srv = socket.create_server(("127.0.0.1", 0))
    release = threading.Event()

    def slow_driver() -> None:
        conn, _ = srv.accept()
        with conn:
            conn.recv(100)
            release.wait(5)
            conn.sendall(b'textmsg("too late")\n')

    t = threading.Thread(target=slow_driver, daemon=True)
    t.start()
    write(tmp_path, "ec.urp", program(EC_NODE))
    c = controller(tmp_path)
    c.external_control = ("127.0.0.1", srv.getsockname()[1])
    load(c, "ec.urp")
    seq = c.last_message_seq
    fut = c.play_program()
    c.tick()
    c.stop_program()
    c.tick()
    release.set()
    deadline = time.monotonic() + 10  # the fetch runs on its own thread: bounded wait
    while not fut.done() and time.monotonic() < deadline:
        c.tick()
        time.sleep(0.001)
    assert fut.result(timeout=0) is False
    c.run_for(0.1)
    assert not [m for m in c.drain_messages(seq) if m.kind in (MessageKind.KEY, MessageKind.TEXT)]
    t.join(2)
    srv.close()
