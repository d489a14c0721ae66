"""Primary/secondary codec: captured controller bytes, the sub-package table, round trips.

Provenance of the byte fixtures: ur_client_library (UniversalRobots, Apache-2.0)
``tests/test_primary_parser.cpp`` @ c5d1e26c -- ``ROBOT_STATE`` (the first robot state a UR5e
URSim 5.8 sent), ``VERSION_MESSAGE`` (URSim 5.24), ``KEY_MESSAGE``, ``SAFETY_MODE_MESSAGE`` and
``RUNTIME_EXCEPTION_MESSAGE`` (cut to its 57-byte declared size). Written here as hex.
"""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtde_emu.physics.robots import UR3E
from rtde_emu.protocol import primary as p
from rtde_emu.protocol.errors import ProtocolError
from rtde_emu.state import (
    MessageKind,
    RobotMessage,
    RobotMode,
    RobotState,
    RobotStatusBit,
    RuntimeState,
    SafetyMode,
)

VERSION_524 = bytes.fromhex(
    "00000037140000000000000000fe03095552436f6e74726f6c0518000000000000000030342d31302d3230"
    "32352c2030303a32353a3333"
)
KEY_STARTED = bytes.fromhex(
    "00000032140000000000000000fe0700000000000000001350524f4752414d5f5858585f53544152544544"
    "746578746d7367"
)
RUNTIME_EXCEPTION = bytes.fromhex(
    "00000039140000000000000000fd0a0000000300000001636f6d70696c655f6572726f725f6e616d655f6e"
    "6f745f666f756e643a7478746d73"
)
SAFETY_PROTECTIVE = bytes.fromhex(
    "00000020140000000000000000fd050000000000000000030000000000000001"
)
URSIM_58_STATE_HEX = (
    "0000056a100000002f0000000005f87d17400101010000000007003fef0a3d70a3d70a00000000000000003f"
    "f000000000000000000000fb01bff99c779a6b50b0bff99c779a6b50b00000000000000000a3a87938000000"
    "0041cc000000000000fdbffba2339c0ebee0bffba2339c0ebee000000000000000004009065a0000000041c8"
    "000000000000fdc0019fbe76c8b438c0019fbe76c8b43800000000000000003fbf0ff70000000041c4000000"
    "000000fdbfe9db22d0e56040bfe9db22d0e5604000000000000000003e6ebbe20000000041c0000000000000"
    "fd3ff9858793dd97f63ff9858793dd97f600000000000000003ae605690000000041bc000000000000fdbf9f"
    "be76c8b43900bf9fbe76c8b439000000000000000000000000000000000041bc000000000000fd0000006504"
    "bfc26d90a01de777bfdbe132f6a866443fc9dc1eb00331e6bf5402c0f8e6e6794008ee226378fae03fa3e9a4"
    "237a7b0a00000000000000000000000000000000000000000000000000000000000000000000000000000000"
    "0000000000000000000000e105ffffffffffffffffffffffffffffffffffffffffffffffff00000000000000"
    "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000"
    "0000000000bfdb333333333333bfd919ce075f6fd20000000000000000000000000000000000000000000000"
    "003fc4cccccccccccd000000000000000000000000000000003fc10ff9724745393fb985f06f6944673fb97f"
    "62b6ae7d563ff921fb54524550000000000000000000000000000000003ff921fb54524550bff921fb545245"
    "5000000000000000000000000000000035090000000000000000000000000000000000000000000000000000"
    "000000000000000000000000000000000000000000000000004b030000000000000000010100000000000000"
    "00000000000000000000003f70624de00000003f70624de000000041c0000042400000000000000000000001"
    "000057f4285b0101010000002502010100000000000000000000000000000000000000000000000000000000"
    "00fd000001bd06c0195799282c2f6340195799282c2f63c0195799282c2f6340195799282c2f63c019579928"
    "2c2f6340195799282c2f63c0195799282c2f6340195799282c2f63c0195799282c2f6340195799282c2f63c0"
    "195799282c2f6340195799282c2f63400abb94edddc6b14044000000000000400abb94edddc6b14044000000"
    "000000400abb94edddc6b14044000000000000400abb94edddc6b14044000000000000400abb94edddc6b140"
    "44000000000000400abb94edddc6b140440000000000003ff0c152382d73653ff657184ae744873fd0000000"
    "0000003ff33333333333333fd00000000000000000000000000000bfdb333333333333bfd919ce075f6fd200"
    "00000000000000000000000000000000000000000000003fc4cccccccccccd00000000000000000000000000"
    "0000003fc10ff9724745393fb985f06f6944673fb97f62b6ae7d563ff921fb54524550000000000000000000"
    "000000000000003ff921fb54524550bff921fb54524550000000000000000000000000000000000000000000"
    "0000000000000000000000000000000000000000000000000000000000000000000000000000060000000400"
    "000001000000030000003d070000000000000000000000000000000000000000000000000000000000000000"
    "000000000000000000000000000000003f6cf5ac1db9a1080000000908000100010000002b0a57f4285b0101"
    "bfb84dc2849fedcfbfb0379ed087ba973fe2a25b78c39f6c3fc0a3d70a3d70a40000001a0b000001c2000000"
    "0000000000013fc0000040600000000000080c000101"
)
URSIM_58_STATE = bytes.fromhex("".join(URSIM_58_STATE_HEX))

