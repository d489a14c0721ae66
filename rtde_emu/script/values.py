"""URScript runtime values and the operators on them.

Representation (documented choices):

* ``int`` and ``float`` are Python's. URScript ints are 32-bit; literals beyond that are
  rejected by the parser, arithmetic results are not wrapped.
* ``bool`` is Python's, but it is *not* a number here: ``True + 1`` is an error and
  ``True == 1`` is false, as in URScript's typed model.
* strings are Python ``str``.
* lists are Python **tuples**. URScript lists behave as values (an assignment copies),
  so an immutable representation gives that for free; ``q[3] = x`` rebinds ``q`` to a new
  tuple. A list whose items are all lists is a matrix (``m[i, j]``, ``[[..]] * [[..]]``).
* :class:`Pose` is distinct from a list of 6 numbers: ``movej(pose)`` means inverse
  kinematics, ``movej(list)`` a joint target.
* :class:`ThreadHandle` is what ``run`` returns; it never equals a number, so the
  common ``if h != 0:`` idiom works.
* :class:`Struct` is ``struct(name=value, ...)``: named fields in order, read with
  ``s.name`` or by position ``s[i]``; like lists it is a value (assignment copies).
* :class:`ObjectHandle` is an object the robot holds for the program (an XML-RPC proxy
  from ``rpc_factory``, ...): its methods are called with ``handle.method(args)``.

Strings: ``+`` concatenates two strings (UR's own example programs build popup texts so).

Arithmetic: ``int op int`` stays ``int`` for ``+ - * %``; ``/`` always gives a float
(robot maths is float maths, and integer truncation would silently corrupt a computed
speed or position); ``%`` follows C (the sign of the dividend). Division or modulo by zero
is an error. Lists support element-wise ``+ - * / %`` with a list of the same length or a
scalar; ``matrix * matrix`` and ``matrix * list`` are matrix products.

All failures raise :class:`~rtde_emu.script.errors.ScriptValueError`; the evaluator adds
the source position.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeAlias

from rtde_emu.script.errors import ScriptValueError


@dataclass(frozen=True, slots=True)
class Pose:
    """A URScript pose ``p[x, y, z, rx, ry, rz]`` (metres, rotation vector in radians)."""

    values: tuple[float, float, float, float, float, float]

    @classmethod
    def of(cls, items: Sequence[float]) -> Pose:
        if len(items) != 6:
            raise ScriptValueError(f"a pose has 6 elements, got {len(items)}")
        x, y, z, rx, ry, rz = (float(v) for v in items)
        return cls((x, y, z, rx, ry, rz))

    def as_list(self) -> list[float]:
        return list(self.values)

    def __len__(self) -> int:
        return 6


@dataclass(frozen=True, slots=True)
class ThreadHandle:
    """Handle of a URScript thread started with ``run``."""

    id: int


@dataclass(frozen=True, slots=True)
class Struct:
    """``struct(a=1, b=2)``: field names and values, in the order they were given."""

    names: tuple[str, ...]
    values: tuple[Value, ...]

    @classmethod
    def of(cls, **fields: Value) -> Struct:
        return cls(tuple(fields), tuple(fields.values()))

    def get(self, name: str) -> Value:
        try:
            return self.values[self.names.index(name)]
        except ValueError:
            raise ScriptValueError(f"struct has no member {name}") from None

    def replace(self, name: str, value: Value) -> Struct:
        try:
            i = self.names.index(name)
        except ValueError:
            raise ScriptValueError(f"struct has no member {name}") from None
        return Struct(self.names, self.values[:i] + (value,) + self.values[i + 1 :])


@dataclass(frozen=True, slots=True)
class ObjectHandle:
    """An object the robot holds for the running program (``kind`` says which)."""

    kind: str
    id: int


Value: TypeAlias = (
    "int | float | bool | str | Pose | ThreadHandle | Struct | ObjectHandle | tuple[Value, ...]"
)


def is_number(v: object) -> bool:
    """True for ints and floats (bools are not numbers in URScript)."""
    t = type(v)
    return t is int or t is float


def type_name(v: object) -> str:
    """URScript's name for the type of ``v`` (for error messages)."""
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int):
        return "int"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "string"
    if isinstance(v, Pose):
        return "pose"
    if isinstance(v, ThreadHandle):
        return "thread"
    if isinstance(v, Struct):
        return "struct"
    if isinstance(v, ObjectHandle):
        return v.kind
    if isinstance(v, tuple):
        return "matrix" if is_matrix(v) else "list"
    return "none" if v is None else type(v).__name__


def is_matrix(v: object) -> bool:
    return isinstance(v, tuple) and len(v) > 0 and all(isinstance(r, tuple) for r in v)


# --- conversions used by builtins ------------------------------------------------------


