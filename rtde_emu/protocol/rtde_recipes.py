"""RTDE recipes: the output and input recipes a connection set up, and their compiled codecs.

:class:`OutputRecipe` and :class:`InputRecipe` are what the connection replied to its client.
:class:`CompiledOutputs` packs a :class:`~rtde_emu.state.RobotState` into an output package's
values with one ``struct.Struct`` (shared, with the last package it encoded, by every connection
with the same recipe: :func:`compiled_outputs_for`); :class:`CompiledInputs` decodes an input
package's values by name. A value the state holds out of its wire range is coerced on the way
out (clamped or converted, never raising).
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Final

from rtde_emu.protocol.rtde_fields import OUTPUT_FIELDS, RTDE_TYPES, Getter, RtdeField
from rtde_emu.protocol.rtde_packets import HEADER, HEADER_SIZE, OUTPUT_RECIPE_ID, PacketType
from rtde_emu.state import RobotState

__all__ = [
    "CompiledInputs",
    "CompiledOutputs",
    "InputRecipe",
    "OutputRecipe",
    "compiled_outputs_for",
    "struct_for",
]


# ------------------------------------------------------------------------- recipes


def struct_for(types: Iterable[str]) -> struct.Struct:
    """The big-endian ``struct`` of values of these RTDE types, in order, unpadded."""
    return struct.Struct(">" + "".join(RTDE_TYPES[t].fmt for t in types))


@dataclass(frozen=True, slots=True)
class OutputRecipe:
    """The connection's output recipe as replied to the client.

    ``recipe_id`` is 0 when the recipe is invalid (a NOT_FOUND / IN_USE name, a bad
    frequency or an oversized package); ``period_ticks`` is then ``None``.
    """

    recipe_id: int
    names: tuple[str, ...]
    types: tuple[str, ...]
    frequency: float | None
    period_ticks: int | None

    @property
    def valid(self) -> bool:
        return self.recipe_id != 0


@dataclass(frozen=True, slots=True)
class InputRecipe:
    """An accepted input recipe: id 1..255, names and their types, in request order."""

    recipe_id: int
    names: tuple[str, ...]
    types: tuple[str, ...]


class CompiledOutputs:
    """Hot-path form of a valid output recipe: one Struct, one getter per field.

    Shared by every connection with the same recipe (:func:`compiled_outputs_for`), and so
    is the last package it encoded: a tick's snapshot is encoded once per distinct recipe,
    however many clients subscribe to it.
    """

    __slots__ = ("struct", "plan", "types", "prefix_v1", "prefix_v2", "_last")

    def __init__(self, fields: Sequence[RtdeField], recipe_id: int) -> None:
        self.types = tuple(f.rtde_type for f in fields)
        self.struct = struct_for(self.types)
        plan: list[tuple[Getter, bool]] = []
        for f in fields:
            assert f.getter is not None
            plan.append((f.getter, f.count > 1))
        self.plan = tuple(plan)
        size = self.struct.size
        self.prefix_v1 = HEADER.pack(HEADER_SIZE + size, PacketType.DATA_PACKAGE)
        self.prefix_v2 = HEADER.pack(HEADER_SIZE + 1 + size, PacketType.DATA_PACKAGE) + bytes(
            (recipe_id,)
        )
        self._last: tuple[RobotState | None, bytes] = (None, b"")

    def body(self, state: RobotState) -> bytes:
        """The packed values of ``state`` (encoded once per state, then reused)."""
        last = self._last
        if last[0] is state:
            return last[1]
        values: list[object] = []
        append = values.append
        extend = values.extend
        for get, is_vector in self.plan:
            if is_vector:
                extend(get(state))  # type: ignore[arg-type]
            else:
                append(get(state))
        try:
            body = self.struct.pack(*values)
        except struct.error:
            body = self.struct.pack(*_sanitise(values, self.types))
        self._last = (state, body)
        return body


@functools.lru_cache(maxsize=256)
def compiled_outputs_for(names: tuple[str, ...]) -> CompiledOutputs:
    """The compiled form of a valid output recipe, one per distinct name list."""
    return CompiledOutputs([OUTPUT_FIELDS[n] for n in names], OUTPUT_RECIPE_ID)


class CompiledInputs:
    """Decoder of one accepted input recipe."""

    __slots__ = ("recipe", "struct", "layout")

    def __init__(self, recipe: InputRecipe) -> None:
        self.recipe = recipe
        self.struct = struct_for(recipe.types)
        layout: list[tuple[str, int, int]] = []
        offset = 0
        for name, rtde_type in zip(recipe.names, recipe.types, strict=True):
            count = RTDE_TYPES[rtde_type].count
            layout.append((name, offset, count))
            offset += count
        self.layout = tuple(layout)

    def decode(self, data: bytes) -> dict[str, object]:
        flat = self.struct.unpack(data)
        values: dict[str, object] = {}
        for name, start, count in self.layout:
            values[name] = flat[start] if count == 1 else flat[start : start + count]
        return values


# -------------------------------------------------------------- value coercion

_INT_RANGES: Final = {
    "B": (0, 0xFF),
    "I": (0, 0xFFFFFFFF),
    "Q": (0, 0xFFFFFFFFFFFFFFFF),
    "i": (-0x80000000, 0x7FFFFFFF),
}


def _coerce(fmt_char: str, value: object) -> object:
    """Slow path: force one value into its wire type (clamped, never raising)."""
    if fmt_char == "?":
        try:
            return bool(value)
        except Exception:
            return False
    if fmt_char == "d":
        try:
            return float(value)  # type: ignore[arg-type]
        except Exception:
            return 0.0
    low, high = _INT_RANGES[fmt_char]
    try:
        number = int(value)  # type: ignore[call-overload]
    except Exception:
        number = 0
    return min(max(number, low), high)


def _sanitise(values: list[object], types: Sequence[str]) -> list[object]:
    chars: list[str] = []
    for t in types:
        rtde_type = RTDE_TYPES[t]
        chars.extend(rtde_type.fmt[-1] * rtde_type.count)
    return [_coerce(c, v) for c, v in zip(chars, values, strict=True)]
