"""The port through which a URScript program talks to the robot.

The interpreter never touches robot state: every builtin that observes or commands the
robot calls one method of :class:`RobotApi`, which the controller implements. Values
cross this boundary as plain Python: poses and joint vectors are ``list[float]`` of 6,
registers are ``bool``/``int``/``float``. Which of the two a 6-list is, is said
explicitly (``is_pose``).

Motion methods return a :class:`MotionHandle` at once; the interpreter then yields the
calling URScript thread tick after tick until ``is_done()`` is true (at least one tick).
Any method may raise :class:`RobotApiError`; the running program then stops with a
runtime error at the position of the call. A handle may also offer ``cancel()``
(:class:`CancellableMotion`): when the thread waiting on it is killed, the interpreter
cancels it, so ``kill`` stops the motion the thread owned.

Matrices (``get_mass_matrix``, ``get_jacobian``) cross as a list of rows.

Devices on other machines (Modbus units, XML-RPC servers) are reached through the robot
too; it does the network I/O off the tick and the builtins poll for the result, so no
method here blocks. The world model is a :class:`~rtde_emu.script.worldmodel.WorldModel`
the robot owns; the builtins pass it the robot's current flange and TCP (``world_robot``).

Client sockets cross as bytes: the robot side connects, sends and receives without blocking,
and the socket builtins parse what arrived and yield ticks while they wait for more.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from rtde_emu.script.errors import RobotApiError
from rtde_emu.script.worldmodel import Robot, WorldModel

__all__ = ["CancellableMotion", "MotionHandle", "RobotApi", "RobotApiError"]


@runtime_checkable
class MotionHandle(Protocol):
    """A motion the robot has accepted; the calling thread waits until it is done."""

    def is_done(self) -> bool:
        """True once the motion has finished (or has reached its blend point)."""
        ...


class CancellableMotion(MotionHandle, Protocol):
    """A motion handle whose owner can withdraw it (``kill`` of the thread that waits on it)."""

    def cancel(self) -> None:
        """Stop the motion if it is still the robot's active one."""
        ...


