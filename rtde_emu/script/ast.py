"""Typed, immutable URScript syntax tree.

Theory of operation
-------------------
``parser.py`` builds these nodes straight from the LALR parse (no intermediate lark tree).
``resolver.py`` then rewrites the tree once: every :class:`Name` gets its :class:`Scope`,
every :class:`Call` its :class:`CallTarget`, and ``p[...]`` subscripts of an unbound ``p``
become :class:`PoseExpr`. The evaluator only ever sees resolved trees, wrapped in a
:class:`Program`.

Every node carries a :class:`Span` (1-based line and column of its first token), which
is what error messages and ``script_control_line`` report. Nodes are frozen, slotted
dataclasses; collections are tuples, so a tree can be shared between interpreters.
"""

from __future__ import annotations

import enum
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import TypeAlias


@dataclass(frozen=True, slots=True)
class Span:
    """Position of a node's first token (1-based, as UR reports it)."""

    line: int
    column: int


class Scope(enum.Enum):
    """Where a name lives, decided at compile time."""

    UNRESOLVED = "unresolved"
    LOCAL = "local"
    GLOBAL = "global"
    CONSTANT = "constant"


class CallTarget(enum.Enum):
    """What a call invokes, decided at compile time."""

    UNRESOLVED = "unresolved"
    BUILTIN = "builtin"
    USER = "user"


class FuncKind(enum.Enum):
    """The three kinds of ``... end`` definitions."""

    DEF = "def"
    THREAD = "thread"
    SEC = "sec"


class DeclKind(enum.Enum):
    """Scope qualifier of a declaration."""

    GLOBAL = "global"
    LOCAL = "local"


# --- expressions ---------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Literal:
    """A number, boolean or string literal; after resolution also a constant the resolver
    folded (a negated number, a list or pose of constants: immutable values, see
    ``script/values.py``), evaluated once at compile time instead of on every pass."""

    span: Span
    value: object


@dataclass(frozen=True, slots=True)
class Name:
    """A variable reference."""

    span: Span
    id: str
    scope: Scope = Scope.UNRESOLVED


@dataclass(frozen=True, slots=True)
class ListExpr:
    """``[a, b, ...]``: a list (a matrix when its items are lists)."""

    span: Span
    items: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class PoseExpr:
    """``p[x, y, z, rx, ry, rz]``: a pose literal with expression elements."""

    span: Span
    items: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Index:
    """``base[i]`` or ``base[i, j]`` (matrix element)."""

    span: Span
    base: Expr
    indices: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Unary:
    """``-x``, ``+x`` or ``not x``."""

    span: Span
    op: str
    operand: Expr


@dataclass(frozen=True, slots=True)
class Binary:
    """Arithmetic (``+ - * / %``) and comparison (``== != < <= > >=``) operators."""

    span: Span
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Logical:
    """``and`` / ``or`` (short-circuit) and ``xor``."""

    span: Span
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Keyword:
    """A keyword argument ``name=value`` of a call."""

    span: Span
    name: str
    value: Expr


@dataclass(frozen=True, slots=True)
class Call:
    """``func(args..., kw=value...)``."""

    span: Span
    func: str
    args: tuple[Expr, ...]
    kwargs: tuple[Keyword, ...]
    target: CallTarget = CallTarget.UNRESOLVED


@dataclass(frozen=True, slots=True)
class Member:
    """``base.name``: a struct member."""

    span: Span
    base: Expr
    name: str


@dataclass(frozen=True, slots=True)
class MethodCall:
    """``base.name(args...)``: a method of an object (an XML-RPC proxy's remote function)."""

    span: Span
    base: Expr
    name: str
    args: tuple[Expr, ...]
    kwargs: tuple[Keyword, ...]


@dataclass(frozen=True, slots=True)
class StructExpr:
    """``struct(name=value, ...)``: built by the resolver from the call of ``struct``."""

    span: Span
    names: tuple[str, ...]
    values: tuple[Expr, ...]


@dataclass(frozen=True, slots=True)
class Run:
    """``run thread_name()``: start a thread, evaluates to its handle."""

    span: Span
    thread: str


Expr: TypeAlias = (
    Literal
    | Name
    | ListExpr
    | PoseExpr
    | Index
    | Unary
    | Binary
    | Logical
    | Call
    | Run
    | Member
    | MethodCall
    | StructExpr
)


# --- statements ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Assign:
    """``name = value``."""

    span: Span
    target: Name
    value: Expr


