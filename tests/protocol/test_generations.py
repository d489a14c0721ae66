"""Byte layouts per controller generation, driven by the one version table (versions.py).

Each expectation below is read from ``versions`` (the table the codecs use), then checked on the
encoded bytes: realtime length per version range, primary sub-packages and their sizes, the RTDE
catalogue, the dashboard vocabulary, what each generation serves.
"""

from __future__ import annotations

import struct

import pytest

from rtde_emu import versions
from rtde_emu.protocol import dashboard as db
from rtde_emu.protocol import primary as p
from rtde_emu.protocol import realtime, rtde
from rtde_emu.protocol.rtde_fields import NOT_FOUND, OUTPUT_FIELDS
from rtde_emu.state import RobotState
from tests.protocol.test_primary import UR3E_INFO

Gen = versions.Generation

# one software version per realtime range, per generation
VERSIONS = [(3, 0, 0), (3, 1, 9), (3, 2, 0), (3, 4, 4), (3, 5, 0), (3, 9, 1), (3, 10, 0),
            (3, 14, 3), (3, 15, 8), (5, 0, 0), (5, 9, 4), (5, 23, 0), (5, 26, 0),
            (10, 7, 0), (10, 11, 0), (10, 12, 0), (10, 13, 0)]  # fmt: skip


def _id(v: tuple[int, ...]) -> str:
    return ".".join(map(str, v))


# ------------------------------------------------------------------ the table itself


@pytest.mark.parametrize(
    ("text", "gen"),
    [
        ("3.14.3", Gen.CB3),
        ("5.9.4", Gen.E_SERIES),
        ("10.11.0", Gen.POLYSCOPE_X),
        ("5.11.0.0", Gen.E_SERIES),
    ],  # fmt: skip
)
def test_the_version_names_the_generation(text: str, gen: versions.Generation) -> None:
    assert versions.generation_of(versions.parse_version(text)) is gen


@pytest.mark.parametrize("text", ["4.0.0", "6.1.0", "11.0.0", "5.x", "5"])
def test_versions_no_controller_runs_are_refused(text: str) -> None:
    with pytest.raises(versions.VersionError):
        versions.parse_version(text)


@pytest.mark.parametrize(
    ("version", "series", "fits"),
    [
        ((3, 14, 3), "cb3", True),
        ((5, 9, 4), "cb3", False),
        ((10, 11, 0), "cb3", False),
        ((3, 14, 3), "e-series", False),
        ((5, 9, 4), "e-series", True),
        ((10, 11, 0), "e-series", True),
    ],  # fmt: skip
)
def test_a_version_must_fit_the_arm(version: tuple[int, ...], series: str, fits: bool) -> None:
    if fits:
        versions.check_fits(version, series)
        return
    with pytest.raises(versions.VersionError, match="arm"):
        versions.check_fits(version, series, "UR5")


def test_a_cb3_arm_defaults_to_the_newest_cb3_release_and_fits_it() -> None:
    assert versions.default_version("cb3")[:3] == (3, 15, 8)
    assert versions.default_version("e-series")[:3] == (5, 23, 0)
    for series in ("cb3", "e-series"):
        versions.check_fits(versions.default_version(series), series)


# ------------------------------------------------------------------ realtime 30003


@pytest.mark.parametrize("version", VERSIONS, ids=_id)
def test_realtime_message_length_and_size_field_per_version(version: tuple[int, ...]) -> None:
    n = versions.realtime_length(version)
    raw = realtime.encode(RobotState(), n)
    assert len(raw) == n
    assert struct.unpack_from(">i", raw)[0] == n
    assert raw[4:] == realtime.encode(RobotState())[4:n]  # the same layout, cut at n
    fields = realtime.decode(raw)
    assert all(f.offset + f.size <= n for f in realtime.FIELDS if f.name in fields)


def test_realtime_lengths_of_the_cb3_ranges() -> None:
    lengths = {_id(v): versions.realtime_length(v) for v in VERSIONS}
    assert lengths["3.0.0"] == lengths["3.1.9"] == 1044
    assert lengths["3.2.0"] == lengths["3.4.4"] == 1060
    assert lengths["3.5.0"] == lengths["3.9.1"] == 1108
    assert lengths["3.10.0"] == lengths["3.14.3"] == lengths["3.15.8"] == 1116
    assert lengths["5.9.4"] == lengths["10.11.0"] == 1220


