"""URScript thread scheduler and the public :class:`Interpreter`.

Theory of operation
-------------------
The controller calls :meth:`Interpreter.step` once per 2 ms tick. A step resumes every
live URScript thread once, in creation order (the main thread first; a thread started by
``run`` during this step is resumed in this step too, after the thread that started it).
Each thread runs until it yields, which is how it says "done for this tick": a motion in
progress, ``sleep``, ``sync`` or ``join``, or the end of its slice of the tick
(``SLICE_INSTRUCTIONS``, evaluator.py).

Critical sections: threads only switch where one yields, so the statements between
``enter_critical`` and ``exit_critical`` that do not wait always run without another thread
in between. A thread that waits inside a section (``sync``, a move, a socket read) lets the
other threads run while it waits: UR's External Control script (ur_client_library, the ROS
drivers) holds a critical section around a blocking socket read in its main loop while its
servo thread calls ``servoj`` inside another one, and both must make progress, as they do
on a real controller.

The program ends when the main thread returns, on ``halt``, on a runtime error (stored in
:attr:`Interpreter.error`) or when :meth:`Interpreter.kill` is called; all threads end with
it. Invariants: ``finished`` never goes back to false, and once finished no URScript code
runs again.
"""

from __future__ import annotations

from rtde_emu.script import ast
from rtde_emu.script.api import RobotApi
from rtde_emu.script.errors import ScriptRuntimeError
from rtde_emu.script.evaluator import (
    SLICE_INSTRUCTIONS,
    Evaluator,
    HaltProgram,
    ThreadExit,
    ThreadState,
)
from rtde_emu.script.values import ThreadHandle


class Interpreter:
    """Runs one compiled :class:`~rtde_emu.script.ast.Program`, one tick per ``step()``.

    Args:
        program: the result of :func:`rtde_emu.script.compile_script`.
        api: the robot the program controls.
        instruction_budget: statements one thread may execute without waiting (over as
            many ticks as its slices take) before the program stops with ``Runtime too much
            behind``.
    """

    def __init__(
        self,
        program: ast.Program,
        api: RobotApi,
        *,
        instruction_budget: int = 100_000,
        bind_ahead: bool = False,
    ) -> None:
        if instruction_budget < 1:
            raise ValueError("instruction_budget must be positive")
        self.program = program
        self._evaluator = Evaluator(program, api, self, instruction_budget, bind_ahead)
        self._main = ThreadState(program.name, None)
        self._main.gen = self._evaluator.run_main(self._main)
        self._threads: list[ThreadState] = [self._main]
        self._by_id: dict[int, ThreadState] = {}
        self._next_id = 1
        self._finished = False
        self._error: ScriptRuntimeError | None = None

    # --- public API ------------------------------------------------------------------------

    @property
    def finished(self) -> bool:
        """The program has ended (normally, by ``halt``, by an error or by :meth:`kill`)."""
        return self._finished

    @property
    def error(self) -> ScriptRuntimeError | None:
        """The runtime error that ended the program, if any."""
        return self._error

    @property
    def current_line(self) -> int:
        """Source line of the statement the main thread is executing (0 before start)."""
        return self._main.line

    @property
    def thread_count(self) -> int:
        """Live URScript threads, the main thread included."""
        return sum(1 for t in self._threads if t.alive)

    def step(self) -> None:
        """Advance the program by one controller tick."""
        if self._finished:
            return
        threads = self._threads
        i = 0
        while i < len(threads):
            th = threads[i]
            i += 1
            if not th.alive:
                continue
            if th.preempted:  # suspended at the end of its slice: its instructions add up
                th.preempted = False
            else:  # it waited (a move, sync, sleep...): the count starts again
                th.ops = 0
            th.slice_end = th.ops + SLICE_INSTRUCTIONS
            gen = th.gen
            assert gen is not None
            try:
                next(gen)
            except StopIteration:
                self._end(th)
                if th is self._main:
                    self._finish(None)
                    return
                continue
            except ThreadExit:
                self._end(th)
                continue
            except HaltProgram:
                self._finish(None)
                return
            except ScriptRuntimeError as err:
                self._finish(err)
                return
            except RecursionError:
                self._finish(ScriptRuntimeError("call stack too deep", th.line, 1))
                return
            except Exception as err:  # a bug below us must not take the controller down
                self._finish(
                    ScriptRuntimeError(f"internal error: {type(err).__name__}: {err}", th.line, 1)
                )
                return
        if any(not t.alive for t in threads):
            self._threads = [t for t in threads if t.alive]

    def kill(self) -> None:
        """Stop every thread now (the controller stops the motion itself)."""
        self._finish(None)

    # --- ThreadHost, used by the evaluator -------------------------------------------------------

    def spawn(self, func: ast.FuncDef) -> ThreadHandle:
        handle = ThreadHandle(self._next_id)
        self._next_id += 1
        th = ThreadState(func.name, handle)
        th.gen = self._evaluator.run_thread(func, th)
        self._threads.append(th)
        self._by_id[handle.id] = th
        return handle

    def is_alive(self, handle: ThreadHandle) -> bool:
        th = self._by_id.get(handle.id)
        return th is not None and th.alive

    def kill_thread(self, handle: ThreadHandle, current: ThreadState) -> None:
        th = self._by_id.get(handle.id)
        if th is None or not th.alive:
            return
        if th is current:
            raise ThreadExit()
        self._end(th)
        assert th.gen is not None
        th.gen.close()

    # --- internals -----------------------------------------------------------------------------

    def _end(self, th: ThreadState) -> None:
        th.alive = False
        if th.handle is not None:
            self._by_id.pop(th.handle.id, None)

    def _finish(self, error: ScriptRuntimeError | None) -> None:
        if self._finished:
            return
        self._finished = True
        self._error = error
        for th in self._threads:
            if th.alive:
                th.alive = False
                if th.gen is not None:
                    th.gen.close()
        self._threads = []
        self._by_id.clear()
