"""A real emulator process and the clients that abuse and watch it (fuzz tests and bench/).

Everything here talks to a real ``rtde-emu`` process over real sockets on one loopback address
of 127.0.0.100 ... 127.0.0.149 (claimed with the same lock files as ``rtde_emu.testing``, so
parallel runs never share one). Nothing here knows how the emulator works inside: it sees what
a client sees, plus what ``/proc`` says about the process. The clients are the test kit's
(``tests/support``): its RTDE client, dashboard connection and primary listener.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tests.support.dashboard import ask
from tests.support.launcher import Claim, spawn, try_claim, wait_serving
from tests.support.rtde import RtdeClient

ROOT = Path(__file__).resolve().parents[2]
FIRST_ADDRESS, LAST_ADDRESS = 100, 149
BOOT_TIMEOUT_S = 90.0

PORT = {
    "dashboard": 29999,
    "primary": 30001,
    "secondary": 30002,
    "realtime": 30003,
    "rtde": 30004,
    "primary-ro": 30011,
    "secondary-ro": 30012,
    "realtime-ro": 30013,
    "gripper": 63352,
    "http": 4242,
}


# ------------------------------------------------------------------------------ addresses
def claim_address(avoid: Sequence[str] = ()) -> Claim:
    """A free 127.0.0.N (N in 100..149) with none of the robot's ports taken, held until
    released."""
    for n in range(FIRST_ADDRESS, LAST_ADDRESS + 1):
        host = f"127.0.0.{n}"
        claim = None if host in avoid else try_claim(host)
        if claim is not None:
            return claim
    raise RuntimeError("no free loopback address in 127.0.0.100 .. 127.0.0.149")


# ------------------------------------------------------------------------------ the process
class Emulator:
    """``python -m rtde_emu --host H ...`` as a child process, with its log in a file."""

    def __init__(
        self,
        args: Sequence[str] = (),
        *,
        log_level: str = "INFO",
        log_dir: Path | None = None,
        nofile: tuple[int, int] | None = None,
    ) -> None:
        self.claim = claim_address()
        self.host = self.claim.host
        self.log_path = Path(log_dir or tempfile.mkdtemp(prefix="rtde-emu-fuzz-")) / (
            f"rtde-emu-{self.host}.log"
        )

        def limits() -> None:
            if nofile is not None:
                import resource

                resource.setrlimit(resource.RLIMIT_NOFILE, nofile)

        self.process = spawn(
            ["--host", self.host, "--log-level", log_level, *args],
            log_path=self.log_path,
            cwd=ROOT,
            preexec_fn=limits if nofile is not None else None,
        )
        self.started_at = time.monotonic()
        if not wait_serving(self.process, [self.host], log_path=self.log_path,
                            timeout=BOOT_TIMEOUT_S):  # fmt: skip
            self.stop()
            raise RuntimeError(f"rtde-emu did not start:\n{self.log()[-4000:]}")

    @classmethod
    def attach(cls, host: str, pid: int, log_path: Path) -> Emulator:
        """A handle on an emulator another process started (bench workers): no stop()."""
        emu = cls.__new__(cls)
        emu.host, emu.log_path, emu.started_at = host, Path(log_path), time.monotonic()
        emu.process = None  # type: ignore[assignment]
        emu._attached_pid = pid
        return emu

    @property
    def pid(self) -> int:
        return self.process.pid if self.process is not None else self._attached_pid

    def alive(self) -> bool:
        if self.process is not None:
            return self.process.poll() is None
        try:
            return Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def rss_kb(self) -> int:
        for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
        return 0

    def fd_count(self) -> int:
        return len(os.listdir(f"/proc/{self.pid}/fd"))

    def nofile_limits(self) -> tuple[int, int]:
        for line in Path(f"/proc/{self.pid}/limits").read_text().splitlines():
            if line.startswith("Max open files"):
                soft, hard = line.split()[3:5]
                return int(soft), int(hard)
        return (0, 0)

    def cpu_s(self) -> float:
        fields = Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> tuple[int | None, float]:
        """Send ``sig``; (exit code, seconds until the process was gone). SIGKILL after timeout."""
        t = time.monotonic()
        code: int | None
        try:
            if self.process.poll() is None:
                self.process.send_signal(sig)
                try:
                    code = self.process.wait(timeout=timeout)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait()
                    code = None  # did not stop by itself
            else:
                code = self.process.returncode
        finally:
            self.claim.release()
        return code, time.monotonic() - t

    def wait_exit(self, timeout: float) -> tuple[int | None, float]:
        t = time.monotonic()
        try:
            code = self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None, time.monotonic() - t
        finally:
            if self.process.poll() is not None:
                self.claim.release()
        return code, time.monotonic() - t

    # ---------------------------------------------------------------- what a client sees
    def dashboard(self, command: str, timeout: float = 10.0) -> str:
        return ask(self.host, command, timeout=timeout)[0]

    def world(self, timeout: float = 10.0) -> dict[str, Any]:
        with urllib.request.urlopen(f"http://{self.host}:4242/world", timeout=timeout) as r:
            return json.load(r)  # type: ignore[no-any-return]

    def state(self) -> dict[str, object]:
        """The robot's own state a refused input must leave alone (see :data:`STATE_FIELDS`)."""
        return read_rtde(self.host, STATE_FIELDS)