def test_cb3_runs_at_125_hz_and_the_others_at_500() -> None:
    assert versions.controller_hz((3, 14, 3)) == 125
    assert versions.controller_hz((5, 9, 4)) == versions.controller_hz((10, 11, 0)) == 500


# ------------------------------------------------------------------ primary 30001/30002


@pytest.mark.parametrize("version", VERSIONS, ids=_id)
def test_primary_sub_packages_and_their_sizes_per_version(version: tuple[int, ...]) -> None:
    layout = versions.primary_layout(version)
    raw = p.encode_state(RobotState(), UR3E_INFO, layout=layout)
    pos, seen = 5, []
    while pos < len(raw):
        size, ptype = struct.unpack_from(">iB", raw, pos)
        seen.append(ptype)
        expected = {0: layout.robot_mode_size, 8: layout.additional_info_size}.get(
            ptype, p.PACKAGE_SIZES[ptype]
        )
        assert size == expected, (ptype, size)
        pos += size
    assert pos == len(raw) == struct.unpack_from(">i", raw)[0]
    assert tuple(seen) == layout.order
    (msg,) = p.decode_all(raw)  # the parser reads every generation back
    assert isinstance(msg, p.RobotStateMessage)
    assert msg.package(0)["robotMode"] == RobotState().robot_mode  # type: ignore[index]


def test_cb3_primary_is_the_3x_layout() -> None:
    lay = versions.primary_layout((3, 14, 3))
    assert lay.robot_mode_size == 46 and lay.additional_info_size == 8
    assert set(lay.order) == set(range(10))  # no SafetyData, tool comm/mode, singularity
    assert versions.primary_layout((3, 1, 0)).robot_mode_size == 38
    e = versions.primary_layout((5, 9, 4))
    assert e.robot_mode_size == 47 and 13 in e.order
    assert versions.primary_layout((10, 11, 0)) == versions.primary_layout((5, 23, 0))


def test_urx_compat_is_the_5x_layout_with_the_46_byte_robot_mode_data() -> None:
    lay = versions.primary_layout((5, 23, 0), urx_compat=True)
    assert lay.robot_mode_size == 46 and lay.order == versions.primary_layout((5, 23, 0)).order


@pytest.mark.parametrize("version", [(3, 14, 3), (5, 9, 4), (10, 11, 0)], ids=_id)
def test_the_version_message_carries_the_generation(version: tuple[int, ...]) -> None:
    (msg,) = p.decode_all(p.encode_version(0.0, (*version, 0)))  # type: ignore[arg-type]
    assert isinstance(msg, p.VersionMessage)
    assert (msg.major, msg.minor, msg.bugfix) == version and msg.project_name == "URControl"


# ------------------------------------------------------------------ RTDE 30004


def _setup(version: tuple[int, ...], names: list[str], frequency: float = 125.0) -> list[str]:
    conn = rtde.RtdeConnection(software_version=version)
    conn.accept_protocol_version(2)
    reply = conn.setup_outputs_reply(names, frequency)
    return reply[4:].decode().split(",")


@pytest.mark.parametrize("version", VERSIONS[2:], ids=_id)
def test_rtde_field_availability_follows_the_table(version: tuple[int, ...]) -> None:
    names = list(OUTPUT_FIELDS)
    types = _setup(version, names)
    for name, t in zip(names, types, strict=True):
        f = OUTPUT_FIELDS[name]
        assert (t != NOT_FOUND) == f.available(version), name


def test_rtde_cb3_catalogue_refuses_later_fields_as_the_controller_does() -> None:
    v = (3, 14, 3)
    assert OUTPUT_FIELDS["actual_q"].available(v)
    assert OUTPUT_FIELDS["safety_status"].available(v)  # 3.10
    assert OUTPUT_FIELDS["output_int_register_24"].available(v)  # 3.9
    assert not OUTPUT_FIELDS["output_int_register_24"].available((3, 8, 0))
    for later in ("tool_output_mode", "payload_inertia", "ft_raw_wrench", "time_scale_source",
                  "actual_current_as_torque", "target_gravity"):  # fmt: skip
        assert not OUTPUT_FIELDS[later].available(v), later
        assert _setup(v, ["timestamp", later]) == ["DOUBLE", NOT_FOUND]