def to_float(v: object, what: str = "argument") -> float:
    if not is_number(v):
        raise ScriptValueError(f"{what} must be a number, got {type_name(v)}")
    return float(v)  # type: ignore[arg-type]


def to_int(v: object, what: str = "argument") -> int:
    if type(v) is not int:
        raise ScriptValueError(f"{what} must be an int, got {type_name(v)}")
    return v


def to_whole(v: object, what: str = "argument") -> int:
    """An int, or a float with a whole value as that int. UR's External Control script hands
    integer arguments on as ``raw / MULT_jointstate`` (2.0, 24.0), which the controller takes
    where the manual asks for an int (force_mode's type, set_tool_voltage); a fraction is not."""
    if type(v) is float and v.is_integer():
        return int(v)
    if type(v) is not int:
        raise ScriptValueError(f"{what} must be an int, got {type_name(v)} {v!r}")
    return v


def to_bool(v: object, what: str = "argument") -> bool:
    if type(v) is not bool:
        raise ScriptValueError(f"{what} must be a bool, got {type_name(v)}")
    return v


def to_pose_list(v: object, what: str = "argument") -> list[float]:
    """A :class:`Pose` as the plain 6-float list the robot API takes."""
    if not isinstance(v, Pose):
        raise ScriptValueError(f"{what} must be a pose, got {type_name(v)}")
    return v.as_list()


def to_vector(v: object, length: int | None = 6, what: str = "argument") -> list[float]:
    """A list (or pose) of numbers as a float list, optionally of a fixed length."""
    if isinstance(v, Pose):
        items: tuple[object, ...] = v.values
    elif isinstance(v, tuple):
        items = v
    else:
        raise ScriptValueError(f"{what} must be a list, got {type_name(v)}")
    if length is not None and len(items) != length:
        raise ScriptValueError(f"{what} must have {length} elements, got {len(items)}")
    return [to_float(x, what) for x in items]


def from_floats(seq: Sequence[float]) -> tuple[float, ...]:
    """A robot API float list as a URScript list value."""
    return tuple(float(x) for x in seq)


# --- truthiness, equality, comparison -------------------------------------------------


def truth(v: object) -> bool:
    """Condition value: a bool, or a number (non-zero is true)."""
    if type(v) is bool:
        return v
    if is_number(v):
        return v != 0
    raise ScriptValueError(f"condition must be a bool, got {type_name(v)}")


def equal(a: object, b: object) -> bool:
    """URScript ``==``: numbers by value, everything else by type and structure."""
    if is_number(a) and is_number(b):
        return a == b
    if type(a) is not type(b):
        return False
    if isinstance(a, tuple):
        assert isinstance(b, tuple)
        return len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, Struct):
        assert isinstance(b, Struct)
        return a.names == b.names and equal(a.values, b.values)
    return a == b


def compare(op: str, a: object, b: object) -> bool:
    if op == "==":
        return equal(a, b)
    if op == "!=":
        return not equal(a, b)
    if not (is_number(a) and is_number(b)):
        raise ScriptValueError(f"cannot compare {type_name(a)} {op} {type_name(b)}")
    x: float = a  # type: ignore[assignment]
    y: float = b  # type: ignore[assignment]
    if op == "<":
        return x < y
    if op == "<=":
        return x <= y
    if op == ">":
        return x > y
    if op == ">=":
        return x >= y
    raise ScriptValueError(f"unknown comparison {op}")


# --- arithmetic ------------------------------------------------------------------------


def _scalar(op: str, a: int | float, b: int | float) -> int | float:
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        if b == 0:
            raise ScriptValueError("division by zero")
        return a / b
    if op == "%":
        if b == 0:
            raise ScriptValueError("modulo by zero")
        if type(a) is int and type(b) is int:
            r = abs(a) % abs(b)
            return r if a >= 0 else -r
        return math.fmod(a, b)
    raise ScriptValueError(f"unknown operator {op}")


def _numbers(row: object, what: str) -> tuple[int | float, ...]:
    if not isinstance(row, tuple) or not all(is_number(x) for x in row):
        raise ScriptValueError(f"{what} must be a list of numbers")
    return row


def _dot(r: tuple[int | float, ...], c: Sequence[int | float]) -> int | float:
    total: int | float = 0
    for x, y in zip(r, c, strict=True):
        total += x * y
    return total


def _matmul(a: tuple[Value, ...], b: tuple[Value, ...]) -> tuple[Value, ...]:
    rows_a = [_numbers(r, "matrix row") for r in a]
    if is_matrix(b):
        rows_b = [_numbers(r, "matrix row") for r in b]
        if any(len(r) != len(rows_b) for r in rows_a) or any(
            len(r) != len(rows_b[0]) for r in rows_b
        ):
            raise ScriptValueError("matrix dimensions do not match for multiplication")
        cols = [tuple(r[j] for r in rows_b) for j in range(len(rows_b[0]))]
        return tuple(tuple(_dot(r, c) for c in cols) for r in rows_a)
    vec = _numbers(b, "vector")
    if any(len(r) != len(vec) for r in rows_a):
        raise ScriptValueError("matrix and list dimensions do not match for multiplication")
    return tuple(_dot(r, vec) for r in rows_a)


