"""Generator-based URScript evaluator.

Theory of operation
-------------------
A URScript thread is a Python generator. Each ``yield`` means "this thread is done for
the current 2 ms tick"; the scheduler (``scheduler.py``) resumes every runnable thread
once per tick. Statements and expressions that can wait (a motion, ``sleep``, ``sync``,
``join``, or a call to a user function that can wait) run as generators and are driven
with ``yield from``; everything else runs as plain recursive calls, which is most of the
work and several times faster. Which nodes can wait is computed once per program
(:meth:`Evaluator._analyse`, a fixpoint over the user functions).

Control flow inside a frame is returned, not raised: executing a block returns ``None``
(fall through), :data:`BREAK`, :data:`CONTINUE` or a :class:`ReturnValue`. Only events
that end a thread or the program are exceptions: :class:`HaltProgram`,
:class:`ThreadExit` and :class:`~rtde_emu.script.errors.ScriptRuntimeError`.

Budget: every executed statement and every loop iteration costs one instruction. As on the
controller (URScript manual, "Thread scheduling"), a thread that computes without waiting
uses up its slice of a frame and is suspended until the next one: after
:data:`SLICE_INSTRUCTIONS` instructions in one tick it yields at the next statement or loop
iteration (never inside a critical section), so a loop without ``sync()`` costs the tick
about a millisecond, not the whole budget at once. A thread that runs ``instruction_budget``
instructions without waiting (an infinite loop with no ``sync()``: 200 frames at the default
100,000) stops the program with ``Runtime too much behind``; a call to a function that can
wait (a socket read, a move) counts as waiting even when it returns at once. To be able
to yield there, every ``while`` loop and every recursive user function runs on the generator
path (below). User-function calls may nest :data:`MAX_CALL_DEPTH` deep.

Structs and objects: ``struct(...)`` builds a :class:`~rtde_emu.script.values.Struct`,
``s.name`` reads a member and ``s.name = v`` rebinds ``s`` to a copy with that member
changed (values are immutable). ``obj.method(args)`` always counts as a call that can wait:
the object (an XML-RPC proxy) answers through the robot port, off the tick, and the
thread yields until it has.

Frames: the main program's variables are the globals (one dict per program). Each
function call gets a fresh dict of locals; names were bound to LOCAL or GLOBAL at compile
time, so a lookup is a single dict access.
"""

from __future__ import annotations

import collections
import operator
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

from rtde_emu.script import ast
from rtde_emu.script.api import RobotApi
from rtde_emu.script.builtins import BUILTINS, CONSTANTS, Builtin, call_method, make_plan
from rtde_emu.script.errors import RobotApiError, ScriptRuntimeError, ScriptValueError
from rtde_emu.script.values import (
    ObjectHandle,
    Pose,
    Struct,
    ThreadHandle,
    Value,
    arith,
    compare,
    get_item,
    is_number,
    negate,
    set_item,
    to_float,
    truth,
    type_name,
)

MAX_CALL_DEPTH = 100
"""Deepest nesting of user-function calls in one thread."""

EAGER_BINDINGS = 200
"""Call sites whose arguments an interpreter built off the tick (``bind_ahead``: the one
``Controller.load_script`` builds) binds when it is built (``Evaluator._bind_ahead``), the main
body's first: what a program's first ticks run. The others bind the first time they
run. Two hundred add about 3 ms to the interpreter's build on this machine (15 us each)."""

SLICE_INSTRUCTIONS = 500
"""Instructions one thread runs in one tick before it is suspended to the next (about 0.5 to
1 ms of this evaluator's time: the tick's 2 ms must also hold the physics and the streams)."""

RUNTIME_TOO_MUCH_BEHIND = "Runtime too much behind"

Gen = Generator[None, None, Any]


class HaltProgram(Exception):
    """``halt`` was executed: the whole program ends without error."""


class ThreadExit(Exception):
    """The running thread killed itself."""


@dataclass(slots=True, eq=False)
class ThreadState:
    """Mutable per-thread bookkeeping owned by the scheduler."""

    name: str
    handle: ThreadHandle | None
    gen: Gen | None = None
    alive: bool = True
    ops: int = 0  # instructions since the thread last waited
    slice_end: int = 0  # ``ops`` at which it is suspended in this tick (set by the scheduler)
    preempted: bool = False  # it last yielded because its slice was used up, not to wait
    line: int = 0
    depth: int = 0
    critical: int = 0