# ------------------------------------------------------------------------------ RTDE
STATE_FIELDS: dict[str, str] = {
    "robot_mode": "INT32",
    "safety_mode": "INT32",
    "runtime_state": "UINT32",
    "target_speed_fraction": "DOUBLE",
    "actual_digital_output_bits": "UINT64",
    "standard_analog_output0": "DOUBLE",
    "standard_analog_output1": "DOUBLE",
    "output_bit_registers0_to_31": "UINT32",
    "output_int_register_1": "INT32",
    "output_double_register_1": "DOUBLE",
    "input_int_register_1": "INT32",
    "input_double_register_1": "DOUBLE",
    "input_bit_registers0_to_31": "UINT32",
    "tcp_offset": "VECTOR6D",
    "payload": "DOUBLE",
}
"""What the fuzz never changes on purpose: modes, the program's run state, the speed slider,
outputs and registers. Register 0 and the 40s are left to the harness's own probes."""


def read_rtde(host: str, fields: dict[str, str], timeout: float = 5.0) -> dict[str, object]:
    """One data package of ``fields`` (name: RTDE type, as the robot must name it) from a fresh
    protocol-2 connection, as a dict."""
    client = RtdeClient(host, timeout=timeout).subscribe(list(fields))
    try:
        if client.types != list(fields.values()):
            raise ConnectionError(f"output types {client.types}")
        return client.data(timeout)
    finally:
        client.close()


# ------------------------------------------------------------------------------ the monitor
class MonitorProcess:
    """``tests/fuzz/monitor.py`` in its own process (see there)."""

    def __init__(self, host: str, *, reference: str | None = None, clients: int = 1,
                 dashboard: bool = True) -> None:  # fmt: skip
        cmd = [sys.executable, "-m", "tests.fuzz.monitor", "--host", host, "--clients",
               str(clients)]  # fmt: skip
        if reference:
            cmd += ["--reference", reference]
        if not dashboard:
            cmd.append("--no-dashboard")
        self.process = subprocess.Popen(
            cmd, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        if not line or not json.loads(line).get("ready"):
            raise RuntimeError("the monitor did not start")

    def _send(self, line: str) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(line + "\n")
        self.process.stdin.flush()

    def mark(self, label: str) -> None:
        self._send(f"mark {label}")

    def reset(self) -> None:
        self._send("reset")

    def figures(self) -> dict[str, Any]:
        self._send("stats")
        assert self.process.stdout is not None
        return json.loads(self.process.stdout.readline())  # type: ignore[no-any-return]

    def close(self) -> dict[str, Any]:
        self._send("quit")
        assert self.process.stdout is not None
        out = json.loads(self.process.stdout.readline())
        self.process.wait(timeout=10)
        return out  # type: ignore[no-any-return]


def build_reference() -> Path | None:
    """``bench/reference_streamer.c`` built once into the temp dir; None without a C compiler."""
    out = Path(tempfile.gettempdir()) / "rtde_emu_reference_streamer"
    src = ROOT / "bench" / "reference_streamer.c"
    if not out.exists() or out.stat().st_mtime < src.stat().st_mtime:
        try:
            subprocess.run(["cc", "-O2", "-pthread", "-o", str(out), str(src)], check=True)
        except (OSError, subprocess.CalledProcessError):
            return None
    return out


def wait_port(host: str, port: int, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with contextlib.suppress(OSError), socket.create_connection((host, port), timeout=0.5):
            return
        time.sleep(0.02)
    raise TimeoutError(f"{host}:{port} does not accept connections")
