"""The controller as URScript sees it, part 2: settings, physical readings, flags, ports,
client sockets, RTDE values, Modbus signals and XML-RPC (a part of ``ScriptApi``).

Theory of operation
-------------------
* **Settings** the manual only names (:meth:`Devices.configure`) are stored here and
  applied where the controller shows them: tool output modes and the tool/standard analog
  domains reach RTDE (``tool_output_mode``, ``tool_digital_output{0,1}_mode``,
  ``analog_io_types``, ``tool_analog_input_types``) and the primary TOOL_MODE_INFO; the
  gravity and base acceleration reach RTDE ``target_gravity`` / ``target_base_acceleration``
  (:meth:`Devices.snapshot_fields`, read by the controller's snapshot). Run-state
  outputs are applied when a program starts and stops. The others (base light, holding
  torque, jerk gain, motion version, ...) are stored and read back. An input set to the
  "freedrive" action puts the arm in freedrive mode while it is high (the freedrive mode
  itself is the simplified one of ``ScriptApi``).
* **Readings** with nothing modelled behind them are plausible constants: the control box
  at 35 degC; joint and tool temperatures, tool current come from the published state; the
  tool accelerometer is gravity seen in the tool frame.
* **Flags** (``set_flag``) keep their value between programs, as on the robot.
* **Ports** (``read_port_*``/``write_port_*``) are the controller's Modbus server map: 256
  coils and 256 registers; register 0 mirrors the digital inputs and register 1 the digital
  outputs (read-only), 128..255 are the general purpose registers.
* **Client sockets** (``socket_open`` ...) are :class:`ScriptSockets`, loopback only too.
* **Modbus and XML-RPC** I/O runs off the tick (``modbus_client.py``, ``xmlrpc_client.py``);
  both reach loopback addresses only. Signals and RPC handles end with the program (PolyScope
  adds its installation's signals again at the start of every program); a digital output
  with a run-state choice is first written its stopped value.
"""

from __future__ import annotations

import math
import time
from typing import Any

from rtde_emu.controller.force import ForceControl
from rtde_emu.controller.modbus_client import ModbusClient, Signal
from rtde_emu.controller.parts import RobotCore
from rtde_emu.controller.script_sockets import ScriptSockets, resolve_loopback
from rtde_emu.controller.tracking import Tracking
from rtde_emu.controller.xmlrpc_client import RpcClients, RpcError
from rtde_emu.physics import kinematics as kin
from rtde_emu.protocol.rtde_fields import OUTPUT_FIELDS
from rtde_emu.script import RobotApiError
from rtde_emu.state import MessageKind

CONTROLLER_TEMPERATURE_C = 35.0
N_PORTS = 256
_BANK_SHIFT = {"standard": 0, "configurable": 8, "tool": 16}

_STORED = {
    "baselight": ("iec",),
    "high_holding_torque": True,
    "tool_communication": (False, 115200, 0, 1, 1.5, 3.5),
    "screw_driving": None,
    "tool_wrench_limit": None,
    "jerk_gain_scaling": 1.0,
    "motion_version": 0,
    "safety_mode_transition_hardness": 0,
    "pause_on_error_code": None,
    "position_deviation_warning": (False, 0.8),
    "revolution_counter_q_near": (0.0,) * 6,
}


