"""The start state: ``--start-q``, ``--start-pose`` and PolyScope ``.installation`` files.

The installation fixtures follow the element names of UR's own files (UR's client library's
dockerursim ``default.installation`` for PolyScope 5.1 and 3.12), with non-zero values.
"""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import pytest

from rtde_emu.__main__ import parse_args
from rtde_emu.controller.controller import HOME_Q
from rtde_emu.controller.start_state import (
    StartStateError,
    check_start_q,
    gravity_of_mounting,
    parse_installation,
    read_installation,
    resolve_start,
    solve_start_pose,
)
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.robots import UR3E

E_SERIES = b"""<Installation directory="/programs" fileName="cell" toolOutputVoltage="12">
  <IOs>
    <DigitalInputNames value="part_present, , , , , , , "/>
    <DigitalOutputNames value=", clamp, , , , , , "/>
  </IOs>
  <Version projectName="URSoftware" major="5" minor="1" bugfix="2"/>
  <GeomFeatures>
    <SetupFeatureContainerNode>
      <CameraView>
        <worldTransform class="WorldTransform">
          <WorldtoMarshal showAxes="false" isVariable="false" baseAngle="0.5"
                          tiltAngle="1.5707963267948966"/>
        </worldTransform>
      </CameraView>
    </SetupFeatureContainerNode>
  </GeomFeatures>
  <com.ur.view.tcp.domain.TCPSettingsImpl activePose="Gripper" toolPayload="1.1">
    <availablePoses>
      <tcp id="a" name="TCP" offset="0.0, 0.0, 0.0, 0.0, 0.0, 0.0"/>
      <tcp id="b" name="Gripper" offset="0.0, 0.0, 0.174, 0.0, 0.0, 1.5707963267948966"/>
    </availablePoses>
  </com.ur.view.tcp.domain.TCPSettingsImpl>
</Installation>
"""

CB3 = b"""<Installation directory="/ursim/programs" fileName="default">
  <ToolCommSettings toolOutputVoltage="ZERO"/>
  <TCPSettings activePose="TCP" toolPayload="0.0">
    <availablePoses>
      <tcp id="c" name="TCP" offset="0.0, 0.0, 0.05, 0.0, 0.0, 0.0"/>
    </availablePoses>
  </TCPSettings>
</Installation>
"""


# ---------------------------------------------------------------------- .installation
@pytest.mark.parametrize("compress", [False, True], ids=["xml", "gzip"])
def test_an_e_series_installation_gives_tcp_payload_mounting_voltage_and_names(
    compress: bool,
) -> None:
    inst = parse_installation(gzip.compress(E_SERIES) if compress else E_SERIES, "cell")
    assert inst.tcp_name == "Gripper"
    assert inst.tcp == pytest.approx((0, 0, 0.174, 0, 0, math.pi / 2))
    assert inst.payload_mass == 1.1 and inst.payload_cog is None
    assert inst.mounting == pytest.approx((0.5, math.pi / 2))
    assert inst.gravity == pytest.approx(gravity_of_mounting(0.5, math.pi / 2))
    assert inst.tool_voltage == 12
    assert inst.io_names == {
        "DigitalInputNames": {0: "part_present"},
        "DigitalOutputNames": {1: "clamp"},
    }


def test_a_cb3_installation_and_a_file_on_disk(tmp_path: Path) -> None:
    path = tmp_path / "default.installation"
    path.write_bytes(gzip.compress(CB3))
    inst = read_installation(path)
    assert inst.tcp == (0.0, 0.0, 0.05, 0.0, 0.0, 0.0)
    assert inst.payload_mass == 0.0 and inst.tool_voltage == 0 and inst.mounting is None


def test_named_payloads_give_mass_and_centre_of_gravity() -> None:
    xml = CB3.replace(
        b"</Installation>",
        b'<PayloadSettings><Payload name="empty" mass="0.2" defaultPayload="false" '
        b'centerOfGravity="0, 0, 0.01"/><Payload name="part" mass="1.4" defaultPayload="true" '
        b'centerOfGravity="0.01, 0, 0.08"/></PayloadSettings></Installation>',
    )
    inst = parse_installation(xml)
    assert inst.payload_mass == 1.4 and inst.payload_cog == (0.01, 0.0, 0.08)


def test_mounting_gravity_floor_and_ceiling() -> None:
    assert gravity_of_mounting(0.0, 0.0) == (0.0, 0.0, 9.82)
    assert gravity_of_mounting(1.0, math.pi) == pytest.approx((0.0, 0.0, -9.82))


@pytest.mark.parametrize(
    ("data", "why"),
    [
        (b"PK\x03\x04 a zip", "neither gzip nor XML"),
        (gzip.compress(E_SERIES, mtime=0)[:40], "truncated gzip"),
        (b"<Installation><TCPSettings>", "not well-formed XML"),
        (b"<Program/>", "root element is <Program>"),
        (b'<!DOCTYPE x [<!ENTITY a "b">]><Installation/>', "DOCTYPE"),
        (E_SERIES.replace(b'activePose="Gripper"', b'activePose="Welder"'),
         "'Welder' is not among"),
        (E_SERIES.replace(b"0.0, 0.0, 0.174, 0.0, 0.0, 1.5707963267948966", b"0, 0, 0.174"),
         "has 3 values, not 6"),
        (E_SERIES.replace(b'toolPayload="1.1"', b'toolPayload="-2"'), "negative"),
        (E_SERIES.replace(b'toolPayload="1.1"', b'toolPayload="heavy"'), "not 1 comma-separated"),
        (E_SERIES.replace(b'tiltAngle="1.5707963267948966"', b'tiltAngle="nan"'), "not finite"),
        (E_SERIES.replace(b'toolOutputVoltage="12"', b'toolOutputVoltage="5"'), "not 0, 12 or 24"),
    ],
)  # fmt: skip
def test_a_bad_installation_is_refused_with_what_is_wrong(data: bytes, why: str) -> None:
    with pytest.raises(StartStateError, match="installation bad.installation") as err:
        parse_installation(data, "bad.installation")
    assert why in str(err.value)


