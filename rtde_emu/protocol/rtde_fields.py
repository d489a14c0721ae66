"""RTDE variable catalogue of a PolyScope 5.x controller (UR3e).

Theory of operation
-------------------
The RTDE wire vocabulary is data. :data:`OUTPUT_FIELDS` lists every variable a client
may name in a CONTROL_PACKAGE_SETUP_OUTPUTS (``O``) request, :data:`INPUT_FIELDS` every
variable it may name in a CONTROL_PACKAGE_SETUP_INPUTS (``I``) request (RTDE guide,
"Field names and associated types"; UR client library ``data_package.cpp``). Each entry
carries UR's exact type string (PolyScope compares them verbatim), the big-endian
``struct`` format of its value and the first 5.x release that knows it.

Each *output* entry also says how to read the value from a :class:`~rtde_emu.state.RobotState`
with ``getter``: a small callable returning an ``int`` / ``float`` / ``bool`` scalar or a
tuple of ``count`` numbers. Attributes of RobotState follow the RTDE names, registers
are tuples indexed by register number and the bit registers are one packed integer
(bit n = register n, 0..127). Variables without a simulated counterpart read as
plausible constants (no hardware: Euromap 0, ratios 0.0, accelerations zero) or are
derived from a related attribute (``ft_raw_wrench`` = ``actual_TCP_force``); they never
read as garbage. Input entries have no getter: the controller applies inputs by name.

The individual bit registers 0..63 (``input_bit_register_0``, ``output_bit_register_0``
...) do not exist on the controller; the low 64 bits are only reachable through the
packed UINT32 fields ``*_bit_registers0_to_31`` / ``*_bit_registers32_to_63``. A name
absent from a table is answered ``NOT_FOUND``.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from operator import attrgetter
from types import MappingProxyType

from rtde_emu.state import RobotState, RuntimeState
from rtde_emu.versions import Since

__all__ = [
    "INPUT_FIELDS",
    "NOT_FOUND",
    "IN_USE",
    "OUTPUT_FIELDS",
    "RTDE_TYPES",
    "Getter",
    "RtdeField",
    "RtdeType",
]

Getter = Callable[[RobotState], object]
Version = tuple[int, int, int]

NOT_FOUND = "NOT_FOUND"
"""Type string replied for a name the controller does not know (or not in this direction)."""
IN_USE = "IN_USE"
"""Type string replied for an input already controlled by another client or a fieldbus."""


@dataclass(frozen=True, slots=True)
class RtdeType:
    """One RTDE data type (RTDE guide, "Data types"): name, struct format, value count."""

    name: str
    fmt: str
    count: int

    @property
    def size(self) -> int:
        """Bytes on the wire."""
        return struct.calcsize(">" + self.fmt)


RTDE_TYPES: Mapping[str, RtdeType] = MappingProxyType(
    {
        t.name: t
        for t in (
            RtdeType("BOOL", "?", 1),
            RtdeType("UINT8", "B", 1),
            RtdeType("UINT32", "I", 1),
            RtdeType("UINT64", "Q", 1),
            RtdeType("INT32", "i", 1),
            RtdeType("DOUBLE", "d", 1),
            RtdeType("VECTOR3D", "3d", 3),
            RtdeType("VECTOR6D", "6d", 6),
            RtdeType("VECTOR6INT32", "6i", 6),
            RtdeType("VECTOR6UINT32", "6I", 6),
        )
    }
)


@dataclass(frozen=True, slots=True)
class RtdeField:
    """One RTDE variable.

    Attributes:
        name: UR's variable name.
        rtde_type: UR's type string (``"DOUBLE"``, ``"VECTOR6D"`` ...).
        getter: for outputs, reads the value from a RobotState; ``None`` for inputs.
        since: first PolyScope 5 release that provides the variable.
        cb3: first PolyScope 3 (CB3) release that provides it; ``None``: e-series only.
            PolyScope X follows ``since`` (``versions.POLYSCOPE_X_TRACKS``).
    """

    name: str
    rtde_type: str
    getter: Getter | None = None
    since: Version = (5, 0, 0)
    cb3: Version | None = (3, 4, 0)

    @property
    def availability(self) -> Since:
        """The version-table row of this variable (``versions.py``)."""
        return Since(cb3=self.cb3, e_series=self.since)

    def available(self, version: tuple[int, ...] | None) -> bool:
        """Whether software ``version`` knows the variable (``None``: every version)."""
        return version is None or self.availability.available(version)

    def __post_init__(self) -> None:
        if self.rtde_type not in RTDE_TYPES:
            raise ValueError(f"{self.name}: unknown RTDE type {self.rtde_type!r}")

    @property
    def fmt(self) -> str:
        """``struct`` format of the value, without byte-order prefix."""
        return RTDE_TYPES[self.rtde_type].fmt

    @property
    def count(self) -> int:
        """Number of Python numbers the value packs into (1, 3 or 6)."""
        return RTDE_TYPES[self.rtde_type].count

    @property
    def size(self) -> int:
        """Bytes on the wire."""
        return RTDE_TYPES[self.rtde_type].size


# ---------------------------------------------------------------------------- getters

ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
STANDARD_GRAVITY = (0.0, 0.0, -9.81)
_LOW32 = 0xFFFFFFFF


def _const(value: object) -> Getter:
    return lambda _s: value


def _int_reg(attr: str, index: int) -> Getter:
    if attr == "output_int_registers":
        return lambda s: s.output_int_registers[index]
    return lambda s: s.input_int_registers[index]


def _double_reg(attr: str, index: int) -> Getter:
    if attr == "output_double_registers":
        return lambda s: s.output_double_registers[index]
    return lambda s: s.input_double_registers[index]


def _bit_reg(attr: str, index: int) -> Getter:
    if attr == "output_bit_registers":
        return lambda s: (s.output_bit_registers >> index) & 1 == 1
    return lambda s: (s.input_bit_registers >> index) & 1 == 1


def _bit_word(attr: str, shift: int) -> Getter:
    if attr == "output_bit_registers":
        return lambda s: (s.output_bit_registers >> shift) & _LOW32
    return lambda s: (s.input_bit_registers >> shift) & _LOW32


def _energy_consumed(s: RobotState) -> float:
    # Constant electrical draw integrated over controller uptime: monotonic, plausible.
    return s.actual_robot_voltage * s.actual_robot_current * s.timestamp


def _time_scale_source(s: RobotState) -> int:
    # 0 = program not running, 1 = not scaled (RTDE guide, time_scale_source).
    return 1 if s.runtime_state == RuntimeState.PLAYING else 0


# (name, type, getter or None for "the RobotState attribute of the same name", since)
_OutputRow = tuple[str, str, Getter | None, Version]
_V5 = (5, 0, 0)
_V526 = (5, 26, 0)

_OUTPUT_ROWS: tuple[_OutputRow, ...] = (
    ("timestamp", "DOUBLE", None, _V5),
    ("target_q", "VECTOR6D", None, _V5),
    ("target_qd", "VECTOR6D", None, _V5),
    ("target_qdd", "VECTOR6D", None, _V5),
    ("target_current", "VECTOR6D", None, _V5),
    ("target_moment", "VECTOR6D", None, _V5),
    ("actual_q", "VECTOR6D", None, _V5),
    ("actual_qd", "VECTOR6D", None, _V5),
    ("actual_current", "VECTOR6D", None, _V5),
    ("actual_current_window", "VECTOR6D", None, _V5),
    ("actual_current_as_torque", "VECTOR6D", attrgetter("target_moment"), (5, 23, 0)),
    ("joint_control_output", "VECTOR6D", None, _V5),
    ("actual_TCP_pose", "VECTOR6D", None, _V5),
    ("actual_TCP_speed", "VECTOR6D", None, _V5),
    ("actual_TCP_force", "VECTOR6D", None, _V5),
    ("target_TCP_pose", "VECTOR6D", None, _V5),
    ("target_TCP_speed", "VECTOR6D", None, _V5),
    ("tcp_offset", "VECTOR6D", None, _V5),
    ("actual_TCP_acceleration", "VECTOR6D", _const(ZERO6), _V5),
    ("target_TCP_acceleration", "VECTOR6D", _const(ZERO6), _V5),
    ("actual_digital_input_bits", "UINT64", None, _V5),
    (
        "actual_configurable_digital_input_bits",
        "UINT64",
        lambda s: (s.actual_digital_input_bits >> 8) & 0xFF,
        _V5,
    ),
    ("joint_temperatures", "VECTOR6D", None, _V5),
    ("actual_execution_time", "DOUBLE", None, _V5),
    ("target_execution_time", "DOUBLE", None, _V5),
    ("robot_mode", "INT32", lambda s: int(s.robot_mode), _V5),
    ("joint_mode", "VECTOR6INT32", None, _V5),
    ("safety_mode", "INT32", lambda s: int(s.safety_mode), _V5),
    ("safety_status", "INT32", lambda s: int(s.safety_status), (5, 4, 0)),
    ("actual_tool_accelerometer", "VECTOR3D", None, _V5),
    ("speed_scaling", "DOUBLE", None, _V5),
    ("target_speed_fraction", "DOUBLE", None, _V5),
    ("actual_momentum", "DOUBLE", None, _V5),
    ("actual_main_voltage", "DOUBLE", None, _V5),
    ("actual_robot_voltage", "DOUBLE", None, _V5),
    ("actual_robot_current", "DOUBLE", None, _V5),
    ("actual_joint_voltage", "VECTOR6D", None, _V5),
    ("actual_digital_output_bits", "UINT64", None, _V5),
    (
        "actual_configurable_digital_output_bits",
        "UINT64",
        lambda s: (s.actual_digital_output_bits >> 8) & 0xFF,
        _V5,
    ),
    ("runtime_state", "UINT32", lambda s: int(s.runtime_state), _V5),
    ("elbow_position", "VECTOR3D", None, _V5),
    ("elbow_velocity", "VECTOR3D", None, _V5),
    ("robot_status_bits", "UINT32", None, _V5),
    ("safety_status_bits", "UINT32", None, _V5),
    ("analog_io_types", "UINT32", None, _V5),
    ("standard_analog_input0", "DOUBLE", None, _V5),
    ("standard_analog_input1", "DOUBLE", None, _V5),
    ("standard_analog_output0", "DOUBLE", None, _V5),
    ("standard_analog_output1", "DOUBLE", None, _V5),
    ("io_current", "DOUBLE", None, _V5),
    ("euromap67_input_bits", "UINT32", _const(0), _V5),
    ("euromap67_output_bits", "UINT32", _const(0), _V5),
    ("euromap67_24V_voltage", "DOUBLE", _const(0.0), _V5),
    ("euromap67_24V_current", "DOUBLE", _const(0.0), _V5),
    ("tool_mode", "UINT32", None, _V5),
    ("tool_analog_input_types", "UINT32", None, _V5),
    ("tool_analog_input0", "DOUBLE", None, _V5),
    ("tool_analog_input1", "DOUBLE", None, _V5),
    ("tool_output_voltage", "INT32", None, _V5),
    ("tool_output_current", "DOUBLE", None, _V5),
    ("tool_temperature", "DOUBLE", None, _V5),
    ("tcp_force_scalar", "DOUBLE", None, _V5),
    ("tool_output_mode", "UINT8", None, _V5),
    ("tool_digital_output0_mode", "UINT8", None, _V5),
    ("tool_digital_output1_mode", "UINT8", None, _V5),
    ("payload", "DOUBLE", None, (5, 5, 1)),
    ("payload_cog", "VECTOR3D", None, (5, 5, 1)),
    ("payload_inertia", "VECTOR6D", None, (5, 11, 0)),
    ("script_control_line", "UINT32", None, (5, 9, 0)),
    ("ft_raw_wrench", "VECTOR6D", attrgetter("actual_TCP_force"), (5, 9, 0)),
    ("joint_position_deviation_ratio", "DOUBLE", _const(0.0), _V5),
    ("collision_detection_ratio", "DOUBLE", _const(0.0), (5, 15, 0)),
    ("wrench_calc_from_currents", "VECTOR6D", attrgetter("actual_TCP_force"), _V5),
    ("actual_robot_energy_consumed", "DOUBLE", _energy_consumed, (5, 23, 0)),
    ("actual_robot_braking_energy_dissipated", "DOUBLE", _const(0.0), (5, 23, 0)),
    ("encoder0_raw", "INT32", None, _V5),
    ("encoder1_raw", "INT32", None, _V5),
    ("time_scale_source", "INT32", _time_scale_source, (5, 17, 0)),
    # The newest four. Their PolyScope 5 release is 5.26.0 by UR's own account (client library
    # commits 45aa6036 "available from 5.26.0 / 10.12.0" for target_gravity and
    # target_base_acceleration, 0b3d1e31 "available from Polyscope version 5.26.0 and 10.13.0"
    # for control_step, a63dd4a4 "added in 5.26 / 10.13" for target_base_wrench); the RTDE
    # guide's own table could not be consulted here. Values: target_gravity is the gravity
    # vector in the base frame (minus set_gravity's direction), target_base_acceleration what
    # set_base_acceleration told the controller (linear part; the angular part is zero),
    # control_step the controller's tick counter (one per 2 ms step: timestamp * 500),
    # target_base_wrench force_mode's target wrench in the base frame (zero outside force mode).
    ("target_gravity", "VECTOR3D", None, _V526),
    ("target_base_acceleration", "VECTOR6D", None, _V526),
    ("control_step", "UINT64", attrgetter("step"), _V526),
    ("target_base_wrench", "VECTOR6D", None, _V526),
)

_UPPER = (5, 3, 0)
"""Registers 24..47 and bit registers 64..127 exist since PolyScope 5.3.0 ..."""
_UPPER_CB3 = (3, 9, 0)
"""... and since 3.9.0 on a CB3."""

RTDE_CB3 = (3, 4, 0)
"""RTDE itself came with PolyScope 3.4: the base catalogue's CB3 version."""