class Devices:
    """Settings, readings, IO extras, client sockets and the networked devices."""

    SCRIPT_API = (
        "configure", "get_setting", "get_actual_joint_accelerations", "get_joint_temperatures",
        "get_controller_temperature", "get_tool_temperature", "get_tool_current",
        "get_tool_accelerometer", "get_gravity", "set_base_acceleration",
        "get_base_acceleration", "powerdown", "get_time", "socket_open", "socket_status",
        "socket_close", "socket_send", "socket_peek", "socket_consume", "set_digital_out",
        "get_digital_out", "get_digital_in", "set_analog_out", "get_analog_in",
        "get_analog_out", "get_tool_analog_in", "set_flag", "get_flag", "read_port",
        "write_port", "get_rtde_value", "modbus_add_signal", "modbus_add_rw_signal",
        "modbus_delete_signal", "modbus_get_signal_status", "modbus_set_output",
        "modbus_configure", "modbus_get_error", "modbus_time_since_invalid",
        "modbus_send_custom_command", "modbus_reset_connection", "modbus_connected",
        "rpc_open", "rpc_close", "rpc_call", "rpc_result",
    )  # fmt: skip
    """The methods of ``rtde_emu.script.RobotApi`` this part answers."""

    def __init__(self, core: RobotCore, force: ForceControl, tracking: Tracking) -> None:
        self._c = core
        self._force = force  # force mode's damping and gain scaling are settings too
        self._tracking = tracking  # the encoders' counts reach RTDE with these fields
        self.sockets = ScriptSockets()
        # the networked devices (their worker threads start on first use)
        self.modbus = ModbusClient(lambda: core.modbus_port)
        self.rpc = RpcClients()
        self._boot_settings()

    def reset(self) -> None:
        """Back to boot (``emu reset``): the program's sockets, signals and handles go (the
        objects that own worker threads stay), settings, flags and ports as at boot."""
        self.sockets.close_all()
        self.modbus.clear()
        self.rpc.close_all()
        self._boot_settings()

    def _boot_settings(self) -> None:
        self.gravity = (0.0, 0.0, 9.82)  # set_gravity; the installation's mounting at boot
        self.freedrive: tuple[int, ...] | None = None  # freedrive_mode's axes, or an input's
        self.settings: dict[str, Any] = dict(_STORED)
        self.tool_output_mode = 0
        self.tool_digital_output_modes = [1, 1]
        self.tool_analog_input_types = 0
        self.base_acceleration = (0.0, 0.0, 0.0)
        self.input_actions: dict[tuple[str, int], str] = {}
        self.runstate_outputs: dict[tuple[str, int], int] = {}
        self.flags = 0
        self.port_bits = [0] * N_PORTS
        self.port_registers = [0] * N_PORTS
        self._was_running = False
        self._input_freedrive = False  # freedrive was entered by an input action

    # ---- per tick (ScriptApi.on_tick)
    def tick(self, running: bool) -> None:
        if running != self._was_running:
            self._was_running = running
            self._apply_runstate(running)
            if not running:
                self.modbus.clear()
                self.rpc.close_all()
        if running and len(self.modbus):
            self._modbus_watchdog()
        if self.input_actions or self._input_freedrive:
            self._input_action_tick()
        if len(self.sockets):
            if running:
                self.sockets.poll()
            else:
                self.sockets.close_all()  # the program's sockets close when it stops

    def _input_action_tick(self) -> None:
        """Inputs set to the "freedrive" action hold the arm in freedrive while high."""
        regs = self._c.registers
        high = False
        for (bank, port), action in self.input_actions.items():
            if action != "freedrive":
                continue
            if bank == "gp_boolean":
                high = high or bool(regs.input_bits >> port & 1)
            else:
                high = high or bool(regs.digital_in >> (_BANK_SHIFT[bank] + port) & 1)
        for sig in self.modbus.signals():
            if sig.input_action == "freedrive" and sig.kind == "digital_input":
                high = high or sig.status() is True
        if high and self.freedrive is None:
            self.freedrive = (1, 1, 1, 1, 1, 1)
            self._input_freedrive = True
        elif not high and self._input_freedrive:
            self.freedrive = None
            self._input_freedrive = False

    def _apply_runstate(self, running: bool) -> None:
        """Choices: 1 low when stopped, 2 high when stopped, 3 high running / low stopped."""
        regs = self._c.registers
        for (bank, n), choice in self.runstate_outputs.items():
            if choice == 0 or (running and choice in (1, 2)):
                continue
            high = choice == 2 or (choice == 3 and running)
            if bank == "gp_boolean":
                regs.write_output_bit(n, high)
            elif bank == "standard_analog":
                voltage = bool(regs.analog_io_types >> (2 + n) & 1)
                regs.analog_out[n] = (
                    (10.0 if high else 0.0) if voltage else (0.02 if high else 0.004)
                )
            else:
                bit = 1 << (_BANK_SHIFT[bank] + n)
                regs.digital_out = regs.digital_out | bit if high else regs.digital_out & ~bit

    def _modbus_watchdog(self) -> None:
        now = time.monotonic()
        for s in self.modbus.signals():
            invalid = s.invalid_for(now) if s.watchdog > 0 else None
            if invalid is not None and invalid > s.watchdog:
                c = self._c
                c.publish(
                    MessageKind.RUNTIME_EXCEPTION,
                    f"Modbus signal {s.name}: no valid answer from {s.host} for "
                    f"{invalid:.1f} s (watchdog {s.watchdog:g} s)",
                    level=3,
                )
                c.end_program("modbus watchdog")
                return

    def snapshot_fields(self) -> dict[str, object]:
        """What the published state shows of the script settings (a few scalars a tick)."""
        g = self.gravity
        return {
            "tool_output_mode": self.tool_output_mode,
            "tool_digital_output0_mode": self.tool_digital_output_modes[0],
            "tool_digital_output1_mode": self.tool_digital_output_modes[1],
            "tool_analog_input_types": self.tool_analog_input_types,
            "target_gravity": (-g[0], -g[1], -g[2]),
            "target_base_acceleration": (*self.base_acceleration, 0.0, 0.0, 0.0),
            "encoder0_raw": self._tracking.encoders[0].count,
            "encoder1_raw": self._tracking.encoders[1].count,
        }

    # ---- settings
    def configure(self, name: str, value: Any) -> None:
        regs = self._c.registers
        if name == "tool_output_mode":
            self.tool_output_mode = int(value)
        elif name == "tool_digital_output_mode":
            n, mode = value
            self.tool_digital_output_modes[n] = mode
        elif name in ("standard_analog_input_domain", "standard_analog_output_domain"):
            port, domain = value
            bit = 1 << (port if name == "standard_analog_input_domain" else 2 + port)
            regs.analog_io_types = (
                regs.analog_io_types | bit if domain else regs.analog_io_types & ~bit
            )
        elif name == "tool_analog_input_domain":
            port, domain = value
            bit = 1 << port
            t = self.tool_analog_input_types
            self.tool_analog_input_types = t | bit if domain else t & ~bit
        elif name == "input_action":
            if value is None:
                self.input_actions.clear()
            else:
                bank, port, action = value
                self.input_actions[(bank, port)] = action
        elif name == "runstate_output":
            bank, n, choice = value
            self.runstate_outputs[(bank, n)] = choice
        elif name in self.settings:
            self.settings[name] = value
        else:
            raise RobotApiError(f"unknown controller setting {name}")

    def get_setting(self, name: str) -> object:
        if name == "force_mode_damping":
            return float(self._force.damping)
        if name == "force_mode_gain_scaling":
            return float(self._force.gain_scaling)
        if name not in self.settings:
            raise RobotApiError(f"unknown controller setting {name}")
        return self.settings[name]

    # ---- physical readings
    def get_actual_joint_accelerations(self) -> list[float]:
        return [float(x) for x in self._c.arm.target_qdd]

    def get_joint_temperatures(self) -> list[float]:
        return list(self._c.snapshot().joint_temperatures)

    def get_controller_temperature(self) -> float:
        return CONTROLLER_TEMPERATURE_C

    def get_tool_temperature(self) -> float:
        return float(self._c.snapshot().tool_temperature)

    def get_tool_current(self) -> float:
        return float(self._c.snapshot().tool_output_current)

    def get_tool_accelerometer(self) -> list[float]:
        c = self._c
        pose = kin.fk_tcp(c.model, c.snapshot().actual_q)
        rot = kin.pose_to_matrix(list(pose))[:3, :3]
        g = rot.T @ list(self.gravity)
        return [float(g[0]), float(g[1]), float(g[2])]

    def get_gravity(self) -> list[float]:
        return list(self.gravity)

    def set_base_acceleration(self, a: list[float]) -> None:
        if not all(math.isfinite(x) for x in a):
            raise RobotApiError("set_base_acceleration: the acceleration must be finite")
        self.base_acceleration = (float(a[0]), float(a[1]), float(a[2]))

    def get_base_acceleration(self) -> list[float]:
        return list(self.base_acceleration)

    def powerdown(self) -> None:
        self._c.power_off()

    def get_time(self, mode: int) -> float:
        return self._c.time_s if mode == 0 else time.time()

    # ---- client sockets (controller/script_sockets.py)
    def socket_open(self, address: str, port: int, name: str) -> None:
        self.sockets.own_host = self._c.script_host
        self.sockets.open(address, port, name)

    def socket_status(self, name: str) -> str:
        return self.sockets.status(name)

    def socket_close(self, name: str) -> None:
        self.sockets.close(name)

    def socket_send(self, name: str, data: bytes) -> bool:
        return self.sockets.send(name, data)

    def socket_peek(self, name: str) -> bytes | None:
        return self.sockets.peek(name)

    def socket_consume(self, name: str, n: int) -> None:
        self.sockets.consume(name, n)

    # ---- IO
    def set_digital_out(self, bank: str, n: int, value: bool) -> None:
        regs = self._c.registers
        bit = 1 << (_BANK_SHIFT[bank] + n)
        regs.digital_out = regs.digital_out | bit if value else regs.digital_out & ~bit

    def get_digital_out(self, bank: str, n: int) -> bool:
        return bool(self._c.registers.digital_out >> (_BANK_SHIFT[bank] + n) & 1)

    def get_digital_in(self, bank: str, n: int) -> bool:
        return bool(self._c.registers.digital_in >> (_BANK_SHIFT[bank] + n) & 1)

    def set_analog_out(self, n: int, ratio: float) -> None:
        regs = self._c.registers
        voltage = bool(regs.analog_io_types >> (2 + n) & 1)
        regs.analog_out[n] = ratio * 10.0 if voltage else 0.004 + ratio * 0.016

    def get_analog_in(self, n: int) -> float:
        s = self._c.snapshot()
        return float(s.standard_analog_input0 if n == 0 else s.standard_analog_input1)

    # ---- IO extras
    def get_analog_out(self, n: int) -> float:
        return float(self._c.registers.analog_out[n])

    def get_tool_analog_in(self, n: int) -> float:
        s = self._c.snapshot()
        return float(s.tool_analog_input0 if n == 0 else s.tool_analog_input1)

    def set_flag(self, n: int, value: bool) -> None:
        self.flags = self.flags | 1 << n if value else self.flags & ~(1 << n)

    def get_flag(self, n: int) -> bool:
        return bool(self.flags >> n & 1)

    def _port(self, address: int) -> int:
        if not 0 <= address < N_PORTS:
            raise RobotApiError(f"port address {address} out of range 0..{N_PORTS - 1}")
        return address

    def read_port(self, kind: str, address: int) -> int:
        i = self._port(address)
        if kind == "bit":
            return self.port_bits[i]
        regs = self._c.registers
        if i == 0:
            value = regs.digital_in & 0xFFFF
        elif i == 1:
            value = regs.digital_out & 0xFFFF
        else:
            value = self.port_registers[i]
        return value - 0x10000 if value >= 0x8000 else value

    def write_port(self, kind: str, address: int, value: int) -> None:
        i = self._port(address)
        if kind == "bit":
            self.port_bits[i] = 1 if value else 0
            return
        if i in (0, 1):
            raise RobotApiError(f"port register {i} mirrors the digital IO and is read-only")
        self.port_registers[i] = value & 0xFFFF

    def get_rtde_value(self, key: str) -> object:
        f = OUTPUT_FIELDS.get(key)
        if f is None or f.getter is None:
            raise RobotApiError(f"get_rtde_value: {key} is not an RTDE output field")
        value: Any = f.getter(self._c.snapshot())
        if f.rtde_type == "BOOL":
            return bool(value)
        if isinstance(value, tuple | list):
            return [float(x) if f.rtde_type.endswith("D") else int(x) for x in value]
        return float(value) if f.rtde_type == "DOUBLE" else int(value)

    # ---- Modbus (controller/modbus_client.py)
    def _unit(self, ip: str) -> tuple[str, int]:
        target = resolve_loopback(ip, self._c.script_host)
        if isinstance(target, str):
            raise RobotApiError(f"Modbus unit {ip} refused: {target}")
        return target

    def _signal(self, name: str) -> Signal:
        try:
            return self.modbus.get(name)
        except KeyError:
            raise RobotApiError(f"no Modbus signal named {name!r}") from None

    def modbus_add_signal(
        self, ip: str, slave: int, address: int, kind: str, name: str, sequential: bool, count: int
    ) -> None:
        host, family = self._unit(ip)
        sig = Signal(name, host, family, slave, kind, address, count, sequential=sequential)
        self._add(sig)

    def modbus_add_rw_signal(
        self,
        ip: str,
        slave: int,
        read_address: int,
        read_count: int,
        write_address: int,
        write_count: int,
        name: str,
        sequential: bool,
    ) -> None:
        host, family = self._unit(ip)
        sig = Signal(name, host, family, slave, "rw", read_address, read_count,
                     write_address, write_count, sequential)  # fmt: skip
        self._add(sig)

    def _add(self, sig: Signal) -> None:
        try:
            self.modbus.add(sig)
        except ValueError as exc:
            raise RobotApiError(str(exc)) from None

    def modbus_delete_signal(self, name: str) -> None:
        self._signal(name)
        self.modbus.delete(name)

    def modbus_get_signal_status(self, name: str) -> object:
        return self._signal(name).status()

    def modbus_set_output(self, name: str, values: list[int] | list[bool]) -> None:
        s = self._signal(name)
        if s.kind in ("digital_input", "register_input"):
            raise RobotApiError(f"Modbus signal {name} is an input and cannot be set")
        bits = isinstance(values[0], bool)
        if bits != s.is_bits:
            want = "booleans" if s.is_bits else "register values"
            raise RobotApiError(f"Modbus signal {name} takes {want}")
        expected = s.write_count if s.kind == "rw" else s.count
        if len(values) != expected:
            raise RobotApiError(f"Modbus signal {name} has {expected} values, got {len(values)}")
        self.modbus.set_output(name, values)

    def modbus_configure(self, name: str, **settings: object) -> None:
        s = self._signal(name)
        if "runstate" in settings and s.kind != "digital_output":
            raise RobotApiError(f"Modbus signal {name} is not a digital output")
        self.modbus.configure(name, **settings)
        if settings.get("runstate") == 3:  # high while the program runs
            self.modbus.set_output(name, [True] * s.count)

    def modbus_get_error(self, name: str, source: int) -> int:
        s = self._signal(name)
        if source == 1:
            return s.device_error
        if source == 2:
            return s.connection_error
        return s.device_error or s.connection_error

    def modbus_time_since_invalid(self, name: str) -> float:
        s = self._signal(name)
        if s.device_error == 0 and s.connection_error == 0 and s.polled_once:
            return 0.0
        return max(0.0, time.monotonic() - s.last_valid)

    def modbus_send_custom_command(self, ip: str, slave: int, function: int, data: bytes) -> None:
        host, _family = self._unit(ip)
        self.modbus.custom_command(host, slave, function, data)

    def modbus_reset_connection(self, ip: str) -> None:
        self.modbus.reset(self._unit(ip)[0])

    def modbus_connected(self, ip: str) -> bool:
        return self.modbus.connected(self._unit(ip)[0])

    # ---- XML-RPC (controller/xmlrpc_client.py)
    def rpc_open(self, url: str) -> int:
        self.rpc.own_host = self._c.script_host
        try:
            return self.rpc.open(url)
        except RpcError as exc:
            raise RobotApiError(str(exc)) from None

    def rpc_close(self, handle: int) -> None:
        self.rpc.close(handle)

    def rpc_call(self, handle: int, method: str, args: list[object]) -> int:
        try:
            return self.rpc.call(handle, method, args)
        except RpcError as exc:
            raise RobotApiError(str(exc)) from None

    def rpc_result(self, request: int) -> tuple[bool, object]:
        try:
            return self.rpc.result(request)
        except RpcError as exc:
            raise RobotApiError(str(exc)) from None
