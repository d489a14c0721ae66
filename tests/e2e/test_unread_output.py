"""An emulator whose stdout nobody reads (``Popen(stdout=PIPE)``, never read) keeps serving."""

from __future__ import annotations

import socket
import subprocess
import time

import pytest

from rtde_emu.testing import claim_host, spawn, stop_process, wait_serving

pytestmark = pytest.mark.e2e


def test_a_robot_whose_output_nobody_reads_still_answers_after_a_pipe_full_of_it() -> None:
    claim = claim_host()
    proc = spawn(["--host", claim.host, "--no-camera"], stdout=subprocess.PIPE,
                 stderr=subprocess.STDOUT)  # fmt: skip
    try:
        assert wait_serving(proc, [claim.host])
        with (
            socket.create_connection((claim.host, 30003)) as script,
            socket.create_connection((claim.host, 29999), timeout=10.0) as dash,
        ):
            dash.recv(200)
            # each textmsg is a line of the robot's log on its stdout: 3,000 of them are four
            # times what the pipe holds
            script.sendall(
                b"def chatter():\n  i = 0\n  while i < 3000:\n"
                b'    textmsg("a line for a pipe that nobody reads, ", i)\n'
                b"    i = i + 1\n    sync()\n  end\nend\n"
            )
            time.sleep(7.0)  # 3,000 ticks
            dash.sendall(b"robotmode\n")
            assert dash.recv(200) == b"Robotmode: RUNNING\n"
        assert proc.poll() is None
        out = proc.stdout
        assert out is not None
        head = out.read1(1 << 16)  # what was written while nobody read is there to read
        assert b"a line for a pipe that nobody reads" in head
    finally:
        stop_process(proc)
        if proc.stdout is not None:
            proc.stdout.close()
        claim.release()