_CB3_SINCE: dict[str, Version | None] = {
    # later 3.x additions, paired with the 5.x release that has them from the start of the row
    # (the realtime guide's version classes: elbow 3.5, safety status 3.10)
    "elbow_position": (3, 5, 0),
    "elbow_velocity": (3, 5, 0),
    "safety_status": (3, 10, 0),
    "payload": (3, 11, 0),  # [inferred] set_payload's mass/CoG outputs, 5.5.1 on e-series
    "payload_cog": (3, 11, 0),
    "script_control_line": (3, 14, 0),  # [inferred] 5.9.0 on e-series
    # e-series hardware and later additions a CB3 never had (5.x rows from 5.0 on that the 3.x
    # guide does not list: tool output modes, configurable-I/O words, the acceleration and
    # energy estimates, raw encoders) [inferred from the 3.x client guides' field lists]
    "actual_current_window": None,
    "actual_TCP_acceleration": None,
    "target_TCP_acceleration": None,
    "actual_configurable_digital_input_bits": None,
    "actual_configurable_digital_output_bits": None,
    "target_execution_time": None,
    "tool_output_mode": None,
    "tool_digital_output0_mode": None,
    "tool_digital_output1_mode": None,
    "joint_position_deviation_ratio": None,
    "wrench_calc_from_currents": None,
    "encoder0_raw": None,
    "encoder1_raw": None,
}
"""Output variables whose CB3 release is not 3.4 (RTDE's first), by name; a row newer than
5.0 with no entry here is e-series only."""


