"""Compile step: program shape, scopes, names and calls, checked before anything runs.

Theory of operation
-------------------
:func:`compile_script` parses the text and then makes one pass over the tree that does
what the real controller does at compile/link time:

1. **Program shape.** Top-level text that is only definitions, with at least one ``def``
   or ``sec``, is a program: the first ``def``/``sec`` is the main program (``kind``
   ``"def"``/``"sec"``), the other definitions are helpers. Anything else is a ``"bare"``
   program named ``"script"`` whose body is the top-level statements. Several definitions
   whose first takes parameters cannot be a program: such text is a function library (UR
   publishes its Modbus I/O library so), a bare program that defines them and runs nothing
   (the emulator's choice; a lone ``def`` with parameters is still rejected).
2. **Functions.** Every ``def`` and ``thread`` anywhere in the text (nested ones
   included) is hoisted into one global function table; a name may be defined once.
3. **Globals.** A name is global when it is assigned or declared (``global`` or
   ``local``) at the program's first scope level, or declared ``global`` anywhere (UR's
   rule: "variables on the first scope level are treated as global, even if the local
   qualifier is used").
4. **Scope binding, per function.** Parameters and ``local`` declarations are local. A
   free name binds to an existing global first, else it is local if the function assigns
   it. Nested functions do not see their parent's locals. Every :class:`Name` is
   rewritten with its :class:`Scope`.
5. **Names.** A name that binds nowhere (not a local, global or builtin constant) is
   ``compile_error_name_not_found:<name>:``, as is a call to an unknown function (a builtin
   the controller's software version does not have yet is unknown: ``availability.py``) or a
   ``run`` of something that is not a thread. Calls are checked against the parameter
   lists (too many, unknown keyword, missing).
6. **``p[...]``.** A subscript of the name ``p`` with one or two indices is an index
   (element or matrix read) when ``p`` is bound in that scope; otherwise it is a pose
   literal, which must have 6 elements. So ``def scale_pose(p, f)`` may both read
   ``p[0]`` and build ``p[p[0] * f, ...]``: a 6-index subscript does not exist.

7. **Structs.** A call of ``struct`` (unless the program defines a function of that name)
   becomes a :class:`~rtde_emu.script.ast.StructExpr`: named members only, at least one.
   Member reads and method calls are checked at run time (their base's type is dynamic).

The pass is recursive; nesting deeper than :data:`MAX_NESTING` is rejected, which also
bounds the evaluator's recursion.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType

from rtde_emu.script import ast
from rtde_emu.script.availability import script_has
from rtde_emu.script.builtins import BUILTINS, CONSTANTS, make_plan
from rtde_emu.script.errors import ScriptSyntaxError, ScriptValueError
from rtde_emu.script.parser import parse
from rtde_emu.script.values import Pose
from rtde_emu.versions import Version

MAX_PROGRAM_CHARS = 1_000_000
"""Largest accepted program text (ur_rtde's upload is about 51 kB)."""

MAX_NESTING = 200
"""Deepest accepted nesting of statements and expressions."""


def compile_script(text: str, version: Version | None = None) -> ast.Program:
    """Parse and check URScript text.

    Args:
        text: a ``def``/``sec`` program, or bare statements.
        version: the controller's software version; a builtin that version does not have
            (``script/availability.py``) is an unknown name. None: every builtin.

    Returns:
        The resolved :class:`~rtde_emu.script.ast.Program`.

    Raises:
        ScriptSyntaxError: for parse errors and compile/link errors, with the line and
            column the controller would report.
    """
    if len(text) > MAX_PROGRAM_CHARS:
        raise ScriptSyntaxError(
            f"compile_error_program_too_large:{len(text)} characters, limit {MAX_PROGRAM_CHARS}:",
            1,
            1,
        )
    module = parse(text)
    try:
        return _Resolver(version).program(module)
    except RecursionError:  # backstop; MAX_NESTING normally triggers first
        raise ScriptSyntaxError(f"compile_error_nesting_too_deep:{MAX_NESTING}:", 1, 1) from None


def _fold(e: ast.ListExpr | ast.PoseExpr | ast.Unary) -> ast.Expr:
    """A list, pose or negated number whose parts are constants, as one constant.

    Lists and poses are immutable values (``script/values.py``), so one value can stand for
    every evaluation: ``force_mode(p[0,0,0,0,0,0], [0,0,1,0,0,0], [0,0,-10,0,0,0], 2, ...)``
    in a 500 Hz loop evaluates 5 constants instead of 26 nodes. Folds only what cannot fail:
    a pose of non-numbers stays, so that its error still comes at run time with its position.
    """
    if isinstance(e, ast.Unary):
        v = e.operand.value if isinstance(e.operand, ast.Literal) else None
        if e.op == "-" and type(v) in (int, float):
            return ast.Literal(e.span, -v)  # type: ignore[operator]
        return e
    if not all(isinstance(i, ast.Literal) for i in e.items):
        return e
    values = tuple(i.value for i in e.items)  # type: ignore[union-attr]
    if isinstance(e, ast.ListExpr):
        return ast.Literal(e.span, values)
    if all(type(v) in (int, float) for v in values):
        return ast.Literal(e.span, Pose.of(values))  # type: ignore[arg-type]
    return e


def _error(message: str, span: ast.Span) -> ScriptSyntaxError:
    return ScriptSyntaxError(message, span.line, span.column)


def _nested_blocks(s: ast.Stmt) -> list[tuple[ast.Stmt, ...]]:
    if isinstance(s, ast.If):
        return [b.body for b in s.branches] + [s.orelse]
    if isinstance(s, ast.While):
        return [s.body]
    return []


def _walk_defs(stmts: Sequence[ast.Stmt]) -> Iterator[ast.FuncDef]:
    """Every definition in ``stmts``, nested ones included (pre-order, iterative)."""
    stack = [iter(stmts)]
    while stack:
        s = next(stack[-1], None)
        if s is None:
            stack.pop()
            continue
        if isinstance(s, ast.FuncDef):
            yield s
            stack.append(iter(s.body))
        else:
            stack.extend(iter(b) for b in reversed(_nested_blocks(s)))


def _frame_bindings(stmts: Sequence[ast.Stmt]) -> Iterator[ast.Assign | ast.Declaration]:
    """Assignments and declarations of one frame (not entering nested definitions)."""
    stack = [iter(stmts)]
    while stack:
        s = next(stack[-1], None)
        if s is None:
            stack.pop()
            continue
        if isinstance(s, ast.Assign | ast.Declaration):
            yield s
        else:
            stack.extend(iter(b) for b in reversed(_nested_blocks(s)))


@dataclass(frozen=True, slots=True)
class _Ctx:
    """Where the resolver is: the current frame's locals and loop depth."""

    locals: frozenset[str]
    in_function: bool
    loops: int = 0


class _Resolver:
    def __init__(self, version: Version | None = None) -> None:
        self.version = version
        self.functions: dict[str, ast.FuncDef] = {}
        self.globals: frozenset[str] = frozenset()

    # --- program level -----------------------------------------------------------------

    def program(self, module: ast.Module) -> ast.Program:
        top = module.body
        defs = [s for s in top if isinstance(s, ast.FuncDef)]
        mains = [d for d in defs if d.kind is not ast.FuncKind.THREAD]
        library = len(defs) > 1 and len(defs) == len(top) and bool(mains[0].params if mains else 0)
        if mains and len(defs) == len(top) and not library:
            main: ast.FuncDef | None = mains[0]
            assert main is not None
            if main.params:
                raise _error(f"compile_error_program_with_parameters:{main.name}:", main.span)
            name, kind, span, body = main.name, main.kind.value, main.span, main.body
            helpers = [d for d in _walk_defs(top) if d is not main]
        else:
            main = None
            name, kind, span, body = "script", "bare", module.span, top
            helpers = list(_walk_defs(top))

        for d in helpers:
            if d.kind is ast.FuncKind.SEC:
                raise _error(f"compile_error_nested_program:{d.name}:", d.span)
            if d.name in self.functions:
                raise _error(f"compile_error_name_already_defined:{d.name}:", d.span)
            self.functions[d.name] = d

        names = {b.target.id for b in _frame_bindings(body)}
        names |= {
            b.target.id
            for d in helpers
            for b in _frame_bindings(d.body)
            if isinstance(b, ast.Declaration) and b.kind is ast.DeclKind.GLOBAL
        }
        self.globals = frozenset(names)

        resolved_functions = {d.name: self.function(d) for d in self.functions.values()}
        self.functions = resolved_functions
        main_body = self.block(body, _Ctx(frozenset(), in_function=False), 0)
        return ast.Program(
            name=name,
            kind=kind,
            span=span,
            body=main_body,
            functions=MappingProxyType(resolved_functions),
            globals=self.globals,
        )

    def function(self, d: ast.FuncDef) -> ast.FuncDef:
        params = {p.name for p in d.params}
        declared_local = set()
        assigned = set()
        for b in _frame_bindings(d.body):
            if isinstance(b, ast.Declaration):
                if b.kind is ast.DeclKind.LOCAL:
                    declared_local.add(b.target.id)
            else:
                assigned.add(b.target.id)
        locals_ = frozenset(params | declared_local | (assigned - self.globals))
        ctx = _Ctx(locals_, in_function=True)
        # Defaults are evaluated in the caller's absence: they may only use globals.
        param_ctx = _Ctx(frozenset(), in_function=True)
        new_params = tuple(
            replace(p, default=None if p.default is None else self.expr(p.default, param_ctx, 1))
            for p in d.params
        )
        return replace(d, params=new_params, body=self.block(d.body, ctx, 1), locals=locals_)

    # --- statements ----------------------------------------------------------------------

    def block(self, stmts: Sequence[ast.Stmt], ctx: _Ctx, depth: int) -> tuple[ast.Stmt, ...]:
        return tuple(self.stmt(s, ctx, depth) for s in stmts if not isinstance(s, ast.FuncDef))

    def _depth(self, depth: int, span: ast.Span) -> int:
        if depth > MAX_NESTING:
            raise _error(f"compile_error_nesting_too_deep:{MAX_NESTING}:", span)
        return depth + 1

    def target(self, name: ast.Name, ctx: _Ctx) -> ast.Name:
        """An assignment target: local if the frame owns it, else global."""
        scope = ast.Scope.LOCAL if name.id in ctx.locals else ast.Scope.GLOBAL
        return replace(name, scope=scope)

    def stmt(self, s: ast.Stmt, ctx: _Ctx, depth: int) -> ast.Stmt:
        d = self._depth(depth, s.span)
        if isinstance(s, ast.Assign):
            return replace(s, target=self.target(s.target, ctx), value=self.expr(s.value, ctx, d))
        if isinstance(s, ast.Declaration):
            if s.kind is ast.DeclKind.GLOBAL or not ctx.in_function:
                target = replace(s.target, scope=ast.Scope.GLOBAL)
            else:
                target = replace(s.target, scope=ast.Scope.LOCAL)
            value = None if s.value is None else self.expr(s.value, ctx, d)
            return replace(s, target=target, value=value)
        if isinstance(s, ast.IndexAssign):
            target = self.name(s.target, ctx)
            if not isinstance(target, ast.Name) or target.scope is ast.Scope.CONSTANT:
                raise _error(f"compile_error_name_not_found:{s.target.id}:", s.target.span)
            return replace(
                s,
                target=target,
                indices=self.exprs(s.indices, ctx, d),
                value=self.expr(s.value, ctx, d),
            )
        if isinstance(s, ast.MemberAssign):
            target = self.name(s.target, ctx)
            if target.scope is ast.Scope.CONSTANT:
                raise _error(f"compile_error_name_not_found:{s.target.id}:", s.target.span)
            return replace(s, target=target, value=self.expr(s.value, ctx, d))
        if isinstance(s, ast.ExprStmt):
            expr = self.expr(s.expr, ctx, d)
            assert isinstance(expr, ast.Call | ast.Run | ast.MethodCall | ast.StructExpr)
            if isinstance(expr, ast.StructExpr):
                raise _error("compile_error_struct_used_as_statement:", s.span)
            return replace(s, expr=expr)
        if isinstance(s, ast.If):
            branches = tuple(
                replace(b, cond=self.expr(b.cond, ctx, d), body=self.block(b.body, ctx, d))
                for b in s.branches
            )
            return replace(s, branches=branches, orelse=self.block(s.orelse, ctx, d))
        if isinstance(s, ast.While):
            inner = replace(ctx, loops=ctx.loops + 1)
            return replace(s, cond=self.expr(s.cond, ctx, d), body=self.block(s.body, inner, d))
        if isinstance(s, ast.Return):
            return replace(s, value=None if s.value is None else self.expr(s.value, ctx, d))
        if isinstance(s, ast.Break | ast.Continue):
            if ctx.loops == 0:
                word = "break" if isinstance(s, ast.Break) else "continue"
                raise _error(f"compile_error_{word}_outside_loop:", s.span)
            return s
        if isinstance(s, ast.Kill | ast.Join):
            return replace(s, handle=self.expr(s.handle, ctx, d))
        return s  # Halt, EnterCritical, ExitCritical

    # --- expressions ---------------------------------------------------------------------

    def exprs(self, items: Sequence[ast.Expr], ctx: _Ctx, depth: int) -> tuple[ast.Expr, ...]:
        return tuple(self.expr(e, ctx, depth) for e in items)

    def bound(self, name: str, ctx: _Ctx) -> bool:
        return name in ctx.locals or name in self.globals or name in CONSTANTS

    def name(self, n: ast.Name, ctx: _Ctx) -> ast.Name:
        if n.id in ctx.locals:
            return replace(n, scope=ast.Scope.LOCAL)
        if n.id in self.globals:
            return replace(n, scope=ast.Scope.GLOBAL)
        if n.id in CONSTANTS:
            return replace(n, scope=ast.Scope.CONSTANT)
        raise _error(f"compile_error_name_not_found:{n.id}:", n.span)

    def expr(self, e: ast.Expr, ctx: _Ctx, depth: int) -> ast.Expr:
        d = self._depth(depth, e.span)
        if isinstance(e, ast.Literal):
            return e
        if isinstance(e, ast.Name):
            return self.name(e, ctx)
        if isinstance(e, ast.Index):
            base = e.base
            if (
                isinstance(base, ast.Name)
                and base.id == "p"
                and (not self.bound("p", ctx) or len(e.indices) > 2)
            ):
                if len(e.indices) != 6:
                    raise _error(f"compile_error_pose_needs_6_elements:{len(e.indices)}:", e.span)
                return ast.PoseExpr(e.span, self.exprs(e.indices, ctx, d))
            return replace(e, base=self.expr(base, ctx, d), indices=self.exprs(e.indices, ctx, d))
        if isinstance(e, ast.ListExpr | ast.PoseExpr):
            return _fold(replace(e, items=self.exprs(e.items, ctx, d)))
        if isinstance(e, ast.Unary):
            return _fold(replace(e, operand=self.expr(e.operand, ctx, d)))
        if isinstance(e, ast.Binary | ast.Logical):
            return replace(e, left=self.expr(e.left, ctx, d), right=self.expr(e.right, ctx, d))
        if isinstance(e, ast.Call):
            if e.func == "struct" and e.func not in self.functions:
                return self.struct(e, ctx, d)
            return self.call(e, ctx, d)
        if isinstance(e, ast.Member):
            return replace(e, base=self.expr(e.base, ctx, d))
        if isinstance(e, ast.MethodCall):
            kwargs = tuple(replace(k, value=self.expr(k.value, ctx, d)) for k in e.kwargs)
            return replace(
                e, base=self.expr(e.base, ctx, d), args=self.exprs(e.args, ctx, d), kwargs=kwargs
            )
        if isinstance(e, ast.Run):
            f = self.functions.get(e.thread)
            if f is None or f.kind is not ast.FuncKind.THREAD:
                raise _error(f"compile_error_name_not_found:{e.thread}:", e.span)
            return e
        raise AssertionError(f"unexpected expression node {e!r}")

    def struct(self, e: ast.Call, ctx: _Ctx, depth: int) -> ast.StructExpr:
        """``struct(a=1, b=2)``: only named members, at least one."""
        if e.args or not e.kwargs:
            raise _error("compile_error_struct_needs_named_members:", e.span)
        return ast.StructExpr(
            e.span,
            tuple(k.name for k in e.kwargs),
            tuple(self.expr(k.value, ctx, depth) for k in e.kwargs),
        )

    def call(self, e: ast.Call, ctx: _Ctx, depth: int) -> ast.Call:
        kw_names = [k.name for k in e.kwargs]
        f = self.functions.get(e.func)
        if f is not None:
            if f.kind is ast.FuncKind.THREAD:
                raise _error(f"compile_error_thread_called_as_function:{e.func}:", e.span)
            params = [(p.name, p.default is not None) for p in f.params]
            target = ast.CallTarget.USER
        elif e.func in BUILTINS and script_has(e.func, self.version):
            params = [(p.name, not p.required) for p in BUILTINS[e.func].params]
            target = ast.CallTarget.BUILTIN
        else:
            raise _error(f"compile_error_name_not_found:{e.func}:", e.span)
        try:
            make_plan(e.func, params, len(e.args), kw_names)
        except ScriptValueError as err:
            raise _error(err.message, e.span) from None
        kwargs = tuple(replace(k, value=self.expr(k.value, ctx, depth)) for k in e.kwargs)
        return replace(e, args=self.exprs(e.args, ctx, depth), kwargs=kwargs, target=target)