UR3E_INFO = p.RobotInfo(dh_a=UR3E.dh_a, dh_d=UR3E.dh_d, dh_alpha=UR3E.dh_alpha)


def feed_whole(data: bytes) -> list[p.PrimaryMessage]:
    return p.decode_all(data)


def feed_bytewise(data: bytes) -> list[p.PrimaryMessage]:
    parser = p.PrimaryParser()
    out: list[p.PrimaryMessage] = []
    for i in range(len(data)):
        parser.receive_data(data[i : i + 1])
        while (ev := parser.next_event()) is not p.NEED_DATA:
            out.append(ev)  # type: ignore[arg-type]
    return out


FEEDS = [pytest.param(feed_whole, id="whole"), pytest.param(feed_bytewise, id="bytewise")]


@pytest.mark.parametrize("feed", FEEDS)
def test_ursim_first_state_decodes_into_its_13_sub_packages_and_reencodes_identically(
    feed: object,
) -> None:
    (msg,) = feed(URSIM_58_STATE + b"\x00\x00\x05")  # type: ignore[operator]
    assert isinstance(msg, p.RobotStateMessage)
    assert [pk.type for pk in msg.packages] == [0, 1, 4, 5, 9, 3, 2, 6, 7, 8, 10, 11, 12]
    assert all(pk.extra == b"" for pk in msg.packages)
    assert all(len(pk.encode()) == p.PACKAGE_SIZES[pk.type] for pk in msg.packages)
    mode = msg.package(p.PackageType.ROBOT_MODE_DATA)
    assert mode is not None and mode["robotMode"] == RobotMode.RUNNING
    assert mode["targetSpeedFraction"] == pytest.approx(0.97)
    kin = msg.package(p.PackageType.KINEMATICS_INFO)
    assert (
        kin is not None
        and kin["DHa[1]"] == pytest.approx(-0.425)
        and kin["checksum[0]"] == 0xFFFFFFFF
    )
    conf = msg.package(p.PackageType.CONFIGURATION_DATA)
    assert conf is not None and (conf["masterboardVersion"], conf["robotType"]) == (6, 1)
    assert p.encode(msg) == URSIM_58_STATE


def test_masterboard_data_with_the_euromap67_block_decodes_and_reencodes_identically() -> None:
    # URSim's 75-byte MasterboardData with euromap67InterfaceInstalled (the int8 at payload
    # offset 62) set to 1 and the block it announces behind it: uint32 inputs, uint32 outputs,
    # float 24 V, float current; 91 bytes in all
    (state,) = feed_whole(URSIM_58_STATE)
    board = state.package(p.PackageType.MASTERBOARD_DATA)  # type: ignore[union-attr]
    assert board is not None
    payload = board.encode()[5:]
    assert len(payload) == 70 and payload[62] == 0
    block = struct.pack(">IIff", 0b101, 0b11, 24.0, 0.5)
    sub = struct.pack(">iB", 91, 3) + payload[:62] + b"\x01" + block + payload[63:]
    raw = struct.pack(">iB", 5 + len(sub), 16) + sub
    for feed in (feed_whole, feed_bytewise):
        (msg,) = feed(raw)
        assert isinstance(msg, p.RobotStateMessage)
        (mb,) = msg.packages
        assert mb.extra == b"" and mb["euromap67InterfaceInstalled"] == 1
        assert (mb["euromapInputBits"], mb["euromapOutputBits"]) == (0b101, 0b11)
        assert (mb["euromapVoltage24V"], mb["euromapCurrent"]) == (24.0, 0.5)
        assert mb["safetyMode"] == board["safetyMode"]
        assert mb["reserved1"] == board["reserved1"]
        assert p.encode(msg) == raw


