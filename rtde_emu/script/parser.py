"""URScript text -> raw :mod:`rtde_emu.script.ast` tree.

Theory of operation
-------------------
The grammar (``urscript.lark``) is loaded once per process into an LALR(1) parser with
the basic lexer. The :class:`_Builder` transformer is handed to lark itself, so every
rule is turned into an AST node the moment it is reduced: no lark tree is ever built and
no recursion is needed, however deeply the source nests.

A small post-lexer (:class:`_ReturnMarker`) resolves the only newline-sensitive spot of
the language: ``return`` followed by a token on a later line (or by a token that cannot
start an expression, such as ``end``) is a bare return.

Errors: every lark ``UnexpectedInput`` becomes a :class:`ScriptSyntaxError` with the
line and column of the offending token, and the message
``syntax_error_on_line:<line>:<token>:``. The tree returned here is unresolved; see
``resolver.py`` for scopes, names and ``p[...]``.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from rtde_emu.script import ast
from rtde_emu.script.errors import ScriptSyntaxError

GRAMMAR_PATH = Path(__file__).with_name("urscript.lark")

INT_MAX = 2**31 - 1
"""URScript ints are 32-bit signed; larger integer literals are rejected."""

# Token types that can start an expression: after RETURN they make it `return <expr>`.
_EXPR_START = frozenset(
    {
        "NAME",
        "INT",
        "FLOAT",
        "STRING",
        "TRUE",
        "TRUE_LOWER",
        "FALSE",
        "FALSE_LOWER",
        "LSQB",
        "LPAR",
        "MINUS",
        "PLUS",
        "NOT",
        "RUN",
    }
)


class _ReturnMarker:
    """Post-lexer: ``RETURN`` without an operand on the same line -> ``BARE_RETURN``."""

    always_accept: tuple[str, ...] = ()

    def process(self, stream: Iterator[Token]) -> Iterator[Token]:
        pending: Token | None = None
        for tok in stream:
            if pending is not None:
                if tok.line == pending.line and tok.type in _EXPR_START:
                    yield pending
                else:
                    yield Token.new_borrow_pos("BARE_RETURN", pending.value, pending)
                pending = None
            if tok.type == "RETURN":
                pending = tok
                continue
            yield tok
        if pending is not None:
            yield Token.new_borrow_pos("BARE_RETURN", pending.value, pending)


def _span(item: Any) -> ast.Span:
    if isinstance(item, Token):
        return ast.Span(item.line or 1, item.column or 1)
    span = item.span
    assert isinstance(span, ast.Span)
    return span


def _syntax_error(message: str, item: Any) -> ScriptSyntaxError:
    span = _span(item)
    return ScriptSyntaxError(message, span.line, span.column)


class _Builder(Transformer[Token, ast.Module]):
    """Callbacks named after grammar rules; each returns the AST for that rule."""

    # --- structure -------------------------------------------------------------------

    def start(self, c: list[Any]) -> ast.Module:
        return ast.Module(ast.Span(1, 1), c[0])

    def block(self, c: list[Any]) -> tuple[ast.Stmt, ...]:
        return tuple(c)

    def funcdef(self, c: list[Any]) -> ast.FuncDef:
        kw, name = c[0], c[1]
        kind = ast.FuncKind(str(kw))
        if kind is ast.FuncKind.DEF:
            params = c[2] or ()
            body = c[3]
        else:
            params = ()
            body = c[2]
        return ast.FuncDef(_span(kw), kind, str(name), params, body)

    def params(self, c: list[ast.Param]) -> tuple[ast.Param, ...]:
        seen: set[str] = set()
        for p in c:
            if p.name in seen:
                raise _syntax_error(f"compile_error_duplicate_parameter:{p.name}:", p)
            seen.add(p.name)
        return tuple(c)

    def param(self, c: list[Any]) -> ast.Param:
        return ast.Param(_span(c[0]), str(c[0]), c[1])

    # --- statements ------------------------------------------------------------------

    def if_stmt(self, c: list[Any]) -> ast.If:
        first = ast.IfBranch(_span(c[0]), c[1], c[2])
        elifs = [b for b in c[3:-1]]
        orelse = c[-1] if c[-1] is not None else ()
        return ast.If(_span(c[0]), (first, *elifs), orelse)

    def elif_clause(self, c: list[Any]) -> ast.IfBranch:
        return ast.IfBranch(_span(c[0]), c[1], c[2])

    def else_clause(self, c: list[Any]) -> tuple[ast.Stmt, ...]:
        body: tuple[ast.Stmt, ...] = c[0]
        return body

    def while_stmt(self, c: list[Any]) -> ast.While:
        return ast.While(_span(c[0]), c[1], c[2])

    def return_stmt(self, c: list[Any]) -> ast.Return:
        return ast.Return(_span(c[0]), c[1])

    def bare_return(self, c: list[Any]) -> ast.Return:
        return ast.Return(_span(c[0]), None)

    def break_stmt(self, c: list[Any]) -> ast.Break:
        return ast.Break(_span(c[0]))

    def continue_stmt(self, c: list[Any]) -> ast.Continue:
        return ast.Continue(_span(c[0]))

    def halt_stmt(self, c: list[Any]) -> ast.Halt:
        return ast.Halt(_span(c[0]))

    def enter_critical(self, c: list[Any]) -> ast.EnterCritical:
        return ast.EnterCritical(_span(c[0]))

    def exit_critical(self, c: list[Any]) -> ast.ExitCritical:
        return ast.ExitCritical(_span(c[0]))

    def kill_stmt(self, c: list[Any]) -> ast.Kill:
        return ast.Kill(_span(c[0]), c[1])

    def join_stmt(self, c: list[Any]) -> ast.Join:
        return ast.Join(_span(c[0]), c[1])

    def assign(self, c: list[Any]) -> ast.Assign:
        target = ast.Name(_span(c[0]), str(c[0]))
        return ast.Assign(target.span, target, c[1])

    def index_assign(self, c: list[Any]) -> ast.IndexAssign:
        target = ast.Name(_span(c[0]), str(c[0]))
        return ast.IndexAssign(target.span, target, c[1], c[2])

    def member_assign(self, c: list[Any]) -> ast.MemberAssign:
        target = ast.Name(_span(c[0]), str(c[0]))
        return ast.MemberAssign(target.span, target, str(c[1]), c[2])

    def method_stmt(self, c: list[Any]) -> ast.ExprStmt:
        base = ast.Name(_span(c[0]), str(c[0]))
        call = self._method(base, c[1], c[2])
        return ast.ExprStmt(call.span, call)

    def declaration(self, c: list[Any]) -> ast.Declaration:
        kind = ast.DeclKind(str(c[0]))
        target = ast.Name(_span(c[1]), str(c[1]))
        return ast.Declaration(_span(c[0]), kind, target, c[2])

    def call_stmt(self, c: list[Any]) -> ast.ExprStmt:
        return ast.ExprStmt(c[0].span, c[0])

    def run_stmt(self, c: list[Any]) -> ast.ExprStmt:
        return ast.ExprStmt(c[0].span, c[0])

    # --- expressions -----------------------------------------------------------------

    def logical(self, c: list[Any]) -> ast.Logical:
        return ast.Logical(_span(c[1]), str(c[1]), c[0], c[2])

    def binary(self, c: list[Any]) -> ast.Binary:
        return ast.Binary(_span(c[1]), str(c[1]), c[0], c[2])

    def unary(self, c: list[Any]) -> ast.Unary:
        return ast.Unary(_span(c[0]), str(c[0]), c[1])

    def index(self, c: list[Any]) -> ast.Index:
        return ast.Index(c[0].span, c[0], c[1])

    def name(self, c: list[Any]) -> ast.Name:
        return ast.Name(_span(c[0]), str(c[0]))

    def int_lit(self, c: list[Any]) -> ast.Literal:
        text = str(c[0])
        if len(text) > 10 or int(text) > INT_MAX:
            raise _syntax_error(f"compile_error_integer_out_of_range:{text}:", c[0])
        return ast.Literal(_span(c[0]), int(text))

    def float_lit(self, c: list[Any]) -> ast.Literal:
        return ast.Literal(_span(c[0]), float(str(c[0])))

    def string_lit(self, c: list[Any]) -> ast.Literal:
        return ast.Literal(_span(c[0]), str(c[0])[1:-1])

    def bool_lit(self, c: list[Any]) -> ast.Literal:
        return ast.Literal(_span(c[0]), str(c[0]) in ("True", "true"))

    def list_lit(self, c: list[Any]) -> ast.ListExpr:
        return ast.ListExpr(_span(c[0]), c[1] or ())

    def exprs(self, c: list[Any]) -> tuple[ast.Expr, ...]:
        return tuple(c)

    def member(self, c: list[Any]) -> ast.Member:
        return ast.Member(_span(c[1]), c[0], str(c[1]))

    def method_call(self, c: list[Any]) -> ast.MethodCall:
        return self._method(c[0], c[1], c[2])

    def _method(self, base: ast.Expr, name: Token, arglist: Any) -> ast.MethodCall:
        args, kwargs = self._split_args(arglist)
        return ast.MethodCall(_span(name), base, str(name), args, kwargs)

    @staticmethod
    def _split_args(arglist: Any) -> tuple[tuple[ast.Expr, ...], tuple[ast.Keyword, ...]]:
        args: list[ast.Expr] = []
        kwargs: list[ast.Keyword] = []
        for a in arglist or ():
            if isinstance(a, ast.Keyword):
                if any(k.name == a.name for k in kwargs):
                    raise _syntax_error(f"compile_error_duplicate_argument:{a.name}:", a)
                kwargs.append(a)
            elif kwargs:
                raise _syntax_error("compile_error_positional_after_keyword_argument:", a)
            else:
                args.append(a)
        return tuple(args), tuple(kwargs)

    def call(self, c: list[Any]) -> ast.Call:
        args, kwargs = self._split_args(c[1])
        return ast.Call(_span(c[0]), str(c[0]), args, kwargs)

    def args(self, c: list[Any]) -> list[Any]:
        return c

    def kwarg(self, c: list[Any]) -> ast.Keyword:
        return ast.Keyword(_span(c[0]), str(c[0]), c[1])

    def run(self, c: list[Any]) -> ast.Run:
        return ast.Run(_span(c[0]), str(c[1]))


@cache
def _parser() -> Lark:
    return Lark(
        GRAMMAR_PATH.read_text(encoding="utf-8"),
        parser="lalr",
        lexer="basic",
        postlex=_ReturnMarker(),
        transformer=_Builder(),
        maybe_placeholders=True,
        # Lark's own cache of the LALR tables in the temp directory (keyed by the grammar,
        # the options and Lark's version; a file it cannot read or write is rebuilt): 0.02 s
        # instead of 0.2 s in every emulator process after the first
        cache=True,
    )


def _end_position(text: str) -> tuple[int, int]:
    line = text.count("\n") + 1
    column = len(text) - (text.rfind("\n") + 1) + 1
    return line, column


def _convert(err: UnexpectedInput, text: str) -> ScriptSyntaxError:
    if isinstance(err, UnexpectedToken) and err.token.type != "$END":
        tok = err.token
        shown = "return" if tok.type == "BARE_RETURN" else str(tok)
        return ScriptSyntaxError(f"syntax_error_on_line:{tok.line}:{shown}:", tok.line, tok.column)
    if isinstance(err, UnexpectedCharacters):
        pos = err.pos_in_stream
        ch = text[pos] if pos is not None and 0 <= pos < len(text) else ""
        return ScriptSyntaxError(f"syntax_error_on_line:{err.line}:{ch}:", err.line, err.column)
    assert isinstance(err, UnexpectedToken | UnexpectedEOF)
    line, column = _end_position(text)
    return ScriptSyntaxError(f"syntax_error_on_line:{line}:<end of program>:", line, column)


def parse(text: str) -> ast.Module:
    """Parse URScript text into an unresolved :class:`~rtde_emu.script.ast.Module`.

    Raises:
        ScriptSyntaxError: with the line and column of the offending token.
    """
    try:
        module = _parser().parse(text)
    except UnexpectedInput as err:
        raise _convert(err, text) from None
    assert isinstance(module, ast.Module)
    return module