def _cb3_since(name: str, since: Version) -> Version | None:
    if name in _CB3_SINCE:
        return _CB3_SINCE[name]
    return RTDE_CB3 if since == _V5 else None


def _register_fields(direction: str, with_getters: bool) -> list[RtdeField]:
    """General-purpose registers ``{direction}_*_register*`` (direction: input/output)."""
    bits_attr = f"{direction}_bit_registers"
    ints_attr = f"{direction}_int_registers"
    doubles_attr = f"{direction}_double_registers"
    out: list[RtdeField] = [
        RtdeField(
            f"{direction}_bit_registers0_to_31",
            "UINT32",
            _bit_word(bits_attr, 0) if with_getters else None,
        ),
        RtdeField(
            f"{direction}_bit_registers32_to_63",
            "UINT32",
            _bit_word(bits_attr, 32) if with_getters else None,
        ),
    ]
    out += [
        RtdeField(
            f"{direction}_bit_register_{n}",
            "BOOL",
            _bit_reg(bits_attr, n) if with_getters else None,
            _UPPER,
            _UPPER_CB3,
        )
        for n in range(64, 128)
    ]
    out += [
        RtdeField(
            f"{direction}_int_register_{n}",
            "INT32",
            _int_reg(ints_attr, n) if with_getters else None,
            _V5 if n < 24 else _UPPER,
            RTDE_CB3 if n < 24 else _UPPER_CB3,
        )
        for n in range(48)
    ]
    out += [
        RtdeField(
            f"{direction}_double_register_{n}",
            "DOUBLE",
            _double_reg(doubles_attr, n) if with_getters else None,
            _V5 if n < 24 else _UPPER,
            RTDE_CB3 if n < 24 else _UPPER_CB3,
        )
        for n in range(48)
    ]
    return out


