"""``rtde-emu fleet``: N robots on consecutive addresses, one table, stopped together.

The fleet runs on a locked block of 127.0.1.x (tests.support.launcher.claimed_block).
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rtde_emu.fleet import addresses, parse_args, robot_list, table
from tests.e2e.conftest import ROOT
from tests.support.dashboard import ask
from tests.support.launcher import claimed_block, ports_free


def _start_fleet(
    tmp_path: Path, hosts: list[str], *args: str
) -> tuple[subprocess.Popen[bytes], Path]:
    log = tmp_path / "fleet.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "rtde_emu",
                "fleet",
                "--count",
                str(len(hosts)),
                "--first",
                hosts[0],
                *args,
            ],
            cwd=ROOT,
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    return proc, log


def _wait_for(log: Path, proc: subprocess.Popen[bytes], text: str, timeout: float = 60) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        body = log.read_text(errors="replace")
        if text in body:
            return body
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"no {text!r} (exit {proc.poll()}):\n{log.read_text(errors='replace')}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}/stat").exists() and " Z " not in Path(f"/proc/{pid}/stat").read_text()


def test_addresses_are_consecutive_across_octets_and_refuse_nonsense() -> None:
    assert addresses("127.0.0.254", 3) == ["127.0.0.254", "127.0.0.255", "127.0.1.0"]
    assert addresses("192.168.7.101", 2) == ["192.168.7.101", "192.168.7.102"]
    for first, count in (
        ("0.0.0.0", 2),
        ("localhost", 1),
        ("127.255.255.254", 2),
        ("224.0.0.1", 1),
    ):
        with pytest.raises(ValueError):
            addresses(first, count)


def test_robot_options_pass_through_but_host_is_the_fleets(
    capsys: pytest.CaptureFixture[str],
) -> None:
    a, rest = parse_args(["--count", "2", "--cold-boot", "--scene", "pick_and_place"])
    assert a.hosts == ["127.0.0.11", "127.0.0.12"] and rest == [
        "--cold-boot",
        "--scene",
        "pick_and_place",
    ]
    with pytest.raises(SystemExit):
        parse_args(["--count", "2", "--host", "127.0.0.5"])
    assert "--first" in capsys.readouterr().err
    for wrong in (
        ["--count", "0"],
        ["--count", "2", "--kubernetes", "--first", "10.0.0.1"],
        ["--count", "2", "--image", "x:1"],
        ["--count", "2", "--service-type", "LoadBalancer"],
    ):
        with pytest.raises(SystemExit):
            parse_args(wrong)
    _, rest = parse_args(["--count", "2", "--co"])  # no abbreviations of the fleet's options
    assert rest == ["--co"]


def test_table_lists_every_robot_with_its_model_and_live_view() -> None:
    text = table(["127.0.0.11", "127.0.0.12"], [101, 102])
    assert "dashboard 29999" in text and "RTDE 30004" in text and "gripper 63352" in text
    assert "2 UR3e + Hand-E robots" in text
    row = r"^\s+2\s+UR3e\s+127\.0\.0\.12\s+102\s+http://127\.0\.0\.12:4242/$"
    assert re.search(row, text, re.M)
    mixed = table(["127.0.0.11", "127.0.0.12", "127.0.0.13"], None, ["ur5e", "ur8long", "ur5e"])
    assert "3 robots with a Hand-E each (2 UR5e, 1 UR8 Long)" in mixed
    assert re.search(r"^\s+2\s+UR8 Long\s+127\.0\.0\.12\s+http://", mixed, re.M)


def test_robot_models_one_for_all_listed_per_robot_or_round_robin(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert parse_args(["--count", "2"])[0].robots == ["ur3e", "ur3e"]
    assert parse_args(["--count", "3", "--robot", "UR5e"])[0].robots == ["ur5e"] * 3
    a, rest = parse_args(["--robot", "ur5e:2,ur10e,UR3", "--cold-boot"])
    assert a.count == 4 and a.robots == ["ur5e", "ur5e", "ur10e", "ur3"] and rest == ["--cold-boot"]
    assert a.hosts == ["127.0.0.11", "127.0.0.12", "127.0.0.13", "127.0.0.14"]
    assert parse_args(["--count", "5", "--robot", "ur5e,ur10e"])[0].robots == [
        "ur5e",
        "ur10e",
        "ur5e",
        "ur10e",
        "ur5e",
    ]
    assert robot_list("UR8 Long:2, ur20") == ["ur8long", "ur8long", "ur20"]
    for wrong in (["--robot", "ur6"], ["--robot", "ur5e:0"], ["--robot", "ur5e,,ur3"], []):
        with pytest.raises(SystemExit):
            parse_args(wrong)
    err = capsys.readouterr().err
    assert "unknown robot model 'ur6'" in err and "--count" in err


@pytest.mark.e2e
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["Ctrl-C", "SIGTERM"])
def test_fleet_serves_each_robot_on_its_address_and_stops_them_all(
    tmp_path: Path, sig: signal.Signals
) -> None:
    with claimed_block(3 if sig == signal.SIGINT else 2) as hosts:
        _run_and_stop_a_fleet(tmp_path, hosts, sig)


def _run_and_stop_a_fleet(tmp_path: Path, hosts: list[str], sig: signal.Signals) -> None:
    models = ["UR5e", "UR10"]  # round-robin over the fleet
    proc, log = _start_fleet(
        tmp_path, hosts, "--robot", "ur5e,ur10", "--cold-boot", "--physics", "kinematic"
    )
    try:
        body = _wait_for(log, proc, "Ctrl-C to stop them all")
        rows = re.findall(r"^\s+(\d+)\s+(UR\w+)\s+(127\.0\.1\.\d+)\s+(\d+)\s+http://", body, re.M)
        assert [(int(n), m, h) for n, m, h, _ in rows] == [
            (i + 1, models[i % 2], h) for i, h in enumerate(hosts)
        ]
        for i, host in enumerate(hosts):  # --cold-boot and each robot's model reached it
            assert ask(host, "robotmode") == ["Robotmode: POWER_OFF"]
            assert ask(host, "get robot model") == [models[i % 2].removesuffix("e")]
        pids = [int(pid) for *_, pid in rows]
        proc.send_signal(sig)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not any(_alive(pid) for pid in pids)
    assert all(ports_free(h) for h in hosts)
    assert "Traceback" not in log.read_text()


@pytest.mark.e2e
def test_a_robot_that_cannot_start_stops_the_fleet_with_its_reason(tmp_path: Path) -> None:
    with claimed_block(2) as (first, second):
        _fleet_with_a_taken_port(tmp_path, first, second)


def _fleet_with_a_taken_port(tmp_path: Path, first: str, second: str) -> None:
    blocker = socket.socket()
    blocker.bind((second, 30004))
    blocker.listen()
    try:
        log = tmp_path / "fleet.log"
        with log.open("wb") as out:
            code = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "rtde_emu",
                    "fleet",
                    "--count",
                    "2",
                    "--first",
                    first,
                    "--physics",
                    "kinematic",
                ],
                cwd=ROOT,
                stdout=out,
                stderr=subprocess.STDOUT,
                timeout=60,
            ).returncode
    finally:
        blocker.close()
    text = log.read_text()
    assert code == 1
    assert f"robot 2 ({second}) did not start" in text and "30004" in text
    assert ports_free(first)  # the robot that did start was stopped