def test_ur_client_library_recipe_resolves_on_every_generation() -> None:
    recipe = ["timestamp", "actual_q", "actual_qd", "speed_scaling", "target_speed_fraction", "runtime_state", "actual_TCP_force", "actual_TCP_pose", "actual_digital_input_bits", "actual_digital_output_bits", "standard_analog_input0", "standard_analog_input1", "standard_analog_output0", "standard_analog_output1", "analog_io_types", "tool_mode", "tool_analog_input_types", "tool_analog_input0", "tool_analog_input1", "tool_output_voltage", "tool_output_current", "tool_temperature", "robot_mode", "safety_mode", "robot_status_bits", "safety_status_bits", "actual_current", "tcp_offset"]  # fmt: skip
    for v in [(3, 14, 3), (5, 9, 4), (10, 7, 0), (10, 13, 0)]:
        assert NOT_FOUND not in _setup(v, recipe), v


def test_rtde_polyscope_x_follows_the_5x_release_it_tracks() -> None:
    f = OUTPUT_FIELDS["target_gravity"]  # 5.26.0 / 10.13.0
    assert not f.available((10, 12, 1)) and f.available((10, 13, 0))
    assert OUTPUT_FIELDS["actual_current_as_torque"].available((10, 11, 0))  # 5.23 / 10.11


def test_rtde_cb3_frequency_is_at_most_125_hz_and_counts_8_ms_cycles() -> None:
    conn = rtde.RtdeConnection(software_version=(3, 14, 3))
    conn.accept_protocol_version(2)
    conn.setup_outputs_reply(["timestamp"], 500.0)
    assert conn.output_period_ticks is None  # refused: above 125 Hz
    conn.setup_outputs_reply(["timestamp"], 125.0)
    assert conn.output_period_ticks == 4
    conn.setup_outputs_reply(["timestamp"], 25.0)
    assert conn.output_period_ticks == 20
    e = rtde.RtdeConnection(software_version=(5, 9, 4))
    e.accept_protocol_version(2)
    e.setup_outputs_reply(["timestamp"], 500.0)
    assert e.output_period_ticks == 1


# ------------------------------------------------------------------ dashboard 29999


def _known(line: str, version: tuple[int, int]) -> bool:
    return db.find_command(line, version) is not None


def test_dashboard_vocabulary_by_generation() -> None:
    cb3, e = (3, 14), (5, 9)
    for line in ("getUserRole", "setUserRole PROGRAMMER"):
        assert _known(line, cb3) and not _known(line, e)
    for line in ("safetystatus", "is in remote control", "get operational mode",
                 "set operational mode manual", "clear operational mode", "version"):  # fmt: skip
        assert not _known(line, cb3) and _known(line, (5, 13)), line
    assert _known("restart safety", (3, 7)) and not _known("restart safety", (3, 6))
    assert _known("get robot model", (3, 12)) and not _known("get robot model", (3, 11))
    assert _known("saveLog", (3, 13)) and not _known("saveLog", (3, 12))
    assert _known("emu protective stop", cb3)  # the emulator's own commands: every version


def test_dashboard_availability_is_the_table_row() -> None:
    for spec in db.COMMANDS.values():
        for version in [(3, 14), (5, 9), (5, 23)]:
            line = spec.name + (" x" if spec.arg is db.ArgKind.REQUIRED else "")
            assert _known(line, version) == spec.availability.available(version), (spec, version)


def test_a_cb3_unknown_command_gets_the_controllers_reply() -> None:
    conn = db.DashboardConnection(version=(3, 14))
    conn.receive_data(b"safetystatus\n")
    with pytest.raises(db.ProtocolError) as info:
        conn.next_event()
    assert info.value.reply == b"could not understand: 'safetystatus'\n"


def test_only_polyscope_x_has_no_dashboard() -> None:
    assert versions.serves_dashboard((3, 14, 3)) and versions.serves_dashboard((5, 9, 4))
    assert not versions.serves_dashboard((10, 11, 0))


def test_robot_api_version_per_polyscope_x_release() -> None:
    assert versions.robot_api_version((10, 11, 0)) < "3.1.4"
    assert versions.robot_api_version((10, 12, 0)) == "3.1.4"