def _build_outputs() -> dict[str, RtdeField]:
    fields = [
        RtdeField(
            name,
            rtde_type,
            getter if getter is not None else attrgetter(name),
            since,
            _cb3_since(name, since),
        )
        for name, rtde_type, getter, since in _OUTPUT_ROWS
    ]
    fields += _register_fields("output", with_getters=True)
    fields += _register_fields("input", with_getters=True)  # read-backs of the inputs
    table = {f.name: f for f in fields}
    if len(table) != len(fields):
        raise AssertionError("duplicate RTDE output name")
    return table


_INPUT_ROWS: tuple[tuple[str, str], ...] = (
    ("speed_slider_mask", "UINT32"),
    ("speed_slider_fraction", "DOUBLE"),
    ("standard_digital_output_mask", "UINT8"),
    ("standard_digital_output", "UINT8"),
    ("configurable_digital_output_mask", "UINT8"),
    ("configurable_digital_output", "UINT8"),
    ("tool_digital_output_mask", "UINT8"),
    ("tool_digital_output", "UINT8"),
    ("standard_analog_output_mask", "UINT8"),
    ("standard_analog_output_type", "UINT8"),
    ("standard_analog_output_0", "DOUBLE"),
    ("standard_analog_output_1", "DOUBLE"),
    ("external_force_torque", "VECTOR6D"),
)


def _build_inputs() -> dict[str, RtdeField]:
    fields = [RtdeField(name, rtde_type) for name, rtde_type in _INPUT_ROWS]
    fields += _register_fields("input", with_getters=False)
    table = {f.name: f for f in fields}
    if len(table) != len(fields):
        raise AssertionError("duplicate RTDE input name")
    return table


OUTPUT_FIELDS: Mapping[str, RtdeField] = MappingProxyType(_build_outputs())
"""Every variable valid in an ``O`` request, by name, in catalogue order."""

INPUT_FIELDS: Mapping[str, RtdeField] = MappingProxyType(_build_inputs())
"""Every variable valid in an ``I`` request, by name, in catalogue order."""
