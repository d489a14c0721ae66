"""The mechanisms the fuzz relies on, one at a time, in process (no sockets, no sleeping).

Paced reading (server/intake.py), merged RTDE inputs, the script receiver's bounded calls, the
daemon script worker, connection gates and the file-descriptor plan (server/limits.py), the
summary of repeated log messages (server/logsummary.py), and non-finite RTDE inputs.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import resource
import subprocess
import sys
import threading
import time

import pytest

from rtde_emu.controller.controller import Controller
from rtde_emu.controller.registers import Registers
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.protocol import rtde
from rtde_emu.protocol import script_intake as si
from rtde_emu.server import intake
from rtde_emu.server.base import MAX_QUEUED, BaseConnection, Hub
from rtde_emu.server.dashboard import DashboardServerConnection
from rtde_emu.server.limits import PORT_LIMITS, ConnectionGate, fd_need
from rtde_emu.server.logsummary import SHOWN_PER_CAUSE, RepeatFilter, cause
from rtde_emu.server.realtime import RealtimeConnection
from rtde_emu.server.rtde import RtdeServerConnection
from rtde_emu.server.script_port import HELD_READ_MAX
from rtde_emu.server.worker import DaemonWorker
from tests.server.test_adapters import FakeTransport


async def _connect(
    factory: type[BaseConnection],
) -> tuple[Controller, Hub, BaseConnection, FakeTransport]:
    c = Controller(KinematicPlant())
    hub = Hub(c, asyncio.get_running_loop())
    conn = factory(hub)  # type: ignore[call-arg]
    t = FakeTransport()
    t.protocol = conn
    t.reading = True
    conn.connection_made(t)
    return c, hub, conn, t


# ------------------------------------------------------------------------------ paced reading
def test_a_pipelined_dashboard_flood_is_read_a_turn_at_a_time_and_fully_answered() -> None:
    async def body() -> None:
        c, hub, conn, t = await _connect(DashboardServerConnection)
        t.writes.clear()
        conn.data_received(b"bogus\n" * 20_000)
        # one call handled a bounded share; reading paused while the queue is full
        assert conn._queue.qsize() <= MAX_QUEUED  # type: ignore[attr-defined]
        assert t.reading is False
        other_ran = 0

        async def other_client() -> None:
            nonlocal other_ran
            while len(t.writes) < 20_000:
                other_ran += 1
                await asyncio.sleep(0)

        await asyncio.wait_for(other_client(), 30)
        assert all(w == b"could not understand: 'bogus'\n" for w in t.writes)
        assert len(t.writes) == 20_000 and t.reading is True
        assert other_ran > 20_000 / (intake.UNITS_PER_TURN + MAX_QUEUED)  # the loop was shared

    asyncio.run(body())


def test_dashboard_answers_what_arrived_before_a_half_close_then_closes() -> None:
    async def body() -> None:
        c, hub, conn, t = await _connect(DashboardServerConnection)
        t.writes.clear()
        conn.data_received(b"robotmode\nbogus\nrobotm")
        assert conn.eof_received() is True  # our side stays open for the replies
        for _ in range(50):
            await asyncio.sleep(0)
        assert t.writes == [b"Robotmode: RUNNING\n", b"could not understand: 'bogus'\n"]
        assert t.closed  # the partial last line is dropped, as at any EOF

    asyncio.run(body())


def test_rtde_input_flood_costs_the_tick_one_update_with_the_last_values() -> None:
    async def body() -> None:
        c, hub, conn, t = await _connect(RtdeServerConnection)
        conn.data_received(
            rtde.encode_client_event(rtde.RequestProtocolVersion(version=2))
            + rtde.encode_client_event(rtde.SetupInputs(names=("input_int_register_5",)))
        )
        before = len(c._inbox)  # noqa: SLF001 - what the next tick has to do
        packages = b"".join(
            rtde.encode_client_event(rtde.InputData(1, {"input_int_register_5": i}))
            for i in range(5000)
        )
        conn.data_received(packages)
        while getattr(conn, "_pump_scheduled", False):
            await asyncio.sleep(0)
        assert len(c._inbox) - before == 1  # noqa: SLF001
        assert c.tick().input_int_registers[5] == 4999

    asyncio.run(body())


def test_script_units_wait_in_the_receiver_then_in_the_socket_while_many_compile() -> None:
    async def body() -> None:
        c, hub, conn, t = await _connect(RealtimeConnection)
        gate = threading.Event()
        hub.script_worker.submit(gate.wait)  # the worker is busy: nothing compiles yet
        conn.data_received(b"textmsg(1)\n" * 100)
        # four units wait for the worker; the rest waits in the receiver, and the socket is
        # still read (a client that closes now must not lose what its kernel holds)
        assert conn._compiling == 4 and t.reading is True  # type: ignore[attr-defined]
        line = b"textmsg(2)  # " + b"x" * 1010 + b"\n"  # 1 KiB
        flood = HELD_READ_MAX // len(line) + 1
        for _ in range(flood):
            conn.data_received(line)
        assert t.reading is False  # past the bound: TCP slows the client down
        gate.set()
        deadline = time.monotonic() + 60
        while (conn._compiling or not t.reading) and time.monotonic() < deadline:  # type: ignore[attr-defined]
            await asyncio.sleep(0.01)
        assert t.reading and conn._compiling == 0  # type: ignore[attr-defined]
        assert len(c._inbox) == 100 + flood  # noqa: SLF001 - every unit compiled, none dropped
        hub.script_worker.shutdown(wait=False, cancel_futures=True)

    asyncio.run(body())


def test_script_receiver_splits_a_long_program_in_bounded_calls() -> None:
    rx = si.ScriptReceiver(lines_per_call=100)
    rx.receive_data(b"def big():\n" + b"  x = 1\n" * 1000 + b"end\n")
    results = []
    while (ev := rx.next_event()) is si.BUSY:
        results.append(ev)
    assert len(results) == 10
    assert isinstance(ev, si.ScriptProgram) and ev.text.count("\n") == 1002
    assert rx.next_event() is si.NEED_DATA


# ------------------------------------------------------------------------------ the worker
def test_daemon_worker_runs_in_order_cancels_on_shutdown_and_never_holds_the_exit() -> None:
    w = DaemonWorker("test-worker")
    assert w._thread.daemon  # noqa: SLF001 - the point: exit never joins it
    order: list[int] = []
    gate, started = threading.Event(), threading.Event()
    first = w.submit(lambda: started.set() or gate.wait())
    assert started.wait(5)
    jobs = [w.submit(order.append, i) for i in range(5)]
    w.shutdown(wait=False, cancel_futures=True)
    gate.set()
    first.result(5)
    assert all(j.cancelled() for j in jobs) and order == []
    with pytest.raises(RuntimeError):
        w.submit(print)
    w2 = DaemonWorker("test-worker-2")
    assert [w2.submit(lambda i=i: i).result(5) for i in range(5)] == list(range(5))
    w2.shutdown()


# ------------------------------------------------------------------------------ limits
def test_a_gate_admits_its_limit_and_closes_the_rest_at_once() -> None:
    made: list[object] = []

    class Proto(asyncio.Protocol):
        def connection_made(self, transport: asyncio.BaseTransport) -> None:
            made.append(self)

    gate = ConnectionGate("gripper", 2, Proto)
    transports = [FakeTransport() for _ in range(3)]
    protos = [gate() for _ in transports]
    for p, tr in zip(protos, transports, strict=True):
        p.connection_made(tr)
    assert len(made) == 2 and [tr.closed for tr in transports] == [False, False, True]
    assert transports[2].writes == [] and gate.refused == 1
    protos[0].connection_lost(None)
    protos[0].connection_lost(None)  # counted once
    again, tr = gate(), FakeTransport()
    again.connection_made(tr)
    assert not tr.closed and gate.active == 2


def test_http_over_its_limit_gets_503_before_the_close() -> None:
    gate = ConnectionGate("camera/HTTP", 0, asyncio.Protocol)
    tr = FakeTransport()
    gate().connection_made(tr)
    assert tr.writes[0].startswith(b"HTTP/1.1 503 ") and tr.closed


@pytest.mark.parametrize(("soft", "hard"), [(256, None), (256, 256)])
def test_fd_limit_is_raised_where_allowed_and_the_limits_fit_where_not(
    soft: int, hard: int | None
) -> None:
    hard = hard or resource.getrlimit(resource.RLIMIT_NOFILE)[1]
    if hard < fd_need(PORT_LIMITS) and soft != hard:
        pytest.skip(f"this machine's hard limit ({hard}) is too low to show the raise")
    code = (
        "import json, resource; from rtde_emu.server.limits import raise_fd_limit;"
        f"resource.setrlimit(resource.RLIMIT_NOFILE, ({soft}, {hard}));"
        "p = raise_fd_limit();"
        "print(json.dumps([p.soft, resource.getrlimit(resource.RLIMIT_NOFILE)[0], p.limits,"
        " p.warning()]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    got_soft, now_soft, limits, warning = json.loads(out.stdout)
    assert got_soft == now_soft
    if hard >= fd_need(PORT_LIMITS):
        assert now_soft > soft and limits == PORT_LIMITS and warning is None
    else:
        assert now_soft == 256 and fd_need(limits) <= 256
        assert "open-file limit is 256" in warning and "ulimit -n" in warning


# ------------------------------------------------------------------------------ log summary
def _records(f: RepeatFilter, texts: list[str], name: str = "rtde_emu.x") -> list[bool]:
    return [f.filter(logging.LogRecord(name, logging.INFO, "", 0, "%s", (t,), None)) for t in texts]


def test_repeated_causes_are_shown_a_few_times_per_window_then_summarised_with_a_count() -> None:
    now = [0.0]
    out: list[logging.LogRecord] = []
    f = RepeatFilter(out.append, clock=lambda: now[0])
    shown = _records(
        f, [f"127.0.0.1:{40000 + i} dashboard: unknown command 'x{i}'" for i in range(1000)]
    )
    assert sum(shown) == SHOWN_PER_CAUSE and out == []
    now[0] = 10.5
    f.flush()
    assert len(out) == 1
    text = out[0].getMessage()
    assert "995 more messages held back" in text and "unknown command '*'" in text
    assert _records(f, ["127.0.0.1:1 dashboard: unknown command 'y'"]) == [True]  # new window


def test_random_messages_of_one_logger_are_bounded_too() -> None:
    out: list[logging.LogRecord] = []
    f = RepeatFilter(out.append, clock=lambda: 0.0)
    shown = _records(
        f, [f"peer sent {chr(65 + i % 26) * (i % 7 + 1)}{'q' * (i % 5)}" for i in range(2000)]
    )
    assert sum(shown) <= 50
    f.close()
    assert len(out) == 1 and f.held_total == 2000 - sum(shown)


def test_cause_masks_numbers_and_quoted_parts() -> None:
    assert cause("127.0.0.1:5555 rtde: type 7 (0x07) 'abc'") == "#.#.#.#:# rtde: type # (#) '*'"


# ------------------------------------------------------------------------------ NaN inputs
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_slider_and_analog_outputs_are_refused(bad: float) -> None:
    r = Registers()
    r.apply_rtde_inputs({"speed_slider_mask": 1, "speed_slider_fraction": 0.5})
    r.apply_rtde_inputs({"speed_slider_mask": 1, "speed_slider_fraction": bad})
    assert r.speed_slider == 0.5
    level = list(r.analog_out)
    r.apply_rtde_inputs({"standard_analog_output_mask": 3, "standard_analog_output_type": 0,
                         "standard_analog_output_0": bad, "standard_analog_output_1": bad})  # fmt: skip
    assert r.analog_out == level


# ------------------------------------------------------------------------------ no long pauses
def test_a_worker_job_runs_without_collector_passes_and_a_big_result_is_frozen() -> None:
    code = (
        "import gc, json; from rtde_emu.server.worker import DaemonWorker, FREEZE_AFTER;"
        "w = DaemonWorker(); frozen = gc.get_freeze_count();"
        "inside = w.submit(gc.isenabled).result(5);"
        "small = w.submit(lambda: [[i] for i in range(100)]).result(5);"
        "after_small = gc.get_freeze_count();"
        "big = w.submit(lambda: [[i] for i in range(FREEZE_AFTER * 2)]).result(5);"
        "print(json.dumps([inside, gc.isenabled(), after_small == frozen,"
        " gc.get_freeze_count() > frozen + FREEZE_AFTER]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == [False, True, True, True]


def test_programs_the_tick_lets_go_of_are_released_elsewhere_completely() -> None:
    import gc

    from rtde_emu.controller import program_cache
    from rtde_emu.controller.programs import compile_cached
    from rtde_emu.script import Program
    from rtde_emu.server.worker import release

    c = Controller(KinematicPlant())
    text = "def big():\n  sleep(100)\n" + "  x = [1, 2, 3]\n" * 2000 + "end\n"
    c.load_script(text)
    c.tick()
    c.load_script(text.replace("big", "big2"))
    c.tick()  # replaces the first: the tick does not free it
    retired = c.take_retired()
    assert any(isinstance(r, Program) and r.name == "big" for r in retired)
    compile_cached.cache_clear()  # programs the cache keeps for resends are not free to go
    # the compiled-program cache's writer holds the programs until they are on disk; and
    # gc.get_objects() beside a thread that is building a tuple breaks that tuple
    assert program_cache.flush()
    was = gc.isenabled()
    gc.disable()
    try:
        before = len(gc.get_objects())
        release(retired)
        assert retired == [] and len(gc.get_objects()) < before - 2000 * 5
    finally:
        if was:
            gc.enable()


def test_the_tick_that_starts_a_large_program_does_not_analyse_it() -> None:
    from rtde_emu.script import Interpreter, compile_script

    text = "def big():\n  sleep(100)\n" + "  x = [1, 2, 3]\n" * 5000 + "end\n"
    program = compile_script(text)
    c = Controller(KinematicPlant())
    build, start = [], []
    for _ in range(3):
        t = time.perf_counter()
        Interpreter(program, c.api)  # what the tick used to do
        build.append(time.perf_counter() - t)
        c.load_script(text)
        t = time.perf_counter()
        c.tick()
        start.append(time.perf_counter() - t)
    assert min(start) < min(build) / 2, (start, build)