@pytest.mark.parametrize("feed", FEEDS)
@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        pytest.param(
            VERSION_524,
            p.VersionMessage(
                major=5, minor=24, bugfix=0, build=0, build_date="04-10-2025, 00:25:33"
            ),
            id="version",
        ),
        pytest.param(
            KEY_STARTED, p.KeyMessage(title="PROGRAM_XXX_STARTED", text="textmsg"), id="key"
        ),
        pytest.param(
            RUNTIME_EXCEPTION,
            p.RuntimeExceptionMessage(line=3, column=1, text="compile_error_name_not_found:txtms"),
            id="runtime-exception",
        ),
        pytest.param(
            SAFETY_PROTECTIVE,
            p.SafetyModeMessage(safety_mode=SafetyMode.PROTECTIVE_STOP, report_data=1),
            id="safety-mode",
        ),
    ],
)
def test_captured_robot_messages_decode_and_reencode(
    feed: object, raw: bytes, expected: p.PrimaryMessage
) -> None:
    msgs = feed(raw + raw[:7])  # type: ignore[operator]
    assert msgs == [expected]
    assert p.encode(expected) == raw


@pytest.mark.parametrize(
    "msg",
    [
        pytest.param(p.TextMessage(timestamp=1000, text="hello wörld"), id="text"),
        pytest.param(
            p.PopupMessage(title="Note", text="Box", warning=True, blocking=True), id="popup"
        ),
        pytest.param(
            p.ErrorCodeMessage(code=210, report_level=p.ReportLevel.WARNING, text="refused"),
            id="error-code",
        ),
        pytest.param(
            p.UnknownRobotMessage(robot_message_type=12, payload=bytes(8) + b"\x01"), id="type-12"
        ),
        pytest.param(p.UnknownMessage(message_type=25, payload=b"\x00" * 11), id="type-25"),
    ],
)
def test_other_messages_round_trip_whole_and_bytewise(msg: p.PrimaryMessage) -> None:
    raw = p.encode(msg)
    assert struct.unpack(">i", raw[:4])[0] == len(raw)
    assert feed_whole(raw) == [msg]
    assert feed_bytewise(raw) == [msg]


def test_emulator_version_message_has_the_real_layout_and_reports_5_x() -> None:
    raw = p.encode_version(0.0, (5, 23, 0, 0), "01-09-2025, 12:00:00")
    assert len(raw) == 55 and raw[4] == 20 and raw[14] == 3
    assert raw[15:25] == b"\x09URControl" and raw[25:27] == bytes([5, 23])
    (msg,) = feed_whole(raw)
    assert isinstance(msg, p.VersionMessage) and (msg.major, msg.minor) == (5, 23)


def _moving_state() -> RobotState:
    return RobotState(
        timestamp=12.3456,
        actual_q=(0.1, -1.5, 1.4, -1.6, -1.57, 0.2),
        target_q=(0.11, -1.5, 1.4, -1.6, -1.57, 0.2),
        actual_qd=(0.5, 0, 0, 0, 0, 0),
        actual_TCP_pose=(-0.3, -0.13, 0.3, 2.2, -2.2, 0.0),
        tcp_offset=(0, 0, 0.15, 0, 0, 0),
        actual_digital_output_bits=0b101,
        robot_status_bits=int(RobotStatusBit.POWER_ON | RobotStatusBit.PROGRAM_RUNNING),
        runtime_state=RuntimeState.PLAYING,
        safety_mode=SafetyMode.PROTECTIVE_STOP,
        speed_scaling=0.5,
    )


def test_state_message_carries_every_5x_sub_package_at_its_exact_size_from_the_snapshot() -> None:
    raw = p.encode_state(_moving_state(), UR3E_INFO, static=True)
    assert len(raw) == 1393 < p.MAX_MESSAGE
    (msg,) = feed_whole(raw)
    assert isinstance(msg, p.RobotStateMessage)
    assert sorted(pk.type for pk in msg.packages) == list(range(14))
    sizes = {pk.type: len(pk.encode()) for pk in msg.packages}
    assert sizes == {
        0: 47,
        1: 251,
        2: 37,
        3: 75,
        4: 101,
        5: 225,
        6: 445,
        7: 61,
        8: 9,
        9: 53,
        10: 43,
        11: 26,
        12: 8,
        13: 7,
    }
    mode = msg.package(0)
    joints = msg.package(1)
    cart = msg.package(4)
    mb = msg.package(3)
    kin = msg.package(5)
    conf = msg.package(6)
    assert mode and joints and cart and mb and kin and conf
    assert mode["timestamp"] == 12_346_000  # µs on whole milliseconds
    assert mode["isProgramRunning"] and mode["isProtectiveStopped"] and mode["speedScaling"] == 0.5
    assert (
        joints["q_actual[0]"] == 0.1
        and joints["q_target[0]"] == 0.11
        and joints["qd_actual[0]"] == 0.5
    )
    assert joints["jointMode[5]"] == 253
    assert cart["X"] == -0.3 and cart["TCPOffsetZ"] == 0.15
    assert mb["digitalOutputBits"] == 0b101 and mb["safetyMode"] == SafetyMode.PROTECTIVE_STOP
    assert [kin[f"DHd[{i}]"] for i in range(6)] == list(UR3E.dh_d)
    assert [conf[f"DHa[{i}]"] for i in range(6)] == list(UR3E.dh_a)
    assert conf["robotType"] == 3 and conf["DHalpha[0]"] == pytest.approx(math.pi / 2)