def test_a_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StartStateError, match="cannot read installation"):
        read_installation(tmp_path / "nope.installation")


# ---------------------------------------------------------------------- joints and poses
@pytest.mark.parametrize(
    ("q", "why"),
    [
        ([0.0] * 5, "needs 6 joint angles"),
        ([0.0, float("nan"), 0, 0, 0, 0], "finite"),
        ([0.0, 0, 7.0, 0, 0, 0], "joint 2 (7 rad) is outside"),
    ],
)
def test_start_q_is_checked(q: list[float], why: str) -> None:
    with pytest.raises(StartStateError, match="--start-q") as err:
        check_start_q(UR3E, q)
    assert why in str(err.value)


def test_start_q_of_an_unlimited_wrist_3() -> None:
    assert check_start_q(UR3E, [0, -1.5, 1.5, -1.5, -1.5, 20.0])[5] == 20.0


def test_start_pose_is_solved_by_ik_from_home_with_the_start_tcp() -> None:
    tcp = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    goal = kin.fk_tcp(UR3E, [0.2, -1.4, 1.3, -1.5, -1.57, 0.1], tcp)
    q = solve_start_pose(UR3E, goal, tcp, HOME_Q)
    assert kin.fk_tcp(UR3E, q, tcp) == pytest.approx(goal, abs=1e-9)
    assert max(abs(a - b) for a, b in zip(q, HOME_Q, strict=True)) < 1.0  # the branch of home


def test_an_unreachable_start_pose_is_refused() -> None:
    with pytest.raises(StartStateError, match="not reachable by the UR3e"):
        solve_start_pose(UR3E, [2.0, 0, 0.2, 0, 3.14, 0], (0,) * 6, HOME_Q)


def test_installation_over_scene_over_defaults() -> None:
    inst = parse_installation(CB3)
    s = resolve_start(UR3E, HOME_Q, installation=inst, scene_tcp=(0, 0, 0.3, 0, 0, 0),
                      scene_payload=(0.5, 0, 0, 0.02))  # fmt: skip
    assert s.tcp == (0.0, 0.0, 0.05, 0.0, 0.0, 0.0)  # the installation's
    assert s.payload == 0.0 and s.payload_cog == (0.0, 0.0, 0.02)  # no CoG in the file: scene's
    assert s.q == HOME_Q and s.tool_voltage == 0


# ---------------------------------------------------------------------- command line
def test_the_command_line_takes_a_start_state(tmp_path: Path) -> None:
    path = tmp_path / "cell.installation"
    path.write_bytes(gzip.compress(E_SERIES))
    cfg = parse_args(
        ["--start-q", "0.1", "-1.5", "1.4", "-1.5", "-1.5", "0", "--installation", str(path)]
    )
    assert cfg.start_q == (0.1, -1.5, 1.4, -1.5, -1.5, 0.0) and cfg.installation == path
    cfg = parse_args(["--start-pose", "0.3", "0.1", "0.3", "0", "3.14", "0"])
    assert cfg.start_pose == (0.3, 0.1, 0.3, 0.0, 3.14, 0.0)


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["--start-q", "0", "0", "0"], "needs 6 joint angles"),
        (["--start-q", "0", "0", "7", "0", "0", "0", "--robot", "ur10e"], "outside the UR10e"),
        (["--start-pose", "0.3", "0.1", "0.3"], "6 finite numbers"),
        (["--start-q", "0", "0", "0", "0", "0", "0", "--start-pose", "0", "0", "0", "0", "0", "0"],
         "not allowed with"),
    ],
)  # fmt: skip
def test_the_command_line_refuses_a_bad_start_state(
    argv: list[str], why: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_:
        parse_args(argv)
    assert exit_.value.code == 2
    assert why in capsys.readouterr().err


def test_the_command_line_refuses_a_bad_installation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "x.installation"
    path.write_bytes(b"<Program/>")
    with pytest.raises(SystemExit):
        parse_args(["--installation", str(path)])
    assert "root element is <Program>, not <Installation>" in capsys.readouterr().err


def test_the_banner_line_names_what_differs_from_the_defaults() -> None:
    from rtde_emu.controller.start_state import describe

    assert describe(resolve_start(UR3E, HOME_Q), HOME_Q) is None
    inst = parse_installation(E_SERIES, "/cells/cell.installation")
    s = resolve_start(UR3E, HOME_Q, start_q=[0.1, -1.5, 1.4, -1.5, -1.5, 0], installation=inst)
    assert describe(s, HOME_Q) == (
        "q [0.1, -1.5, 1.4, -1.5, -1.5, 0]; installation cell.installation, "
        "TCP Gripper [0, 0, 0.174, 0, 0, 1.571], payload 1.1 kg, gravity [4.708, 8.618, 0], "
        "2 I/O names"
    )
