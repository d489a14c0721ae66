"""Module interfaces of the script manual: digital and analog IO, flags, registers, the
Modbus server's ports, the tool connector, F/T inputs and RTDE.

Client sockets are in ``interfaces_sockets.py``, Modbus client signals and XML-RPC in
``interfaces_fieldbus.py`` (the same manual chapter, split for length).

Deprecated names map onto their replacements as the manual says: ``get_digital_in(n)``
and friends number the standard IO 0..7 and the tool IO as 8..9; ``get_analog_in(n)``
numbers the standard inputs 0..1 and the tool inputs as 2..3.
"""

from __future__ import annotations

from rtde_emu.script.api import RobotApi
from rtde_emu.script.builtins._base import (
    Args,
    Builtin,
    SyncImpl,
    index_in,
    number_in,
    option,
    params,
    text,
)
from rtde_emu.script.errors import ScriptValueError
from rtde_emu.script.values import (
    Value,
    from_floats,
    to_bool,
    to_float,
    to_int,
    to_vector,
    to_whole,
)

BANK_SIZES = {"standard": 8, "configurable": 8, "tool": 2}
N_FLAGS = 32
WATCHDOG_ACTIONS = ("ignore", "pause", "stop")
TOOL_BAUD_RATES = (9600, 19200, 38400, 57600, 115200, 1000000, 2000000, 5000000)


def _io_index(bank: str, v: object) -> int:
    n = to_int(v, "n")
    if not 0 <= n < BANK_SIZES[bank]:
        raise ScriptValueError(f"{bank} digital IO {n} does not exist (0..{BANK_SIZES[bank] - 1})")
    return n


def _legacy(v: object, what: str) -> tuple[str, int]:
    """Deprecated numbering: 0..7 standard, 8..9 tool."""
    n = to_int(v, "n")
    if 0 <= n < 8:
        return "standard", n
    if 8 <= n < 10:
        return "tool", n - 8
    raise ScriptValueError(f"digital {what} {n} does not exist (0..9)")


def _set_dout(bank: str) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> None:
        api.set_digital_out(bank, _io_index(bank, a[0]), to_bool(a[1], "b"))

    return impl


def _get_dout(bank: str) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> bool:
        return bool(api.get_digital_out(bank, _io_index(bank, a[0])))

    return impl


def _get_din(bank: str) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> bool:
        return bool(api.get_digital_in(bank, _io_index(bank, a[0])))

    return impl


def _set_digital_out(api: RobotApi, a: Args) -> None:
    api.set_digital_out(*_legacy(a[0], "output"), to_bool(a[1], "b"))


def _get_digital_out(api: RobotApi, a: Args) -> bool:
    return bool(api.get_digital_out(*_legacy(a[0], "output")))


def _get_digital_in(api: RobotApi, a: Args) -> bool:
    return bool(api.get_digital_in(*_legacy(a[0], "input")))


def _analog_index(v: object) -> int:
    n = to_int(v, "n")
    if n not in (0, 1):
        raise ScriptValueError(f"analog IO {n} does not exist (0..1)")
    return n


def _set_analog_out(api: RobotApi, a: Args) -> None:
    f = to_float(a[1], "f")
    if not 0.0 <= f <= 1.0:
        raise ScriptValueError(f"analog output must be in [0, 1], got {f!r}")
    api.set_analog_out(_analog_index(a[0]), f)


def _get_analog_in(api: RobotApi, a: Args) -> float:
    """Deprecated: 0..1 standard inputs, 2..3 the tool inputs."""
    n = to_int(a[0], "n")
    if n in (0, 1):
        return float(api.get_analog_in(n))
    if n in (2, 3):
        return float(api.get_tool_analog_in(n - 2))
    raise ScriptValueError(f"analog input {n} does not exist (0..3)")


def _flag(v: object) -> int:
    return index_in(v, N_FLAGS, "flag")


# --- tool connector -------------------------------------------------------------------------


def _tool_voltage(api: RobotApi, a: Args) -> None:
    api.set_tool_voltage(to_whole(a[0], "voltage"))  # 24.0 from UR's External Control


def _tool_output_mode(api: RobotApi, a: Args) -> None:
    """0: the tool outputs are digital outputs; 1: dual pin power (both supply power)."""
    mode = to_int(a[0], "mode")
    if mode not in (0, 1):
        raise ScriptValueError(f"set_tool_output_mode: mode must be 0 or 1 (power), got {mode}")
    api.configure("tool_output_mode", mode)