def test_later_state_messages_leave_out_kinematics_and_configuration() -> None:
    (msg,) = feed_whole(p.encode_state(RobotState(), UR3E_INFO, static=False))
    assert isinstance(msg, p.RobotStateMessage)
    assert {pk.type for pk in msg.packages} == set(range(14)) - {5, 6}


def test_urx_compat_robot_mode_data_is_the_46_byte_3x_layout() -> None:
    raw = p.encode_state(RobotState(), UR3E_INFO, urx_compat=True)
    assert raw[5:10] == struct.pack(">iB", 46, 0)
    (msg,) = feed_whole(raw)
    mode = msg.package(0)  # type: ignore[union-attr]
    assert mode is not None and mode.compat and mode["targetSpeedFractionLimit"] == 1.0


def test_paused_program_is_reported_paused_not_running() -> None:
    s = RobotState(
        robot_status_bits=int(RobotStatusBit.POWER_ON | RobotStatusBit.PROGRAM_RUNNING),
        runtime_state=RuntimeState.PAUSED,
    )
    (msg,) = feed_whole(p.encode_state(s, UR3E_INFO))
    mode = msg.package(0)  # type: ignore[union-attr]
    assert mode is not None and mode["isProgramPaused"] and not mode["isProgramRunning"]


@pytest.mark.parametrize(
    ("kind", "extra", "cls"),
    [
        pytest.param(MessageKind.TEXT, {}, p.TextMessage, id="text"),
        pytest.param(
            MessageKind.RUNTIME_EXCEPTION,
            {"line": 2, "column": 3},
            p.RuntimeExceptionMessage,
            id="rex",
        ),
        pytest.param(MessageKind.KEY, {"title": "PROGRAM_XXX_STOPPED"}, p.KeyMessage, id="key"),
        pytest.param(MessageKind.SAFETY, {"code": 3}, p.SafetyModeMessage, id="safety"),
        pytest.param(MessageKind.POPUP, {"title": "T", "level": 3}, p.PopupMessage, id="popup"),
        pytest.param(
            MessageKind.ERROR_CODE, {"code": 153, "level": 3}, p.ErrorCodeMessage, id="error"
        ),
    ],
)
def test_controller_messages_map_to_primary_messages_under_2000_bytes(
    kind: MessageKind, extra: dict[str, object], cls: type
) -> None:
    m = RobotMessage(seq=1, timestamp=1.0, kind=kind, text="x" * 5000, **extra)  # type: ignore[arg-type]
    out = p.from_robot_message(m)
    assert isinstance(out, cls)
    raw = p.encode(out)
    assert len(raw) < p.MAX_MESSAGE
    assert feed_whole(raw) == [out]
    if kind is MessageKind.RUNTIME_EXCEPTION:
        assert (out.line, out.column) == (2, 3)  # type: ignore[union-attr]
    if kind is MessageKind.SAFETY:
        assert out.safety_mode == SafetyMode.PROTECTIVE_STOP  # type: ignore[union-attr]


@pytest.mark.parametrize(
    "raw",
    [
        pytest.param(struct.pack(">iB", 3, 16), id="size-below-header"),
        pytest.param(struct.pack(">iB", 1 << 20, 16), id="size-too-large"),
        pytest.param(
            struct.pack(">iB", 10, 16) + struct.pack(">iB", 47, 0), id="sub-package-overruns"
        ),
        pytest.param(
            struct.pack(">iB", 12, 16) + struct.pack(">iB", 7, 0) + b"\x00\x00",
            id="short-robot-mode",
        ),
        pytest.param(struct.pack(">iB", 9, 20) + b"\x00" * 4, id="short-robot-message"),
    ],
)
def test_malformed_input_is_a_fatal_protocol_error(raw: bytes) -> None:
    with pytest.raises(ProtocolError) as info:
        feed_whole(raw)
    assert info.value.fatal


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_give_only_messages_or_protocol_errors(data: bytes) -> None:
    for feed in (feed_whole, feed_bytewise):
        try:
            for m in feed(data):
                assert isinstance(m, p.PrimaryMessage)  # type: ignore[arg-type]
        except ProtocolError:
            pass