@dataclass(frozen=True, slots=True)
class Declaration:
    """``global name = value`` / ``local name = value`` (the value is optional)."""

    span: Span
    kind: DeclKind
    target: Name
    value: Expr | None


@dataclass(frozen=True, slots=True)
class IndexAssign:
    """``name[i] = value`` or ``name[i, j] = value``."""

    span: Span
    target: Name
    indices: tuple[Expr, ...]
    value: Expr


@dataclass(frozen=True, slots=True)
class MemberAssign:
    """``name.member = value`` (a struct member)."""

    span: Span
    target: Name
    member: str
    value: Expr


@dataclass(frozen=True, slots=True)
class ExprStmt:
    """A call, method call or ``run`` used as a statement."""

    span: Span
    expr: Call | Run | MethodCall


@dataclass(frozen=True, slots=True)
class IfBranch:
    """One ``if``/``elif`` condition and its block."""

    span: Span
    cond: Expr
    body: tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class If:
    """``if ... elif ... else ... end``; ``orelse`` is empty when there is no ``else``."""

    span: Span
    branches: tuple[IfBranch, ...]
    orelse: tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class While:
    """``while cond: ... end``."""

    span: Span
    cond: Expr
    body: tuple[Stmt, ...]


@dataclass(frozen=True, slots=True)
class Return:
    """``return`` or ``return value``."""

    span: Span
    value: Expr | None


@dataclass(frozen=True, slots=True)
class Break:
    span: Span


@dataclass(frozen=True, slots=True)
class Continue:
    span: Span


@dataclass(frozen=True, slots=True)
class Halt:
    """``halt``: end the whole program."""

    span: Span


@dataclass(frozen=True, slots=True)
class EnterCritical:
    span: Span


@dataclass(frozen=True, slots=True)
class ExitCritical:
    span: Span


@dataclass(frozen=True, slots=True)
class Kill:
    """``kill handle``."""

    span: Span
    handle: Expr


@dataclass(frozen=True, slots=True)
class Join:
    """``join handle``: wait until the thread has finished."""

    span: Span
    handle: Expr


@dataclass(frozen=True, slots=True)
class Param:
    """A function parameter, with an optional default value."""

    span: Span
    name: str
    default: Expr | None


@dataclass(frozen=True, slots=True)
class FuncDef:
    """``def``/``thread``/``sec`` definition.

    ``locals`` is filled by the resolver: the names bound in the function's own frame
    (parameters, ``local`` declarations and assigned names that are not globals).
    """

    span: Span
    kind: FuncKind
    name: str
    params: tuple[Param, ...]
    body: tuple[Stmt, ...]
    locals: frozenset[str] = frozenset()


Stmt: TypeAlias = (
    Assign
    | Declaration
    | IndexAssign
    | MemberAssign
    | ExprStmt
    | If
    | While
    | Return
    | Break
    | Continue
    | Halt
    | EnterCritical
    | ExitCritical
    | Kill
    | Join
    | FuncDef
)


@dataclass(frozen=True, slots=True)
class Module:
    """The raw parse of one script text: its top-level statements."""

    span: Span
    body: tuple[Stmt, ...]


def _empty_functions() -> Mapping[str, FuncDef]:
    return MappingProxyType({})


@dataclass(frozen=True, slots=True)
class Program:
    """A compiled, name-resolved program ready for :class:`~rtde_emu.script.Interpreter`.

    Attributes:
        name: the ``def``/``sec`` name, or ``"script"`` for bare statements.
        kind: ``"def"``, ``"sec"`` or ``"bare"``.
        body: the statements of the main thread.
        functions: every ``def`` and ``thread`` in the text, by name (all are global).
        globals: every global variable name.
    """

    name: str
    kind: str
    span: Span
    body: tuple[Stmt, ...]
    functions: Mapping[str, FuncDef] = field(default_factory=_empty_functions)
    globals: frozenset[str] = frozenset()


Node: TypeAlias = Expr | Stmt | Keyword | IfBranch | Param


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def children(node: Node) -> Iterator[Node]:
    """The direct child nodes of ``node``, in source order."""
    names = _FIELD_NAMES.get(type(node))
    if names is None:
        names = tuple(f.name for f in fields(node) if f.name != "span")
        _FIELD_NAMES[type(node)] = names
    for name in names:
        value = getattr(node, name)
        if isinstance(value, tuple):
            for item in value:
                if hasattr(item, "span"):
                    yield item
        elif hasattr(value, "span"):
            yield value