class ThreadHost(Protocol):
    """What the evaluator needs from the scheduler for ``run``, ``kill`` and ``join``."""

    def spawn(self, func: ast.FuncDef) -> ThreadHandle: ...

    def is_alive(self, handle: ThreadHandle) -> bool: ...

    def kill_thread(self, handle: ThreadHandle, current: ThreadState) -> None: ...


class _Signal:
    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return self.name


BREAK = _Signal("BREAK")
CONTINUE = _Signal("CONTINUE")


@dataclass(slots=True)
class ReturnValue:
    value: Value | None


@dataclass(slots=True, eq=False)
class Frame:
    locals: dict[str, Value]
    thread: ThreadState


@dataclass(slots=True)
class _Binding:
    """How to bind one call site's arguments (see :func:`make_plan`)."""

    plan: tuple[int | None, ...]
    defaults: tuple[Any, ...]
    builtin: Builtin | None = None
    func: ast.FuncDef | None = None
    param_names: tuple[str, ...] = field(default_factory=tuple)


# Operators that cannot fail on two numbers (``/`` and ``%`` check for zero in values.py).
_NUMBER_OPS: dict[str, Callable[[Any, Any], Any]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}


def _err(message: str, span: ast.Span) -> ScriptRuntimeError:
    return ScriptRuntimeError(message, span.line, span.column)


