"""General purpose registers, digital/analog IO and RTDE input ownership.

Theory of operation
-------------------
Registers are plain mutable arrays owned by the controller. RTDE input fields are applied by
name with UR's mask semantics (a bit set in ``*_mask`` selects which outputs the value changes).
An RTDE input field may be written by one client connection at a time: ``InputClaims`` hands
out ownership, and a connection that lists a field in several of its own recipes keeps it
(ur_rtde does this); another connection gets IN_USE until the owner disconnects.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable, Mapping

N_REGISTERS = 48
N_BITS = 128


class Registers:
    """GP registers (bits 0..127, ints 0..47, doubles 0..47) and the IO the RTDE inputs reach."""

    def __init__(self) -> None:
        self.input_bits = 0
        self.output_bits = 0
        self.input_int = [0] * N_REGISTERS
        self.input_double = [0.0] * N_REGISTERS
        self.output_int = [0] * N_REGISTERS
        self.output_double = [0.0] * N_REGISTERS
        self.digital_out = 0  # bits 0-7 standard, 8-15 configurable, 16-17 tool
        self.digital_in = 0
        self.analog_out = [0.004, 0.004]
        self.analog_io_types = 0
        self.speed_slider: float | None = None
        self.external_wrench = (0.0,) * 6

    def reset(self) -> None:
        """Every register and IO back to its boot value (``emu reset``; the values are the
        ones ``__init__`` gives, the one list of them)."""
        self.__init__()  # type: ignore[misc]

    # ---- URScript register access -------------------------------------------------------------
    @staticmethod
    def _check(index: int, limit: int) -> int:
        i = int(index)
        if not 0 <= i < limit:
            raise IndexError(f"register index {index} out of range 0..{limit - 1}")
        return i

    def read_input_bit(self, n: int) -> bool:
        return bool(self.input_bits >> self._check(n, N_BITS) & 1)

    def read_output_bit(self, n: int) -> bool:
        return bool(self.output_bits >> self._check(n, N_BITS) & 1)

    def read_input_int(self, n: int) -> int:
        return self.input_int[self._check(n, N_REGISTERS)]

    def read_input_double(self, n: int) -> float:
        return self.input_double[self._check(n, N_REGISTERS)]

    def read_output_int(self, n: int) -> int:
        return self.output_int[self._check(n, N_REGISTERS)]

    def read_output_double(self, n: int) -> float:
        return self.output_double[self._check(n, N_REGISTERS)]

    def write_output_bit(self, n: int, value: bool) -> None:
        bit = 1 << self._check(n, N_BITS)
        self.output_bits = self.output_bits | bit if value else self.output_bits & ~bit

    def write_output_int(self, n: int, value: int) -> None:
        v = int(value)
        if not -(2**31) <= v < 2**31:
            raise ValueError(f"integer register value {value} does not fit in int32")
        self.output_int[self._check(n, N_REGISTERS)] = v

    def write_output_double(self, n: int, value: float) -> None:
        self.output_double[self._check(n, N_REGISTERS)] = float(value)

    # ---- RTDE inputs -------------------------------------------------------------------------
    def apply_rtde_inputs(self, values: Mapping[str, object]) -> None:
        """Apply one decoded RTDE input package (field name -> value) with UR's mask rules."""
        v = values
        for name, value in v.items():
            if name.startswith("input_int_register_"):
                self.input_int[int(name.rsplit("_", 1)[1])] = int(value)  # type: ignore[call-overload]
            elif name.startswith("input_double_register_"):
                self.input_double[int(name.rsplit("_", 1)[1])] = float(value)  # type: ignore[arg-type]
            elif name == "input_bit_registers0_to_31":
                self.input_bits = (self.input_bits & ~0xFFFFFFFF) | (int(value) & 0xFFFFFFFF)  # type: ignore[call-overload]
            elif name == "input_bit_registers32_to_63":
                self.input_bits = (self.input_bits & ~(0xFFFFFFFF << 32)) | (
                    (int(value) & 0xFFFFFFFF) << 32  # type: ignore[call-overload]
                )
            elif name.startswith("input_bit_register_"):
                n = int(name.rsplit("_", 1)[1])
                bit = 1 << n
                self.input_bits = self.input_bits | bit if value else self.input_bits & ~bit
            elif name == "external_force_torque":
                w = [float(x) for x in value]  # type: ignore[attr-defined]
                self.external_wrench = (w[0], w[1], w[2], w[3], w[4], w[5])
        for mask_name, value_name, shift in (
            ("standard_digital_output_mask", "standard_digital_output", 0),
            ("configurable_digital_output_mask", "configurable_digital_output", 8),
            ("tool_digital_output_mask", "tool_digital_output", 16),
        ):
            if mask_name in v and value_name in v:
                mask = (int(v[mask_name]) & 0xFF) << shift  # type: ignore[call-overload]
                val = (int(v[value_name]) & 0xFF) << shift  # type: ignore[call-overload]
                self.digital_out = (self.digital_out & ~mask) | (val & mask)
        if "standard_analog_output_mask" in v:
            mask = int(v["standard_analog_output_mask"])  # type: ignore[call-overload]
            types = int(v.get("standard_analog_output_type", 0))  # type: ignore[call-overload]
            for i in range(2):
                key = f"standard_analog_output_{i}"
                if mask >> i & 1 and key in v:
                    ratio = float(v[key])  # type: ignore[arg-type]
                    if not math.isfinite(ratio):
                        continue  # not a level: refused, the output keeps its own (see below)
                    ratio = min(1.0, max(0.0, ratio))
                    voltage = bool(types >> i & 1)
                    # domain: current 4..20 mA (reported in A), voltage 0..10 V
                    self.analog_out[i] = ratio * 10.0 if voltage else 0.004 + ratio * 0.016
                    bit = 1 << (2 + i)
                    self.analog_io_types = (
                        self.analog_io_types | bit if voltage else self.analog_io_types & ~bit
                    )
        if "speed_slider_mask" in v and int(v["speed_slider_mask"]) == 1:  # type: ignore[call-overload]
            frac = float(v.get("speed_slider_fraction", 1.0))  # type: ignore[arg-type]
            # NaN and infinities are no fraction: refused, the slider stays where it was (UR
            # documents no answer; clamping NaN would have stopped the arm, min/max being
            # false for it, and -inf would have stopped it too)
            if math.isfinite(frac):
                self.speed_slider = min(1.0, max(0.0, frac))


class InputClaims:
    """Which RTDE connection owns which input field. Thread-safe: servers call it directly."""

    def __init__(self) -> None:
        self._owner: dict[str, object] = {}
        self._lock = threading.Lock()

    def claim(self, owner: object, names: Iterable[str]) -> set[str]:
        """Claim ``names`` for ``owner``; return the names held by someone else (then nothing is
        claimed)."""
        names = list(names)
        with self._lock:
            in_use = {n for n in names if self._owner.get(n, owner) is not owner}
            if not in_use:
                for n in names:
                    self._owner[n] = owner
            return in_use

    def release(self, owner: object) -> None:
        with self._lock:
            for n in [n for n, o in self._owner.items() if o is owner]:
                del self._owner[n]