def _tool_digital_output_mode(api: RobotApi, a: Args) -> None:
    n = index_in(a[0], 2, "tool output")
    mode = to_int(a[1], "mode")
    if mode not in (1, 2, 3):
        raise ScriptValueError(
            "set_tool_digital_output_mode: mode must be 1 (NPN), 2 (PNP) or 3 (push-pull), "
            f"got {mode}"
        )
    api.configure("tool_digital_output_mode", (n, mode))


def _tool_communication(api: RobotApi, a: Args) -> None:
    enabled = to_bool(a[0], "enabled")
    baud = to_int(a[1], "baud_rate")
    if baud not in TOOL_BAUD_RATES:
        raise ScriptValueError(f"set_tool_communication: baud rate {baud} is not supported")
    parity = to_int(a[2], "parity")
    if parity not in (0, 1, 2):
        raise ScriptValueError(f"set_tool_communication: parity must be 0, 1 or 2, got {parity}")
    stop_bits = to_int(a[3], "stop_bits")
    if stop_bits not in (1, 2):
        raise ScriptValueError(f"set_tool_communication: stop_bits must be 1 or 2, got {stop_bits}")
    rx = number_in(a[4], 1.0, 40.0, "rx_idle_chars")
    tx = number_in(a[5], 0.0, 40.0, "tx_idle_chars")
    api.configure("tool_communication", (enabled, baud, parity, stop_bits, rx, tx))


def _analog_inputrange(api: RobotApi, a: Args) -> None:
    """Deprecated: ports 0..1 controller (range 0 and 2 mean 0-10 V), 2..3 tool
    (0: 0-5 V, 1: 0-10 V, 2: 4-20 mA)."""
    port, rng = to_int(a[0], "port"), to_int(a[1], "range")
    if port in (0, 1):
        if rng not in (0, 2):
            raise ScriptValueError(f"controller analog input range must be 0 or 2, got {rng}")
        api.configure("standard_analog_input_domain", (port, 1))
    elif port in (2, 3):
        if rng not in (0, 1, 2):
            raise ScriptValueError(f"tool analog input range must be 0, 1 or 2, got {rng}")
        api.configure("tool_analog_input_domain", (port - 2, 0 if rng == 2 else 1))
    else:
        raise ScriptValueError(f"analog input port {port} does not exist (0..3)")


# --- registers ------------------------------------------------------------------------------


def _register(v: object) -> int:
    return to_int(v, "register address")


def _read(name: str, conv: type) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> Value:
        return conv(getattr(api, name)(_register(a[0])))

    return impl


def _write_bool(api: RobotApi, a: Args) -> None:
    api.write_output_boolean_register(_register(a[0]), to_bool(a[1], "value"))


def _write_int(api: RobotApi, a: Args) -> None:
    api.write_output_integer_register(_register(a[0]), to_int(a[1], "value"))


def _write_float(api: RobotApi, a: Args) -> None:
    api.write_output_float_register(_register(a[0]), to_float(a[1], "value"))


def _write_port_register(api: RobotApi, a: Args) -> None:
    value = to_int(a[1], "value")
    if not -32768 <= value <= 65535:
        raise ScriptValueError(f"write_port_register: {value} is not a 16-bit value")
    api.write_port("register", _register(a[0]), value & 0xFFFF)


# --- F/T sensor and RTDE ----------------------------------------------------------------------


def _ft_input(external: bool) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> None:
        api.ft_input(
            external,
            to_bool(a[0], "enable"),
            to_float(a[1], "sensor_mass"),
            to_vector(a[2], 3, "sensor_measuring_offset"),
            to_vector(a[3], 3, "sensor_cog"),
        )

    return impl


def _watchdog(api: RobotApi, a: Args) -> None:
    name = text(a[0], "rtde_set_watchdog: variable_name")
    freq = to_float(a[1], "min_frequency")
    if freq < 0:
        raise ScriptValueError("rtde_set_watchdog: min_frequency must not be negative")
    api.rtde_set_watchdog(name, freq, option(a[2], WATCHDOG_ACTIONS, "rtde_set_watchdog: action"))


def _get_rtde_value(api: RobotApi, a: Args) -> Value:
    value = api.get_rtde_value(text(a[0], "get_rtde_value: key"))
    if isinstance(value, tuple | list):
        if all(type(x) is int for x in value):
            return tuple(int(x) for x in value)
        return from_floats(value)
    return value  # type: ignore[return-value]


_SN = dict(socket_name="socket_0")

