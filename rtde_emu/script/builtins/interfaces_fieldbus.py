"""Module interfaces of the script manual, networked devices: Modbus TCP signals and XML-RPC.

Both talk to other machines, so nothing here waits inside a tick: the robot side
(``RobotApi.modbus_*``, ``RobotApi.rpc_*``) does the network I/O off the control loop and
these builtins only read what it has. ``modbus_get_signal_status`` answers the value last
polled from the device (the controller polls each signal at its update frequency, 10 Hz
unless set); an XML-RPC call (``proxy.method(args)``) yields tick after tick until the
answer has arrived, as the controller waits for the remote function to complete.

XML-RPC values: numbers, booleans and strings as they are; lists as arrays; a pose as the
struct ``{x, y, z, rx, ry, rz}`` (and such a struct coming back as a pose); a URScript struct
as an XML-RPC struct. A fault or an unreachable server stops the program with a runtime
error, as the manual says.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Mapping
from typing import Any, cast

from rtde_emu.script.api import RobotApi
from rtde_emu.script.builtins._base import Args, Builtin, SyncImpl, int_in, option, params, text
from rtde_emu.script.errors import RobotApiError, ScriptValueError
from rtde_emu.script.values import (
    ObjectHandle,
    Pose,
    Struct,
    Value,
    is_number,
    to_bool,
    to_float,
    to_int,
    type_name,
)

MAX_SIGNAL_NAME = 20
SIGNAL_TYPES = {0: "digital_input", 1: "digital_output", 2: "register_input", 3: "register_output"}
MAX_REGISTERS = 123
MAX_COILS = 1968
POSE_KEYS = ("x", "y", "z", "rx", "ry", "rz")
RPC_KIND = "xmlrpc"

# --- Modbus ---------------------------------------------------------------------------------


def _signal_name(v: object) -> str:
    name = text(v, "signal_name")
    if not name:
        raise ScriptValueError("the Modbus signal name cannot be empty")
    if len(name) > MAX_SIGNAL_NAME:
        raise ScriptValueError(
            f"the Modbus signal name {name!r} is longer than {MAX_SIGNAL_NAME} characters"
        )
    return name


def _ip(v: object) -> str:
    ip = text(v, "IP").strip()
    if not ip:
        raise ScriptValueError("the Modbus unit's IP cannot be empty")
    return ip


def _secondary(v: object) -> None:
    if to_bool(v, "is_secondary_program"):
        raise ScriptValueError("is_secondary_program is for internal use only and must be False")


def _add_signal(api: RobotApi, a: Args) -> None:
    kind = int_in(a[3], 0, 3, "signal_type")
    limit = MAX_COILS if kind in (0, 1) else MAX_REGISTERS
    api.modbus_add_signal(
        _ip(a[0]),
        int_in(a[1], 0, 255, "slave_number"),
        int_in(a[2], 0, 65535, "signal_address"),
        SIGNAL_TYPES[kind],
        _signal_name(a[4]),
        to_bool(a[5], "sequential_mode"),
        int_in(a[6], 1, limit, "register_count"),
    )


def _add_rw_signal(api: RobotApi, a: Args) -> None:
    api.modbus_add_rw_signal(
        _ip(a[0]),
        int_in(a[1], 0, 255, "slave_number"),
        int_in(a[2], 0, 65535, "read_address"),
        int_in(a[3], 1, MAX_REGISTERS, "read_register_count"),
        int_in(a[4], 0, 65535, "write_address"),
        int_in(a[5], 1, MAX_REGISTERS, "write_register_count"),
        _signal_name(a[6]),
        to_bool(a[7], "sequential_mode"),
    )


def _get_status(api: RobotApi, a: Args) -> Value:
    _secondary(a[1])
    value = api.modbus_get_signal_status(_signal_name(a[0]))
    if isinstance(value, list | tuple):
        return tuple(value)
    return cast(Value, value)  # a bool, an int or a list: what the signal holds


def _word(v: object) -> int:
    n = to_int(v, "register_value")
    if not 0 <= n <= 65535:
        raise ScriptValueError(f"a Modbus register value must be a word 0..65535, got {n}")
    return n


def _set_register(api: RobotApi, a: Args) -> None:
    _secondary(a[2])
    v = a[1]
    words = [_word(x) for x in v] if isinstance(v, tuple) else [_word(v)]
    api.modbus_set_output(_signal_name(a[0]), words)


def _set_signal(api: RobotApi, a: Args) -> None:
    _secondary(a[2])
    v = a[1]
    bits = (
        [to_bool(x, "digital_value") for x in v]
        if isinstance(v, tuple)
        else [to_bool(v, "digital_value")]
    )
    api.modbus_set_output(_signal_name(a[0]), bits)


def _update_frequency(api: RobotApi, a: Args) -> None:
    """0..125 Hz; 0 or a negative value: no cyclic update (read once, then on request)."""
    freq = to_int(a[1], "update_frequency")
    if freq > 125:
        raise ScriptValueError(f"update_frequency must be at most 125 Hz, got {freq}")
    api.modbus_configure(_signal_name(a[0]), frequency=max(0, freq))


def _watchdog(api: RobotApi, a: Args) -> None:
    t = to_float(a[1], "new_timeout_in_sec")
    if not 0.0 <= t <= 300.0:
        raise ScriptValueError(f"the Modbus signal watchdog must be 0..300 s, got {t}")
    api.modbus_configure(_signal_name(a[0]), watchdog=t)


def _input_action(api: RobotApi, a: Args) -> None:
    action = option(a[1], ("default", "freedrive"), "modbus_set_digital_input_action: action")
    api.modbus_configure(_signal_name(a[0]), input_action=action)


def _get_error(api: RobotApi, a: Args) -> int:
    source = int_in(a[1], 0, 2, "error_source")
    return int(api.modbus_get_error(_signal_name(a[0]), source))


def _custom_command(api: RobotApi, a: Args) -> None:
    data = a[3]
    if not isinstance(data, tuple):
        raise ScriptValueError(
            f"modbus_send_custom_command: data must be a list, got {type_name(data)}"
        )
    payload = bytes(int_in(x, 0, 255, "data byte") for x in data)
    api.modbus_send_custom_command(
        _ip(a[0]),
        int_in(a[1], 0, 255, "slave_number"),
        int_in(a[2], 1, 127, "function_code"),
        payload,
    )


def _reset_connection(api: RobotApi, a: Args) -> Generator[None, None, None]:
    """Reconnect every signal of the device; blocking: wait while the connection fails."""
    ip = _ip(a[0])
    blocking = to_bool(a[1], "is_blocking")
    api.modbus_reset_connection(ip)
    if not blocking:
        return
    yield
    while not api.modbus_connected(ip):
        yield


# --- XML-RPC ----------------------------------------------------------------------------------


def _rpc_factory(api: RobotApi, a: Args) -> ObjectHandle:
    kind = option(a[0], (RPC_KIND,), "rpc_factory: type")
    return ObjectHandle(kind, api.rpc_open(text(a[1], "rpc_factory: url")))


def to_rpc(v: object) -> Any:
    """A URScript value as an XML-RPC value."""
    if isinstance(v, bool | str) or is_number(v):
        if isinstance(v, float) and not math.isfinite(v):
            raise ScriptValueError("XML-RPC cannot carry nan or inf")
        return v
    if isinstance(v, Pose):
        return dict(zip(POSE_KEYS, v.values, strict=True))
    if isinstance(v, Struct):
        return {n: to_rpc(x) for n, x in zip(v.names, v.values, strict=True)}
    if isinstance(v, tuple):
        return [to_rpc(x) for x in v]
    raise ScriptValueError(f"a {type_name(v)} cannot be sent over XML-RPC")


def from_rpc(v: object) -> Value:
    """An XML-RPC answer as a URScript value."""
    if isinstance(v, bool | str) or is_number(v):
        return v  # type: ignore[return-value]
    if isinstance(v, list | tuple):
        return tuple(from_rpc(x) for x in v)
    if isinstance(v, Mapping):
        if sorted(v) == sorted(POSE_KEYS) and all(is_number(v[k]) for k in POSE_KEYS):
            return Pose.of([v[k] for k in POSE_KEYS])
        return Struct(tuple(str(k) for k in v), tuple(from_rpc(x) for x in v.values()))
    if v is None:
        raise ScriptValueError("the XML-RPC answer has no value (nil)")
    return str(v)


def _rpc_call(
    api: RobotApi, handle: ObjectHandle, name: str, args: tuple[Any, ...], kwargs: Mapping[str, Any]
) -> Generator[None, None, Value | None]:
    if name == "closeXMLRPCClientConnection":
        api.rpc_close(handle.id)
        return None
    if kwargs:
        raise ScriptValueError(f"XML-RPC method {name}: arguments cannot be named")
    request = api.rpc_call(handle.id, name, [to_rpc(x) for x in args])
    while True:
        done, value = api.rpc_result(request)
        if done:
            return from_rpc(value)
        yield


def call_method(
    api: RobotApi, obj: ObjectHandle, name: str, args: tuple[Any, ...], kwargs: Mapping[str, Any]
) -> Generator[None, None, Value | None]:
    """``obj.name(args)``: the method of an object the program holds."""
    if obj.kind == RPC_KIND:
        return (yield from _rpc_call(api, obj, name, args, kwargs))
    raise RobotApiError(f"a {obj.kind} has no method {name}")


def _time_since_invalid(api: RobotApi, a: Args) -> float:
    return float(api.modbus_time_since_invalid(_signal_name(a[0])))


def _configure(field: str) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> None:
        api.modbus_configure(_signal_name(a[0]), **{field: True})

    return impl


BUILTINS: tuple[Builtin, ...] = (
    Builtin(
        "modbus_add_signal",
        params("IP", "slave_number", "signal_address", "signal_type", "signal_name",
               "sequential_mode", "register_count", sequential_mode=False, register_count=1),
        _add_signal,
    ),
    Builtin(
        "modbus_add_rw_signal",
        params("IP", "slave_number", "read_address", "read_register_count", "write_address",
               "write_register_count", "signal_name", "sequential_mode", sequential_mode=False),
        _add_rw_signal,
    ),
    Builtin(
        "modbus_delete_signal",
        params("signal_name"),
        lambda api, a: api.modbus_delete_signal(_signal_name(a[0])),
    ),
    Builtin(
        "modbus_get_signal_status",
        params("signal_name", "is_secondary_program", is_secondary_program=False),
        _get_status,
    ),
    Builtin(
        "modbus_set_output_register",
        params("signal_name", "register_value", "is_secondary_program",
               is_secondary_program=False),
        _set_register,
    ),
    Builtin(
        "modbus_set_output_signal",
        params("signal_name", "digital_value", "is_secondary_program",
               is_secondary_program=False),
        _set_signal,
    ),
    Builtin(
        "modbus_set_signal_update_frequency",
        params("signal_name", "update_frequency"),
        _update_frequency,
    ),
    Builtin(
        "modbus_set_signal_watchdog", params("signal_name", "new_timeout_in_sec"), _watchdog
    ),
    Builtin("modbus_get_error", params("signal_name", "error_source", error_source=0), _get_error),
    Builtin(
        "modbus_get_time_since_signal_invalid", params("signal_name"), _time_since_invalid
    ),
    Builtin("modbus_request_update_signal_value", params("signal_name"), _configure("refresh")),
    Builtin(
        "modbus_set_digital_input_action", params("signal_name", "action"), _input_action
    ),
    Builtin(
        "modbus_send_custom_command",
        params("IP", "slave_number", "function_code", "data"),
        _custom_command,
    ),
    Builtin(
        "modbus_reset_connection",
        params("connection_id", "is_blocking", is_blocking=True),
        _reset_connection,
        True,
    ),
    Builtin("rpc_factory", params("type", "url"), _rpc_factory),
)  # fmt: skip