class Evaluator:
    """Executes one compiled program against a :class:`RobotApi`."""

    def __init__(
        self,
        program: ast.Program,
        api: RobotApi,
        host: ThreadHost,
        instruction_budget: int,
        bind_ahead: bool = False,
    ) -> None:
        self.program = program
        self.api = api
        self.host = host
        self.budget = instruction_budget
        self.globals: dict[str, Value] = {}
        self._bindings: dict[int, _Binding] = {}
        self._yielding: set[int] = set()
        self._analyse()
        if bind_ahead:  # where the interpreter is built off the tick (Controller.load_script)
            self._bind_ahead()
        self._sync_expr: dict[type, Callable[[Any, Frame], Any]] = {
            ast.Literal: self._e_literal,
            ast.Name: self._e_name,
            ast.ListExpr: self._e_list,
            ast.PoseExpr: self._e_pose,
            ast.Index: self._e_index,
            ast.Unary: self._e_unary,
            ast.Binary: self._e_binary,
            ast.Logical: self._e_logical,
            ast.Call: self._e_call,
            ast.Run: self._e_run,
            ast.Member: self._e_member,
            ast.MethodCall: self._e_method,
            ast.StructExpr: self._e_struct,
        }
        self._sync_stmt: dict[type, Callable[[Any, Frame], Any]] = {
            ast.Assign: self._s_assign,
            ast.Declaration: self._s_declaration,
            ast.IndexAssign: self._s_index_assign,
            ast.MemberAssign: self._s_member_assign,
            ast.ExprStmt: self._s_expr,
            ast.If: self._s_if,
            ast.While: self._s_while,
            ast.Return: self._s_return,
            ast.Break: lambda s, f: BREAK,
            ast.Continue: lambda s, f: CONTINUE,
            ast.Halt: self._s_halt,
            ast.EnterCritical: self._s_enter_critical,
            ast.ExitCritical: self._s_exit_critical,
            ast.Kill: self._s_kill,
        }
        self._gen_stmt: dict[type, Callable[[Any, Frame], Gen]] = {
            ast.Assign: self._g_assign,
            ast.Declaration: self._g_declaration,
            ast.IndexAssign: self._g_index_assign,
            ast.MemberAssign: self._g_member_assign,
            ast.ExprStmt: self._g_expr,
            ast.If: self._g_if,
            ast.While: self._g_while,
            ast.Return: self._g_return,
            ast.Join: self._g_join,
        }

    # --- entry points ----------------------------------------------------------------------

    def run_main(self, thread: ThreadState) -> Gen:
        """The main thread: the program body, with the globals as its frame."""
        yield from self._block_g(self.program.body, Frame(self.globals, thread))

    def run_thread(self, func: ast.FuncDef, thread: ThreadState) -> Gen:
        """A ``thread`` definition started by ``run``."""
        yield from self._block_g(func.body, Frame({}, thread))

    # --- static analysis: which nodes can wait -----------------------------------------------

    def _analyse(self) -> None:
        """Mark every node that can wait (its id goes into ``self._yielding``).

        A user function can wait if its body calls a blocking builtin, joins, or calls a
        user function that can wait: found by propagating along the call graph from the
        directly waiting functions, then one marking pass over the whole program.
        """
        funcs = self.program.functions
        callers: dict[str, set[str]] = {name: set() for name in funcs}
        waiting: list[str] = []
        for name, func in funcs.items():
            direct = False
            stack: list[ast.Node] = [*func.body, *func.params]
            while stack:
                node = stack.pop()
                if isinstance(node, ast.Join | ast.MethodCall | ast.While):
                    direct = True  # a loop can be suspended at the end of a slice
                elif isinstance(node, ast.Call):
                    if node.target is ast.CallTarget.USER:
                        callers[node.func].add(name)
                    elif BUILTINS[node.func].blocking:
                        direct = True
                stack.extend(ast.children(node))
            if direct:
                waiting.append(name)
        # a recursive function (one that can reach itself) can compute without end too
        for name in funcs:
            seen: set[str] = set()
            todo = [c for c, callees in callers.items() if name in callees]
            while todo:
                caller = todo.pop()
                if caller == name:
                    waiting.append(name)
                    break
                if caller not in seen:
                    seen.add(caller)
                    todo.extend(c for c, callees in callers.items() if caller in callees)
        waits = set(waiting)
        while waiting:
            for caller in callers[waiting.pop()]:
                if caller not in waits:
                    waits.add(caller)
                    waiting.append(caller)

        out: set[int] = set()

        def mark(node: ast.Node) -> bool:
            y = False
            for child in ast.children(node):
                if mark(child):
                    y = True
            if isinstance(node, ast.Join | ast.MethodCall | ast.While):
                y = True  # an object's method (an XML-RPC call) waits; a loop may be suspended
            elif isinstance(node, ast.Call):
                if node.target is ast.CallTarget.USER:
                    y = y or node.func in waits
                else:
                    y = y or BUILTINS[node.func].blocking
            if y:
                out.add(id(node))
            return y

        for func in funcs.values():
            for node in (*func.body, *func.params):
                mark(node)
        for s in self.program.body:
            mark(s)
        self._yielding = out

    def _bind_ahead(self) -> None:
        """Bind the arguments of the program's call sites now, the main body's first, up to
        ``EAGER_BINDINGS`` of them: the interpreter is built where the program is compiled,
        off the tick, and the ticks that run those calls first then do not bind them. A call
        whose arguments do not bind is left to fail where it runs, with its line and column,
        as ever."""
        todo: collections.deque[ast.Node] = collections.deque(self.program.body)
        for func in self.program.functions.values():
            todo.extend(func.body)
        bound = 0
        while todo and bound < EAGER_BINDINGS:
            node = todo.popleft()
            if isinstance(node, ast.Call):
                bound += 1
                try:
                    self._binding(node)
                except Exception:  # noqa: BLE001, S110 - reported when the call runs
                    pass
            todo.extend(ast.children(node))

    # --- helpers ---------------------------------------------------------------------------

    def _charge(self, s: ast.Stmt, f: Frame) -> None:
        th = f.thread
        th.ops += 1
        th.line = s.span.line
        if th.ops > self.budget:
            raise _err(RUNTIME_TOO_MUCH_BEHIND, s.span)

    def _cond(self, e: ast.Expr, value: Value) -> bool:
        if value is True or value is False:
            return value
        try:
            return truth(value)
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _store(self, target: ast.Name, value: Value | None, f: Frame) -> None:
        if value is None:
            raise _err(
                f"the value assigned to {target.id} is not defined (function without return value)",
                target.span,
            )
        if target.scope is ast.Scope.LOCAL:
            f.locals[target.id] = value
        else:
            self.globals[target.id] = value

    def _binding(self, c: ast.Call) -> _Binding:
        b = self._bindings.get(id(c))
        if b is not None:
            return b
        kw = [k.name for k in c.kwargs]
        if c.target is ast.CallTarget.BUILTIN:
            builtin = BUILTINS[c.func]
            params = [(p.name, not p.required) for p in builtin.params]
            plan = make_plan(c.func, params, len(c.args), kw)
            b = _Binding(plan, tuple(p.default for p in builtin.params), builtin=builtin)
        else:
            func = self.program.functions[c.func]
            params = [(p.name, p.default is not None) for p in func.params]
            plan = make_plan(c.func, params, len(c.args), kw)
            b = _Binding(
                plan,
                tuple(p.default for p in func.params),
                func=func,
                param_names=tuple(p.name for p in func.params),
            )
        self._bindings[id(c)] = b
        return b

    def _bind(self, b: _Binding, pos: list[Any], kws: list[Any], f: Frame) -> tuple[Any, ...]:
        out = []
        for i, slot in enumerate(b.plan):
            if slot is None:
                default = b.defaults[i]
                if b.func is not None:  # user default: an expression, evaluated per call
                    default = self._eval(default, Frame({}, f.thread))
                out.append(default)
            elif slot >= 0:
                out.append(pos[slot])
            else:
                out.append(kws[-1 - slot])
        return tuple(out)

    def _enter(self, c: ast.Call, b: _Binding, args: tuple[Any, ...], f: Frame) -> Frame:
        th = f.thread
        if th.depth >= MAX_CALL_DEPTH:
            raise _err(f"call depth exceeded ({MAX_CALL_DEPTH}) calling {c.func}", c.span)
        th.depth += 1
        return Frame(dict(zip(b.param_names, args, strict=True)), th)

    # --- blocks ----------------------------------------------------------------------------

    def _block(self, stmts: tuple[ast.Stmt, ...], f: Frame) -> Any:
        sync = self._sync_stmt
        for s in stmts:
            self._charge(s, f)
            sig = sync[type(s)](s, f)
            if sig is not None:
                return sig
        return None

    def _block_g(self, stmts: tuple[ast.Stmt, ...], f: Frame) -> Gen:
        sync, gen, waits = self._sync_stmt, self._gen_stmt, self._yielding
        th = f.thread
        for s in stmts:
            if th.ops >= th.slice_end and not th.critical:
                th.preempted = True
                yield  # the slice is used up: the rest of the block runs in the next tick
            self._charge(s, f)
            if id(s) in waits:
                sig = yield from gen[type(s)](s, f)
            else:
                sig = sync[type(s)](s, f)
            if sig is not None:
                return sig
        return None

    # --- statements, plain -------------------------------------------------------------------

    def _s_assign(self, s: ast.Assign, f: Frame) -> None:
        self._store(s.target, self._eval(s.value, f), f)

    def _s_declaration(self, s: ast.Declaration, f: Frame) -> None:
        if s.value is not None:
            self._store(s.target, self._eval(s.value, f), f)

    def _s_index_assign(self, s: ast.IndexAssign, f: Frame) -> None:
        indices = [self._eval(i, f) for i in s.indices]
        self._index_store(s, indices, self._eval(s.value, f), f)

    def _index_store(self, s: ast.IndexAssign, indices: list[Any], value: Any, f: Frame) -> None:
        base = self._e_name(s.target, f)
        try:
            new = set_item(base, indices, value)
        except ScriptValueError as err:
            raise _err(err.message, s.span) from None
        self._store(s.target, new, f)

    def _s_member_assign(self, s: ast.MemberAssign, f: Frame) -> None:
        self._member_store(s, self._eval(s.value, f), f)

    def _member_store(self, s: ast.MemberAssign, value: Any, f: Frame) -> None:
        base = self._e_name(s.target, f)
        if not isinstance(base, Struct):
            raise _err(f"{s.target.id} is a {type_name(base)}, not a struct", s.span)
        try:
            self._store(s.target, base.replace(s.member, value), f)
        except ScriptValueError as err:
            raise _err(err.message, s.span) from None

    def _s_expr(self, s: ast.ExprStmt, f: Frame) -> None:
        self._eval(s.expr, f)

    def _s_if(self, s: ast.If, f: Frame) -> Any:
        for b in s.branches:
            if self._cond(b.cond, self._eval(b.cond, f)):
                return self._block(b.body, f)
        return self._block(s.orelse, f)

    def _s_while(self, s: ast.While, f: Frame) -> Any:
        while True:
            self._charge(s, f)
            if not self._cond(s.cond, self._eval(s.cond, f)):
                return None
            sig = self._block(s.body, f)
            if sig is BREAK:
                return None
            if sig is not None and sig is not CONTINUE:
                return sig

    def _s_return(self, s: ast.Return, f: Frame) -> ReturnValue:
        return ReturnValue(None if s.value is None else self._eval(s.value, f))

    def _s_halt(self, s: ast.Halt, f: Frame) -> None:
        raise HaltProgram()

    def _s_enter_critical(self, s: ast.EnterCritical, f: Frame) -> None:
        f.thread.critical += 1

    def _s_exit_critical(self, s: ast.ExitCritical, f: Frame) -> None:
        if f.thread.critical == 0:
            raise _err("exit_critical without enter_critical", s.span)
        f.thread.critical -= 1

    def _handle(self, e: ast.Expr, value: Value) -> ThreadHandle:
        if not isinstance(value, ThreadHandle):
            raise _err(f"expected a thread handle, got {type_name(value)}", e.span)
        return value

    def _s_kill(self, s: ast.Kill, f: Frame) -> None:
        value = self._eval(s.handle, f)
        if type(value) is int:
            # ``kill h`` of a handle variable still holding its 0 placeholder does nothing:
            # ur_rtde's servo stop kills both servo threads though at most one runs.
            return
        self.host.kill_thread(self._handle(s.handle, value), f.thread)

    # --- statements, waiting ------------------------------------------------------------------
    #
    # Only statements whose subtree can wait come here. Conditions and argument lists
    # still evaluate their parts that cannot wait with the plain _eval, which saves
    # creating a generator per node.

    def _g_assign(self, s: ast.Assign, f: Frame) -> Gen:
        value = yield from self._eval_g(s.value, f)
        self._store(s.target, value, f)

    def _g_declaration(self, s: ast.Declaration, f: Frame) -> Gen:
        if s.value is not None:
            value = yield from self._eval_g(s.value, f)
            self._store(s.target, value, f)

    def _g_index_assign(self, s: ast.IndexAssign, f: Frame) -> Gen:
        indices = yield from self._eval_all_g(s.indices, f)
        value = yield from self._eval_g(s.value, f)
        self._index_store(s, indices, value, f)

    def _g_member_assign(self, s: ast.MemberAssign, f: Frame) -> Gen:
        value = yield from self._eval_g(s.value, f)
        self._member_store(s, value, f)

    def _g_expr(self, s: ast.ExprStmt, f: Frame) -> Gen:
        yield from self._eval_g(s.expr, f)

    def _g_if(self, s: ast.If, f: Frame) -> Gen:
        waits = self._yielding
        for b in s.branches:
            cond = b.cond
            if id(cond) in waits:
                value = yield from self._eval_g(cond, f)
            else:
                value = self._eval(cond, f)
            if self._cond(cond, value):
                return (yield from self._block_g(b.body, f))
        return (yield from self._block_g(s.orelse, f))

    def _g_while(self, s: ast.While, f: Frame) -> Gen:
        cond = s.cond
        cond_waits = id(cond) in self._yielding
        th = f.thread
        while True:
            if th.ops >= th.slice_end and not th.critical:
                th.preempted = True
                yield  # the slice is used up: the next iteration runs in the next tick
            self._charge(s, f)
            value = (yield from self._eval_g(cond, f)) if cond_waits else self._eval(cond, f)
            if not self._cond(cond, value):
                return None
            sig = yield from self._block_g(s.body, f)
            if sig is BREAK:
                return None
            if sig is not None and sig is not CONTINUE:
                return sig

    def _g_return(self, s: ast.Return, f: Frame) -> Gen:
        value = None if s.value is None else (yield from self._eval_g(s.value, f))
        return ReturnValue(value)

    def _g_join(self, s: ast.Join, f: Frame) -> Gen:
        value = yield from self._eval_g(s.handle, f)
        if type(value) is int:
            # like kill: joining a handle variable that still holds its 0 placeholder (the
            # thread was never started) returns at once; UR's External Control script does it
            return
        handle = self._handle(s.handle, value)
        if handle == f.thread.handle:
            raise _err("a thread cannot join itself", s.span)
        while self.host.is_alive(handle):
            yield

    # --- expressions, plain ------------------------------------------------------------------

    def _eval(self, e: ast.Expr, f: Frame) -> Any:
        return self._sync_expr[type(e)](e, f)

    def _e_literal(self, e: ast.Literal, f: Frame) -> Value:
        return cast(Value, e.value)  # a value the resolver folded (resolver._fold)

    def _e_name(self, e: ast.Name, f: Frame) -> Value:
        try:
            if e.scope is ast.Scope.LOCAL:
                return f.locals[e.id]
            if e.scope is ast.Scope.GLOBAL:
                return self.globals[e.id]
            return CONSTANTS[e.id]
        except KeyError:
            raise _err(f"variable {e.id} is not initialized", e.span) from None

    def _e_list(self, e: ast.ListExpr, f: Frame) -> Value:
        return tuple(self._eval(i, f) for i in e.items)

    def _make_pose(self, e: ast.PoseExpr, items: list[Any]) -> Pose:
        try:
            return Pose.of([to_float(v, "pose element") for v in items])
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _e_pose(self, e: ast.PoseExpr, f: Frame) -> Pose:
        return self._make_pose(e, [self._eval(i, f) for i in e.items])

    def _get(self, e: ast.Index, base: Any, indices: list[Any]) -> Value:
        try:
            return get_item(base, indices)
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _e_index(self, e: ast.Index, f: Frame) -> Value:
        base = self._eval(e.base, f)
        return self._get(e, base, [self._eval(i, f) for i in e.indices])

    def _unary(self, e: ast.Unary, v: Any) -> Value:
        try:
            if e.op == "not":
                return not truth(v)
            if e.op == "-":
                return negate(v)
            if not is_number(v):
                raise ScriptValueError(f"unary + not defined for {type_name(v)}")
            return v
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _e_unary(self, e: ast.Unary, f: Frame) -> Value:
        return self._unary(e, self._eval(e.operand, f))

    def _binary(self, e: ast.Binary, a: Any, b: Any) -> Value:
        ta, tb = type(a), type(b)
        if (ta is int or ta is float) and (tb is int or tb is float):
            fast = _NUMBER_OPS.get(e.op)
            if fast is not None:
                return fast(a, b)
        try:
            if e.op in ("+", "-", "*", "/", "%"):
                return arith(e.op, a, b)
            return compare(e.op, a, b)
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _e_binary(self, e: ast.Binary, f: Frame) -> Value:
        return self._binary(e, self._eval(e.left, f), self._eval(e.right, f))

    def _truth(self, e: ast.Expr, v: Any) -> bool:
        if v is True or v is False:
            return v
        try:
            return truth(v)
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _e_logical(self, e: ast.Logical, f: Frame) -> bool:
        left = self._truth(e, self._eval(e.left, f))
        if e.op == "and" and not left:
            return False
        if e.op == "or" and left:
            return True
        right = self._truth(e, self._eval(e.right, f))
        return left != right if e.op == "xor" else right

    def _member(self, e: ast.Member, base: Any) -> Value:
        if not isinstance(base, Struct):
            raise _err(f"cannot read member {e.name} of a {type_name(base)}", e.span)
        try:
            return base.get(e.name)
        except ScriptValueError as err:
            raise _err(err.message, e.span) from None

    def _e_member(self, e: ast.Member, f: Frame) -> Value:
        return self._member(e, self._eval(e.base, f))

    def _e_struct(self, e: ast.StructExpr, f: Frame) -> Struct:
        return self._make_struct(e, [self._eval(v, f) for v in e.values])

    def _make_struct(self, e: ast.StructExpr, values: list[Any]) -> Struct:
        for name, v in zip(e.names, values, strict=True):
            if v is None:
                raise _err(f"struct member {name} has no value", e.span)
        return Struct(e.names, tuple(values))

    def _e_method(self, e: ast.MethodCall, f: Frame) -> Any:
        raise _err(f"{e.name} cannot be called here: it waits", e.span)

    def _g_method(self, e: ast.MethodCall, f: Frame) -> Gen:
        obj = yield from self._eval_g(e.base, f)
        args = yield from self._eval_all_g(e.args, f)
        kwargs = yield from self._eval_all_g(tuple(k.value for k in e.kwargs), f)
        if not isinstance(obj, ObjectHandle):
            raise _err(f"cannot call method {e.name} of a {type_name(obj)}", e.span)
        named = {k.name: v for k, v in zip(e.kwargs, kwargs, strict=True)}
        try:
            return (yield from call_method(self.api, obj, e.name, tuple(args), named))
        except (ScriptValueError, RobotApiError) as err:
            raise _err(err.message, e.span) from None

    def _e_run(self, e: ast.Run, f: Frame) -> ThreadHandle:
        return self.host.spawn(self.program.functions[e.thread])

    def _call_builtin(self, c: ast.Call, b: _Binding, args: tuple[Any, ...]) -> Any:
        assert b.builtin is not None
        if b.builtin.blocking:  # only reachable from a parameter default
            raise _err(f"{c.func} cannot be called here: it waits", c.span)
        try:
            return b.builtin.impl(self.api, args)
        except (ScriptValueError, RobotApiError) as err:
            raise _err(err.message, c.span) from None

    def _e_call(self, c: ast.Call, f: Frame) -> Any:
        b = self._binding(c)
        pos = [self._eval(a, f) for a in c.args]
        kws = [self._eval(k.value, f) for k in c.kwargs]
        args = self._bind(b, pos, kws, f)
        if b.builtin is not None:
            return self._call_builtin(c, b, args)
        assert b.func is not None
        frame = self._enter(c, b, args, f)
        try:
            sig = self._block(b.func.body, frame)
        finally:
            f.thread.depth -= 1
        return sig.value if isinstance(sig, ReturnValue) else None

    # --- expressions, waiting ----------------------------------------------------------------

    def _eval_g(self, e: ast.Expr, f: Frame) -> Gen:
        """Evaluate ``e``, waiting if it contains a waiting call."""
        if id(e) not in self._yielding:
            return self._sync_expr[type(e)](e, f)
        if isinstance(e, ast.Call):
            return (yield from self._g_call(e, f))
        if isinstance(e, ast.MethodCall):
            return (yield from self._g_method(e, f))
        if isinstance(e, ast.Member):
            return self._member(e, (yield from self._eval_g(e.base, f)))
        if isinstance(e, ast.StructExpr):
            return self._make_struct(e, (yield from self._eval_all_g(e.values, f)))
        if isinstance(e, ast.Binary):
            left, right = yield from self._eval_all_g((e.left, e.right), f)
            return self._binary(e, left, right)
        if isinstance(e, ast.Logical):
            left = self._truth(e, (yield from self._eval_g(e.left, f)))
            if e.op == "and" and not left:
                return False
            if e.op == "or" and left:
                return True
            right = self._truth(e, (yield from self._eval_g(e.right, f)))
            return left != right if e.op == "xor" else right
        if isinstance(e, ast.Unary):
            return self._unary(e, (yield from self._eval_g(e.operand, f)))
        if isinstance(e, ast.Index):
            base = yield from self._eval_g(e.base, f)
            return self._get(e, base, (yield from self._eval_all_g(e.indices, f)))
        if isinstance(e, ast.ListExpr):
            return tuple((yield from self._eval_all_g(e.items, f)))
        if isinstance(e, ast.PoseExpr):
            return self._make_pose(e, (yield from self._eval_all_g(e.items, f)))
        raise AssertionError(f"node cannot wait: {e!r}")

    def _eval_all_g(self, items: tuple[ast.Expr, ...], f: Frame) -> Gen:
        """Evaluate ``items`` left to right; only the ones that can wait as generators."""
        waits = self._yielding
        out = []
        for e in items:
            out.append((yield from self._eval_g(e, f)) if id(e) in waits else self._eval(e, f))
        return out

    def _g_call(self, c: ast.Call, f: Frame) -> Gen:
        b = self._binding(c)
        pos = yield from self._eval_all_g(c.args, f)
        kws = yield from self._eval_all_g(tuple(k.value for k in c.kwargs), f)
        args = self._bind(b, pos, kws, f)
        if b.builtin is not None:
            if not b.builtin.blocking:
                return self._call_builtin(c, b, args)
            th = f.thread
            try:
                result = yield from b.builtin.impl(self.api, args)
            except (ScriptValueError, RobotApiError) as err:
                raise _err(err.message, c.span) from None
            # A call that can wait counts as waiting even when it did not have to (a socket
            # read that finds its data already there): the count of instructions run without
            # waiting starts again, the slice of this cycle stays as it was. UR's External
            # Control script reads its reverse socket in a loop, and a driver that sends
            # faster than the control cycle (UR's script_command_interface example) keeps
            # that read from ever waiting: on the controller that loop runs on, here it ran
            # into "Runtime too much behind".
            th.slice_end -= th.ops
            th.ops = 0
            return result
        assert b.func is not None
        frame = self._enter(c, b, args, f)
        try:
            sig = yield from self._block_g(b.func.body, frame)
        finally:
            f.thread.depth -= 1
        return sig.value if isinstance(sig, ReturnValue) else None