BUILTINS: tuple[Builtin, ...] = (
    # digital IO
    Builtin("set_standard_digital_out", params("n", "b"), _set_dout("standard")),
    Builtin("set_configurable_digital_out", params("n", "b"), _set_dout("configurable")),
    Builtin("set_tool_digital_out", params("n", "b"), _set_dout("tool")),
    Builtin("get_standard_digital_out", params("n"), _get_dout("standard")),
    Builtin("get_configurable_digital_out", params("n"), _get_dout("configurable")),
    Builtin("get_tool_digital_out", params("n"), _get_dout("tool")),
    Builtin("get_standard_digital_in", params("n"), _get_din("standard")),
    Builtin("get_configurable_digital_in", params("n"), _get_din("configurable")),
    Builtin("get_tool_digital_in", params("n"), _get_din("tool")),
    Builtin("set_digital_out", params("n", "b"), _set_digital_out),
    Builtin("get_digital_out", params("n"), _get_digital_out),
    Builtin("get_digital_in", params("n"), _get_digital_in),
    # analog IO
    Builtin("set_standard_analog_out", params("n", "f"), _set_analog_out),
    Builtin("set_analog_out", params("n", "f"), _set_analog_out),
    Builtin(
        "get_standard_analog_in",
        params("n"),
        lambda api, a: float(api.get_analog_in(_analog_index(a[0]))),
    ),
    Builtin(
        "get_tool_analog_in",
        params("n"),
        lambda api, a: float(api.get_tool_analog_in(_analog_index(a[0]))),
    ),
    Builtin("get_analog_in", params("n"), _get_analog_in),
    Builtin(
        "get_standard_analog_out",
        params("n"),
        lambda api, a: float(api.get_analog_out(_analog_index(a[0]))),
    ),
    Builtin(
        "get_analog_out",
        params("n"),
        lambda api, a: float(api.get_analog_out(_analog_index(a[0]))),
    ),
    Builtin("set_analog_inputrange", params("port", "range"), _analog_inputrange),
    # flags
    Builtin(
        "set_flag",
        params("n", "b"),
        lambda api, a: api.set_flag(_flag(a[0]), to_bool(a[1], "b")),
    ),
    Builtin("get_flag", params("n"), lambda api, a: bool(api.get_flag(_flag(a[0])))),
    # general purpose registers
    *(
        Builtin(f"read_{side}_{kind}_register", params("address"),
                _read(f"read_{side}_{kind}_register", conv))
        for side in ("input", "output")
        for kind, conv in (("boolean", bool), ("integer", int), ("float", float))
    ),
    Builtin("write_output_boolean_register", params("address", "value"), _write_bool),
    Builtin("write_output_integer_register", params("address", "value"), _write_int),
    Builtin("write_output_float_register", params("address", "value"), _write_float),
    # the controller's own Modbus server map
    Builtin(
        "read_port_bit",
        params("address"),
        lambda api, a: bool(api.read_port("bit", _register(a[0]))),
    ),
    Builtin(
        "read_port_register",
        params("address"),
        lambda api, a: int(api.read_port("register", _register(a[0]))),
    ),
    Builtin(
        "write_port_bit",
        params("address", "value"),
        lambda api, a: api.write_port("bit", _register(a[0]), int(to_bool(a[1], "value"))),
    ),
    Builtin("write_port_register", params("address", "value"), _write_port_register),
    # tool connector
    Builtin("set_tool_voltage", params("voltage"), _tool_voltage),
    Builtin("set_tool_output_mode", params("mode"), _tool_output_mode),
    Builtin("set_tool_digital_output_mode", params("n", "mode"), _tool_digital_output_mode),
    Builtin(
        "set_tool_communication",
        params("enabled", "baud_rate", "parity", "stop_bits", "rx_idle_chars", "tx_idle_chars"),
        _tool_communication,
    ),
    # F/T sensor and RTDE
    Builtin("zero_ftsensor", (), lambda api, a: api.zero_ftsensor()),
    Builtin(
        "ft_rtde_input_enable",
        params("enable", "sensor_mass", "sensor_measuring_offset", "sensor_cog",
               sensor_mass=0.0, sensor_measuring_offset=(0.0, 0.0, 0.0),
               sensor_cog=(0.0, 0.0, 0.0)),
        _ft_input(False),
    ),
    Builtin(
        "enable_external_ft_sensor",
        params("enable", "sensor_mass", "sensor_measuring_offset", "sensor_cog",
               sensor_mass=0.0, sensor_measuring_offset=(0.0, 0.0, 0.0),
               sensor_cog=(0.0, 0.0, 0.0)),
        _ft_input(True),
    ),
    Builtin(
        "rtde_set_watchdog",
        params("variable_name", "min_frequency", "action", action="pause"),
        _watchdog,
    ),
    Builtin("get_rtde_value", params("key"), _get_rtde_value),
)  # fmt: skip