def arith(op: str, a: object, b: object) -> Value:
    """Binary ``+ - * / %`` with URScript's number, list and matrix rules."""
    if is_number(a) and is_number(b):
        return _scalar(op, a, b)  # type: ignore[arg-type]
    if op == "+" and isinstance(a, str) and isinstance(b, str):
        return a + b
    if isinstance(a, tuple) and isinstance(b, tuple):
        if op == "*" and is_matrix(a):
            return _matmul(a, b)
        if len(a) != len(b):
            raise ScriptValueError(f"list lengths differ ({len(a)} and {len(b)})")
        return tuple(arith(op, x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, tuple) and is_number(b):
        return tuple(arith(op, x, b) for x in a)
    if is_number(a) and isinstance(b, tuple):
        return tuple(arith(op, a, y) for y in b)
    raise ScriptValueError(f"operator {op} not defined for {type_name(a)} and {type_name(b)}")


def negate(v: object) -> Value:
    if is_number(v):
        return -v  # type: ignore[operator]
    if isinstance(v, tuple):
        return tuple(negate(x) for x in v)
    raise ScriptValueError(f"unary - not defined for {type_name(v)}")


# --- indexing --------------------------------------------------------------------------


def _index(i: object, length: int) -> int:
    if type(i) is not int:
        raise ScriptValueError(f"index must be an int, got {type_name(i)}")
    if not 0 <= i < length:
        raise ScriptValueError(f"index out of bounds: {i} (length {length})")
    return i


def get_item(base: object, indices: Sequence[object]) -> Value:
    """``base[i]`` on a list, pose or string; ``base[i, j]`` on a matrix."""
    if len(indices) == 2:
        if not is_matrix(base):
            raise ScriptValueError(f"[i, j] needs a matrix, got {type_name(base)}")
        assert isinstance(base, tuple)
        row = base[_index(indices[0], len(base))]
        assert isinstance(row, tuple)
        item: Value = row[_index(indices[1], len(row))]
        return item
    if len(indices) != 1:
        raise ScriptValueError(f"too many indices ({len(indices)})")
    if isinstance(base, Pose):
        return base.values[_index(indices[0], 6)]
    if isinstance(base, tuple | str):
        return base[_index(indices[0], len(base))]
    if isinstance(base, Struct):
        return base.values[_index(indices[0], len(base.values))]
    raise ScriptValueError(f"cannot index a {type_name(base)}")


def set_item(base: object, indices: Sequence[object], value: object) -> Value:
    """The value of ``base`` after ``base[i] = value`` (values are immutable)."""
    if len(indices) == 2:
        if not is_matrix(base):
            raise ScriptValueError(f"[i, j] needs a matrix, got {type_name(base)}")
        assert isinstance(base, tuple)
        i = _index(indices[0], len(base))
        row = set_item(base[i], indices[1:], value)
        return base[:i] + (row,) + base[i + 1 :]
    if len(indices) != 1:
        raise ScriptValueError(f"too many indices ({len(indices)})")
    if isinstance(base, Pose):
        i = _index(indices[0], 6)
        items = list(base.values)
        items[i] = to_float(value, "pose element")
        return Pose.of(items)
    if isinstance(base, tuple):
        i = _index(indices[0], len(base))
        return base[:i] + (value,) + base[i + 1 :]
    if isinstance(base, Struct):
        i = _index(indices[0], len(base.values))
        return base.replace(base.names[i], value)  # type: ignore[arg-type]
    raise ScriptValueError(f"cannot assign an element of a {type_name(base)}")


# --- text ------------------------------------------------------------------------------


def format_number(v: int | float) -> str:
    """Numbers as text: ints as digits, floats as the shortest round-tripping repr."""
    if type(v) is int:
        return str(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(float(v))


def to_text(v: object) -> str:
    """``to_str`` / ``textmsg`` rendering of a value."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "True" if v else "False"
    if is_number(v):
        return format_number(v)  # type: ignore[arg-type]
    if isinstance(v, Pose):
        return "p[" + ", ".join(format_number(x) for x in v.values) + "]"
    if isinstance(v, tuple):
        return "[" + ", ".join(to_text(x) for x in v) + "]"
    if isinstance(v, ThreadHandle):
        return f"<thread {v.id}>"
    if isinstance(v, Struct):
        inner = ", ".join(f"{n}={to_text(x)}" for n, x in zip(v.names, v.values, strict=True))
        return f"struct({inner})"
    if isinstance(v, ObjectHandle):
        return f"<{v.kind} {v.id}>"
    raise ScriptValueError(f"cannot convert {type_name(v)} to a string")