class RobotApi(Protocol):
    """Everything a script may ask of the robot."""

    # --- motion ------------------------------------------------------------------------

    def movej(
        self, target: list[float], is_pose: bool, a: float, v: float, t: float, r: float
    ) -> MotionHandle:
        """Move linearly in joint space to ``target`` (a pose means: IK first)."""
        ...

    def movel(
        self,
        target: list[float],
        is_pose: bool,
        a: float,
        v: float,
        t: float,
        r: float,
    ) -> MotionHandle:
        """Move linearly in tool space to ``target`` (a joint list means: FK first); a move
        the joints cannot make at ``v`` is slowed until they can."""
        ...

    def movep(
        self, target: list[float], is_pose: bool, a: float, v: float, r: float
    ) -> MotionHandle:
        """Move in tool space at constant tool speed to ``target`` (blends with ``r``)."""
        ...

    def movec(
        self, pose_via: list[float], pose_to: list[float], a: float, v: float, r: float, mode: int
    ) -> MotionHandle:
        """Move along a circular arc through ``pose_via`` to ``pose_to``."""
        ...

    def stopj(self, a: float) -> MotionHandle:
        """Decelerate in joint space with ``a`` rad/s^2 to standstill."""
        ...

    def stopl(self, a: float) -> MotionHandle:
        """Decelerate in tool space with ``a`` m/s^2 to standstill."""
        ...

    # --- messages ----------------------------------------------------------------------

    def textmsg(self, text: str) -> None:
        """Write ``text`` to the log (a primary-interface text message)."""
        ...

    def popup(self, text: str, title: str, warning: bool, error: bool, blocking: bool) -> None:
        """Show a popup on the (virtual) teach pendant."""
        ...

    # --- configuration and kinematics -------------------------------------------------

    def set_tcp(self, pose: list[float]) -> None:
        """Set the tool centre point relative to the flange."""
        ...

    def get_inverse_kin(
        self,
        x: list[float],
        qnear: list[float] | None,
        max_position_error: float,
        max_orientation_error: float,
        tcp: list[float] | None,
    ) -> list[float]:
        """Joint positions reaching pose ``x`` (nearest to ``qnear``); raise if none."""
        ...

    def get_forward_kin(self, q: list[float] | None, tcp: list[float] | None) -> list[float]:
        """TCP pose for joints ``q`` (current joints when None) and ``tcp`` (active when None)."""
        ...

    def get_steptime(self) -> float:
        """Duration of one controller tick in seconds (0.002 on e-series)."""
        ...

    # --- state ---------------------------------------------------------------------------

    def get_actual_joint_positions(self) -> list[float]: ...

    def get_actual_tcp_pose(self) -> list[float]: ...

    def get_target_joint_positions(self) -> list[float]: ...

    def get_target_tcp_pose(self) -> list[float]: ...

    def get_actual_joint_speeds(self) -> list[float]: ...

    def get_actual_tcp_speed(self) -> list[float]: ...

    # --- general purpose registers -------------------------------------------------------

    def read_input_boolean_register(self, n: int) -> bool: ...

    def read_input_integer_register(self, n: int) -> int: ...

    def read_input_float_register(self, n: int) -> float: ...

    def read_output_boolean_register(self, n: int) -> bool: ...

    def read_output_integer_register(self, n: int) -> int: ...

    def read_output_float_register(self, n: int) -> float: ...

    def write_output_boolean_register(self, n: int, value: bool) -> None: ...

    def write_output_integer_register(self, n: int, value: int) -> None: ...

    def write_output_float_register(self, n: int, value: float) -> None: ...

    # --- streaming motion (speed and servo) ----------------------------------------------

    def speedj(self, qd: list[float], a: float, t: float) -> MotionHandle:
        """Joint speed ``qd``; done after ``t`` s, or when reached when ``t`` is 0."""
        ...

    def speedl(self, xd: list[float], a: float, t: float, a_rot: float) -> MotionHandle:
        """Tool speed ``xd`` (base frame); done after ``t`` s, or when reached when ``t`` is 0."""
        ...

    def servoj(
        self, q: list[float], a: float, v: float, t: float, lookahead_time: float, gain: float
    ) -> MotionHandle:
        """Servo to joint target ``q``; done after ``t`` s (at least one tick)."""
        ...

    def set_tool_voltage(self, voltage: int) -> None:
        """Tool supply voltage: 0, 12 or 24 V (reported as RTDE tool_output_voltage)."""
        ...

    def direct_torque(self, torque: list[float], friction_comp: bool) -> MotionHandle:
        """One control cycle of joint torque control (simplified in the emulator)."""
        ...

    def servoc(self, pose: list[float], a: float, v: float, r: float) -> MotionHandle:
        """Servo linearly to ``pose``; done within the blend radius ``r`` of it."""
        ...

    # --- more state ------------------------------------------------------------------------

    def get_target_joint_speeds(self) -> list[float]: ...

    def get_target_tcp_speed(self) -> list[float]: ...

    def get_target_joint_accelerations(self) -> list[float]: ...

    def get_actual_tool_flange_pose(self) -> list[float]: ...

    def get_tcp_offset(self) -> list[float]: ...

    def get_tcp_force(self) -> list[float]: ...

    def get_actual_joint_positions_history(self, steps: int) -> list[float]:
        """Actual joints ``steps`` controller cycles ago (0: now)."""
        ...

    def get_target_waypoint(self) -> list[float]:
        """TCP pose the active move is heading for (the target pose when at rest)."""
        ...

    def is_steady(self) -> bool: ...

    def is_within_safety_limits(self, target: list[float], is_pose: bool) -> bool: ...

    # --- dynamics ----------------------------------------------------------------------------

    def get_joint_torques(self) -> list[float]: ...

    def get_mass_matrix(
        self, q: list[float] | None, include_rotors_inertia: bool
    ) -> list[list[float]]:
        """At ``q`` (the actual joints when None)."""
        ...

    def get_coriolis_and_centrifugal_torques(
        self, q: list[float] | None, qd: list[float] | None
    ) -> list[float]: ...

    def get_jacobian(self, q: list[float] | None, tcp: list[float] | None) -> list[list[float]]: ...

    def get_jacobian_time_derivative(
        self, q: list[float] | None, qd: list[float] | None, tcp: list[float] | None
    ) -> list[list[float]]: ...

    # --- configuration ------------------------------------------------------------------------

    def set_payload(self, mass: float, cog: list[float] | None) -> None: ...

    def set_target_payload(
        self, mass: float, cog: list[float], inertia: list[float] | None
    ) -> None: ...

    def get_target_payload(self) -> float: ...

    def get_target_payload_cog(self) -> list[float]: ...

    def get_target_payload_inertia(self) -> list[float]: ...

    def set_gravity(self, direction: list[float]) -> None: ...

    # --- force, teach, freedrive, contact, safety ------------------------------------------

    def force_mode(
        self,
        frame: list[float],
        selection: list[int],
        wrench: list[float],
        kind: int,
        limits: list[float],
    ) -> None: ...

    def end_force_mode(self) -> None: ...

    def force_mode_set_damping(self, damping: float) -> None: ...

    def force_mode_set_gain_scaling(self, scaling: float) -> None: ...

    def zero_ftsensor(self) -> None: ...

    def ft_input(
        self, external: bool, enable: bool, mass: float, offset: list[float], cog: list[float]
    ) -> None:
        """``ft_rtde_input_enable`` (external False) / ``enable_external_ft_sensor`` (True)."""
        ...

    def teach_mode(self, enable: bool) -> None: ...

    def freedrive_mode(self, enable: bool, free_axes: list[int], feature: list[float]) -> None: ...

    def get_freedrive_status(self) -> int: ...

    def tool_contact(self, direction: list[float] | None) -> int:
        """Cycles since the tool touched something in ``direction`` (0: no contact)."""
        ...

    def protective_stop(self) -> None: ...

    def rtde_set_watchdog(self, field: str, min_frequency: float, action: str) -> None: ...

    # --- IO ------------------------------------------------------------------------------------

    def set_digital_out(self, bank: str, n: int, value: bool) -> None:
        """``bank``: "standard" (0..7), "configurable" (0..7) or "tool" (0..1)."""
        ...

    def get_digital_out(self, bank: str, n: int) -> bool: ...

    def get_digital_in(self, bank: str, n: int) -> bool: ...

    def set_analog_out(self, n: int, ratio: float) -> None: ...

    def get_analog_in(self, n: int) -> float: ...

    # --- client sockets (non-blocking; the builtins yield ticks while they wait) ---------------

    def socket_open(self, address: str, port: int, name: str) -> None:
        """Start connecting socket ``name`` (closing an open one of that name first)."""
        ...

    def socket_status(self, name: str) -> str:
        """``"connecting"``, ``"open"``, ``"eof"`` (peer closed) or ``"closed"``."""
        ...

    def socket_close(self, name: str) -> None: ...

    def socket_send(self, name: str, data: bytes) -> bool:
        """Send ``data`` without blocking; False when ``name`` is not open."""
        ...

    def socket_peek(self, name: str) -> bytes | None:
        """Received bytes not yet consumed; None when ``name`` is not open (or closed and empty)."""
        ...

    def socket_consume(self, name: str, n: int) -> None:
        """Drop the first ``n`` received bytes."""
        ...

    # --- physical readings and stored settings ------------------------------------------------

    def get_actual_joint_accelerations(self) -> list[float]: ...

    def get_joint_temperatures(self) -> list[float]: ...

    def get_controller_temperature(self) -> float: ...

    def get_tool_temperature(self) -> float: ...

    def get_tool_current(self) -> float: ...

    def get_tool_accelerometer(self) -> list[float]:
        """Tool-frame acceleration [m/s^2], gravity included (an upward axis reads positive)."""
        ...

    def get_gravity(self) -> list[float]: ...

    def set_base_acceleration(self, a: list[float]) -> None: ...

    def get_base_acceleration(self) -> list[float]: ...

    def powerdown(self) -> None:
        """Power the arm off; the program stops."""
        ...

    def get_time(self, mode: int) -> float:
        """Seconds: 0 controller uptime, 2 system (UTC) time."""
        ...

    def configure(self, name: str, value: object) -> None:
        """Store a controller setting the manual only names (base light, input actions,
        run-state outputs, tool modes, analog domains, motion settings ...). Values arrive
        validated; the controller applies those it shows elsewhere (RTDE, primary)."""
        ...

    def get_setting(self, name: str) -> object: ...

    def set_pos(self, q: list[float]) -> None:
        """Place the (simulated) arm at ``q`` at once."""
        ...

    def get_analog_out(self, n: int) -> float: ...

    def get_tool_analog_in(self, n: int) -> float: ...

    def set_flag(self, n: int, value: bool) -> None: ...

    def get_flag(self, n: int) -> bool: ...

    def read_port(self, kind: str, address: int) -> int:
        """The controller's Modbus server map: ``kind`` "bit" (coils) or "register"."""
        ...

    def write_port(self, kind: str, address: int, value: int) -> None: ...

    def get_rtde_value(self, key: str) -> object:
        """An RTDE output field of the last published state (bool, number or list)."""
        ...

    # --- path offsets, encoders, conveyor and frame tracking ----------------------------------

    def get_target_tcp_pose_along_path(self) -> list[float]: ...

    def get_target_tcp_speed_along_path(self) -> list[float]: ...

    def path_offset_enable(self) -> None: ...

    def path_offset_disable(self, a: float) -> None: ...

    def path_offset_set(self, offset: list[float], kind: str) -> None: ...

    def path_offset_get(self, kind: str) -> list[float]: ...

    def path_offset_configure(self, **settings: float) -> None: ...

    def encoder_configure(self, index: int, kind: str, mode: int, pins: Sequence[int]) -> None:
        """``kind`` "pulse" (decoder ``mode`` on input ``pins``) or "set" (range id ``mode``)."""
        ...

    def encoder_set_tick_count(self, index: int, count: int) -> None: ...

    def encoder_get_tick_count(self, index: int) -> float: ...

    def encoder_range(self, index: int) -> int: ...

    def track_conveyor(
        self, kind: str, frame: list[float], ticks: float, rotate_tool: bool, encoder: int
    ) -> None: ...

    def stop_conveyor_tracking(self, a: float) -> None: ...

    def world_model(self) -> WorldModel: ...

    def world_robot(self) -> Robot:
        """Where the flange and TCP are now (for the world model's moving frames)."""
        ...

    def frame_tracking(self, frame: str | None) -> None:
        """Make motions follow the world model frame ``frame`` (None: stop)."""
        ...

    # --- Modbus TCP client (loopback only; polled off the tick) ------------------------------

    def modbus_add_signal(
        self,
        ip: str,
        slave: int,
        address: int,
        kind: str,
        name: str,
        sequential: bool,
        count: int,
    ) -> None: ...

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
    ) -> None: ...

    def modbus_delete_signal(self, name: str) -> None: ...

    def modbus_get_signal_status(self, name: str) -> object:
        """bool or int (a list for several coils or registers)."""
        ...

    def modbus_set_output(self, name: str, values: list[int] | list[bool]) -> None: ...

    def modbus_configure(self, name: str, **settings: object) -> None: ...

    def modbus_get_error(self, name: str, source: int) -> int: ...

    def modbus_time_since_invalid(self, name: str) -> float: ...

    def modbus_send_custom_command(
        self, ip: str, slave: int, function: int, data: bytes
    ) -> None: ...

    def modbus_reset_connection(self, ip: str) -> None: ...

    def modbus_connected(self, ip: str) -> bool: ...

    # --- XML-RPC (loopback only; calls run off the tick) ---------------------------------------

    def rpc_open(self, url: str) -> int:
        """A handle for the server at ``url``."""
        ...

    def rpc_close(self, handle: int) -> None: ...

    def rpc_call(self, handle: int, method: str, args: list[object]) -> int:
        """Start a call; the result is fetched with :meth:`rpc_result`."""
        ...

    def rpc_result(self, request: int) -> tuple[bool, object]:
        """``(False, None)`` while the call runs, then ``(True, value)``; raises on failure."""
        ...
