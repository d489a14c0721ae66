"""Force control on top of the plant: the flange sensor, force mode, freedrive and teach mode,
direct torque control, and the external push of the fault injection.

Theory of operation
-------------------
*The flange sensor* (:meth:`ForceControl.wrench`) is what an e-series arm's force/torque
sensor at the tool flange reports, as ``actual_TCP_force`` (and ``ft_raw_wrench``,
``tcp_force_scalar``, the primary FORCE_MODE_DATA package, ``get_tcp_force()``): the force
and torque the world exerts on the tool, in the base frame, torques about the TCP that
``set_tcp`` set. It is MuJoCo's own measurement (``MujocoPlant.tcp_wrench``: the contact
forces on the bodies beyond the flange, the Hand-E and what it holds, plus a push) with the
payload model of the real controller on top: the sensor weighs the simulated tool and the
controller subtracts the *declared* payload (``set_payload`` / ``set_target_payload``, a
scene's ``rtde_emu:payload``, else the simulated tool's own mass at boot). A declared payload
1 kg lighter than the real one therefore reads about 9.8 N downwards, as on the real arm.
Contacts of the arm's links are not seen by a sensor at the flange: they show in
``get_joint_torques()`` and in the collision check. ``zero_ftsensor()`` subtracts the reading
of that moment from every later one.

*Force mode* (``force_mode(task_frame, selection_vector, wrench, type, limits)``) is an
admittance controller working on the joint setpoint, not a change of the physics: each tick
it reads the sensor, expresses it in the task frame (type 1: y axis from the TCP towards the
frame's origin; 2: the frame as given; 3: x axis along the TCP's velocity projected on the
frame's x-y plane) and moves every compliant axis at a speed proportional to the force error
``wrench + measured`` (the wrench is what the robot applies to the world, the measurement
what the world applies to the tool: in equilibrium they cancel), at most at that axis's
speed limit. Non-compliant axes follow the program's motion; an actual deviation beyond
their limit is a protective stop. Along a compliant translation (type 2) the program's own
motion is replaced by the force controller's; rotations and types 1 and 3 add an offset to
it. The desired TCP pose becomes a joint setpoint through one Newton step on MuJoCo's
Jacobian at the actual joints (``q_set = q + J^-1 (T_desired - T_actual)``), so the setpoint
is where the arm would be without the deflection a contact causes, and the arm presses with
the stiffness of its joint servo. ``force_mode_set_gain_scaling`` scales the gain,
``force_mode_set_damping`` how fast a compliant axis slows down once the force error is gone
(1: at once, 0: it keeps its speed for a while).

*Freedrive and teach mode* are the same controller with no wrench to regulate: the free
axes (of the feature frame: base, tool as it was at the start, or a pose) move at a speed
proportional to the external wrench; the others hold. Teach mode frees all six in the base
frame.

*Direct torque* (``direct_torque(tau, friction_comp)``) drives the motors with the command
plus gravity (and Coriolis) compensation for one tick (``MujocoPlant.set_joint_torque``);
the joint target follows the actual joints, so that the arm holds where it is when the
commands stop. A joint beyond its speed limit or position range is a protective stop.

*Safety.* While force mode, freedrive or torque control runs, contacts of the tool are
tasks, not collisions; a sensor force beyond :data:`FORCE_LIMIT_N` (UR's default Normal-mode
force limit) is a protective stop in every mode.

*Cost.* Nothing runs while no mode is active and nothing pushes (one attribute test per tick);
the sensor's value is cached by the plant's readings, so a sleeping plant costs nothing.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from rtde_emu.controller.parts import RobotCore
from rtde_emu.geometry import rotvec_of, rotvec_to_rows
from rtde_emu.physics import kinematics as kin
from rtde_emu.state import TICK_S, ZERO6, Vec6

__all__ = ["FORCE_LIMIT_N", "ForceControl"]

FORCE_LIMIT_N = 150.0
"""UR's default tool force limit (Normal mode): beyond it the arm protective-stops."""

FORCE_GAIN = 0.01  # m/s per N of force error in free space (force mode, gain scaling 1)
CONTACT_FORCE_GAIN = 3e-4  # m/s per N once the axis feels a contact (stiff contacts)
TORQUE_GAIN = 0.2  # rad/s per Nm in free space
CONTACT_TORQUE_GAIN = 0.02  # rad/s per Nm in contact
CONTACT_N = (1.0, 1.0, 1.0, 0.05, 0.05, 0.05)  # an axis reading more than this is in contact
CONTACT_HOLD_TICKS = 250  # the contact gain stays for 0.5 s after the last contact
FREEDRIVE_GAIN = 0.005  # m/s per N of hand force
FREEDRIVE_ROT_GAIN = 0.3  # rad/s per Nm
FREEDRIVE_SPEED = (0.25, 0.25, 0.25, 1.0, 1.0, 1.0)  # m/s, rad/s
_DLS = 1e-6  # damping of the least-squares step near singularities

_ZERO6 = np.zeros(6)
_DLS_EYE = _DLS * np.eye(6)
_FREE_GAIN_L = (FORCE_GAIN,) * 3 + (TORQUE_GAIN,) * 3
_CONTACT_GAIN_L = (CONTACT_FORCE_GAIN,) * 3 + (CONTACT_TORQUE_GAIN,) * 3


class _Mode:
    """One active force-like mode: the task frame, its compliant axes and their gains.

    The per-tick state is kept in Python floats (lists), which the tick reads and writes
    without numpy (see ``ForceControl._admittance``)."""

    __slots__ = (
        "kind",
        "frame",
        "sel",
        "wrench",
        "ftype",
        "lim",
        "gain",
        "rot_gain",
        "s",
        "r_off",
        "dp",
        "x_axis",
        "v",
        "contact_until",
        "key",
    )

    def __init__(
        self,
        kind: str,
        frame: np.ndarray,
        selection: Sequence[float],
        wrench: Sequence[float],
        ftype: int,
        limits: Sequence[float],
        gain: float,
        rot_gain: float,
    ) -> None:
        self.kind = kind  # "force" or "freedrive"
        self.frame = frame  # 4x4 task frame (base frame)
        self.sel = [float(v) for v in selection]  # 1.0: compliant (free) axis
        self.wrench = [float(v) for v in wrench]
        self.ftype = ftype
        self.lim = [abs(float(v)) for v in limits]
        self.gain = gain
        self.rot_gain = rot_gain
        self.s: list[float] | None = None  # task-frame position of the compliant axes (type 2)
        self.r_off = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]  # on the program's
        self.dp = [0.0, 0.0, 0.0]  # translation offset (types 1 and 3)
        self.x_axis: np.ndarray | None = None  # type 3: last x axis
        self.v = [0.0] * 6  # task-frame speed of the compliant axes
        self.contact_until = [-1] * 6  # step until which an axis counts as in contact
        self.key: tuple[object, ...] = ()  # force_mode's arguments, to spot a repeated call


class ForceControl:
    """The controller's force/freedrive/torque modes and its flange sensor (module docstring)."""

    def __init__(self, c: RobotCore) -> None:
        self._c = c
        plant = c.plant
        self._has_tool = hasattr(plant, "tool_gravity")
        self._as_at_boot()
        self._fk_memo: tuple[bytes, tuple[float, ...], np.ndarray] | None = None
        self._tcp_memo: tuple[tuple[float, ...], np.ndarray] | None = None
        self._sensor_memo: tuple[object, tuple[object, ...], Vec6] | None = None
        self._push_until: int | None = None
        self._tool_bodies: frozenset[str] = (
            plant.tool_body_names() if hasattr(plant, "tool_body_names") else frozenset()
        )

    def _as_at_boot(self) -> None:
        self.mode: _Mode | None = None
        self.damping = 0.005
        self.gain_scaling = 1.0
        self._zero: Vec6 = ZERO6  # what zero_ftsensor took away
        self._zeroed = False  # zero is not all zeros (a Python flag: checked every tick)
        self._torque: tuple[np.ndarray, bool] | None = None  # commanded for this tick
        self.torque_active = False
        self._q_set: np.ndarray | None = None
        self._q_motion: np.ndarray | None = None

    def reset(self) -> None:
        """As at boot (``emu reset``): position control, default damping and gain scaling, the
        sensor not zeroed, no push."""
        self._as_at_boot()
        if self._push_until is not None or getattr(self._c.plant, "push", None) is not None:
            self.push(None, None)

    @property
    def active(self) -> bool:
        return self.mode is not None or self.torque_active

    @property
    def sets_target(self) -> bool:
        """Force mode or freedrive will set this tick's joint setpoint (:meth:`before_step`):
        a setpoint the motion step sent the plant before it would be replaced unused."""
        c = self._c
        return self.mode is not None and c.modes.can_move and c.slot.interp is not None

    # ------------------------------------------------------------------ boot
    def boot_payload(self) -> tuple[float, tuple[float, float, float]] | None:
        """The simulated tool's mass and centre of gravity (flange frame), for a scene that
        declares no payload: the installation a real robot with this tool would have."""
        if not self._has_tool:
            return None
        plant = self._c.plant
        mass, com, _g, _tcp, fl = plant.tool_gravity()  # type: ignore[attr-defined]
        if mass <= 0.0:
            return None
        cog = fl[:3, :3].T @ (com - fl[:3, 3])
        return float(mass), (float(cog[0]) + 0.0, float(cog[1]) + 0.0, float(cog[2]) + 0.0)

    # ------------------------------------------------------------------ the sensor
    def raw_wrench(self) -> Vec6:
        """The sensor's reading before ``zero_ftsensor`` (base frame, torques about the TCP),
        in floats: the snapshot and the force limit read it every tick."""
        c = self._c
        plant = c.plant
        joints = plant.joint_state()
        memo = self._sensor_memo
        inputs = (c.arm.tcp, c.arm.payload, c.arm.payload_cog)
        if memo is not None and memo[0] is joints and memo[1] == inputs:
            return memo[2]
        if self._has_tool:
            # in floats: this runs every tick, and numpy's cross costs ~10 us a call here
            fx, fy, fz, mx, my, mz = plant.tcp_wrench_floats()  # type: ignore[attr-defined]
            mass, com, (gx, gy, gz), (sx, sy, sz), (r0, r1, r2), o = plant.tool_gravity_floats()  # type: ignore[attr-defined]
            m_decl = float(c.arm.payload)
            frx, fry, frz = mass * gx, mass * gy, mass * gz  # the real tool's weight
            fdx, fdy, fdz = m_decl * gx, m_decl * gy, m_decl * gz  # the declared payload's
            cx, cy, cz = map(float, c.arm.payload_cog)
            tx, ty, tz = map(float, c.arm.tcp[:3])
            # lever arms from the tool's site: the real centre of mass, the declared one
            ax, ay, az = com[0] - sx, com[1] - sy, com[2] - sz
            bx = r0[0] * cx + r0[1] * cy + r0[2] * cz + o[0] - sx
            by = r1[0] * cx + r1[1] * cy + r1[2] * cz + o[1] - sy
            bz = r2[0] * cx + r2[1] * cy + r2[2] * cz + o[2] - sz
            fx, fy, fz = fx + frx - fdx, fy + fry - fdy, fz + frz - fdz
            mx += (ay * frz - az * fry) - (by * fdz - bz * fdy)
            my += (az * frx - ax * frz) - (bz * fdx - bx * fdz)
            mz += (ax * fry - ay * frx) - (bx * fdy - by * fdx)
            # torques about the TCP set_tcp set: + (p_site - p_user) x f
            ux = sx - (r0[0] * tx + r0[1] * ty + r0[2] * tz + o[0])
            uy = sy - (r1[0] * tx + r1[1] * ty + r1[2] * tz + o[1])
            uz = sz - (r2[0] * tx + r2[1] * ty + r2[2] * tz + o[2])
            mx += uy * fz - uz * fy
            my += uz * fx - ux * fz
            mz += ux * fy - uy * fx
        else:
            fx, fy, fz, mx, my, mz = np.array(plant.tcp_wrench(), dtype=float).tolist()
        w: Vec6 = (fx, fy, fz, mx, my, mz)
        self._sensor_memo = (joints, inputs, w)
        return w

    def wrench(self) -> Vec6:
        """What ``actual_TCP_force`` reports: the sensor's reading after ``zero_ftsensor``."""
        w = self.raw_wrench()
        if self._zeroed:
            z0, z1, z2, z3, z4, z5 = self._zero
            return (w[0] - z0, w[1] - z1, w[2] - z2, w[3] - z3, w[4] - z4, w[5] - z5)
        return w

    def zero_sensor(self) -> None:
        self._zero = self.raw_wrench()
        self._zeroed = any(self._zero)

    def external_joint_torques(self, base: np.ndarray) -> np.ndarray:
        """``get_joint_torques()``: the contacts' joint torques (``base``) plus the push and
        the payload error, which a real arm's torque model sees the same way."""
        if not self._has_tool:
            return base
        c = self._c
        plant = c.plant
        _t, jac = self._flange_at_tcp()
        contacts = np.array(plant.tcp_wrench(), dtype=float)
        push = getattr(plant, "push", None)
        if push is not None:
            contacts -= plant.to_base(push)  # type: ignore[attr-defined]
        _m, _com, _g, p_site, fl = plant.tool_gravity()  # type: ignore[attr-defined]
        p_user = fl[:3, :3] @ np.asarray(c.arm.tcp[:3], dtype=float) + fl[:3, 3]
        contacts[3:] += np.cross(p_site - p_user, contacts[:3])
        return base + jac.T @ (np.array(self.raw_wrench()) - contacts)

    # ------------------------------------------------------------------ commands (script)
    def force_mode(
        self,
        frame: Sequence[float],
        selection: Sequence[int],
        wrench: Sequence[float],
        ftype: int,
        limits: Sequence[float],
    ) -> None:
        key = (tuple(frame), tuple(selection), tuple(wrench), ftype, tuple(limits))
        m = self.mode
        if m is not None and m.kind == "force":
            if key == m.key:
                return  # the same call again (drivers repeat it every cycle)
            # a changed call: keep the integrators
            sel = [1.0 if int(v) else 0.0 for v in selection]
            m.frame = kin.pose_to_matrix([float(v) for v in frame])
            m.wrench = [float(v) for v in wrench]
            m.lim = [abs(float(v)) for v in limits]
            m.ftype = ftype
            if sel != m.sel:
                m.sel = sel
                m.s = None
            m.key = key
            return
        self.mode = _Mode(
            "force",
            kin.pose_to_matrix([float(v) for v in frame]),
            [1.0 if int(v) else 0.0 for v in selection],
            wrench,
            int(ftype),
            limits,
            FORCE_GAIN,
            TORQUE_GAIN,
        )
        self.mode.key = key

    def end_force_mode(self) -> None:
        if self.mode is not None and self.mode.kind == "force":
            self._end()

    def freedrive(self, enable: bool, free_axes: Sequence[int], feature: Sequence[float]) -> None:
        if not enable:
            if self.mode is not None and self.mode.kind == "freedrive":
                self._end()
            return
        self.mode = _Mode(
            "freedrive",
            kin.pose_to_matrix([float(v) for v in feature]),
            [1.0 if int(v) else 0.0 for v in free_axes],
            (0.0,) * 6,
            2,
            FREEDRIVE_SPEED,
            FREEDRIVE_GAIN,
            FREEDRIVE_ROT_GAIN,
        )

    def teach(self, enable: bool) -> None:
        self.freedrive(enable, [1] * 6, [0.0] * 6)

    def direct_torque(self, tau: Sequence[float], friction_comp: bool) -> None:
        self._torque = (np.asarray(tau, dtype=float), bool(friction_comp))

    def push(self, wrench: Sequence[float] | None, seconds: float | None) -> None:
        """The external push (fault injection): a wrench at the TCP, for ``seconds`` or until
        replaced; zeros or None take it away."""
        plant = self._c.plant
        if not hasattr(plant, "set_push"):
            raise ValueError("this plant cannot be pushed (no MuJoCo scene)")
        if wrench is None or not any(wrench):
            plant.set_push(None)
            self._push_until = None
            return
        plant.set_push(list(wrench))
        self._push_until = (
            None if seconds is None else self._c.step_count + max(1, round(seconds / TICK_S))
        )

    # ------------------------------------------------------------------ the tick
    def before_step(self) -> None:
        """After the motion step, before the physics: the setpoint of the active mode."""
        if self.mode is None and self._torque is None and not self.torque_active:
            return
        c = self._c
        if not c.modes.can_move or c.slot.interp is None:
            self._end()
            self._torque = None
            self.torque_active = False
            return
        if self._torque is not None:
            tau, friction = self._torque
            self._torque = None
            self.torque_active = True
            c.arm.motion = None
            c.plant.set_joint_torque(tau, friction_comp=friction)  # type: ignore[attr-defined]
            return
        if self.torque_active:
            # no command this cycle: back in position control, holding where the arm is
            self.torque_active = False
        if self.mode is not None:
            c.plant.seek_contact()  # contact is the task: the plant steps it in full
            self._admittance(self.mode)

    def after_step(self) -> str | None:
        """After the physics: a protective stop reason, or None."""
        c = self._c
        if self._push_until is not None and c.step_count + 1 >= self._push_until:
            self.push(None, None)
        if self.torque_active:
            q, qd, _tau = c.plant.joint_state()
            c.arm.target_q = np.array(q)
            c.arm.target_qd = _ZERO6
            c.arm.target_qdd = _ZERO6
            model = c.model
            for i in range(6):
                if abs(qd[i]) > model.qd_max[i]:
                    return (
                        f"Protective stop: joint {i} speed {abs(qd[i]):.2f} rad/s beyond its "
                        f"limit {model.qd_max[i]:.2f} rad/s in torque control"
                    )
                if not model.q_min[i] <= q[i] <= model.q_max[i] and not (
                    i == 5 and model.wrist3_unlimited  # the UR3e's wrist 3 turns without end
                ):
                    return f"Protective stop: joint {i} position limit in torque control"
        if not c.modes.can_move:
            return None
        w = self.wrench()
        f = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        if f > FORCE_LIMIT_N:
            return f"Protective stop: tool force limit exceeded ({f:.0f} N > {FORCE_LIMIT_N:.0f} N)"
        return None

    def tolerated(self, pairs: Sequence[tuple[str, str]]) -> tuple[tuple[str, str], ...]:
        """Contacts that are part of the task in the active mode (the tool's)."""
        if not self.active or not pairs:
            return ()
        tool = self._tool_bodies
        return tuple(p for p in pairs if p[0] in tool)

    # ------------------------------------------------------------------ internals
    def _end(self) -> None:
        self.mode = None
        self._q_set = None
        self._q_motion = None
        c = self._c
        c.arm.target_qd = _ZERO6
        c.arm.target_qdd = _ZERO6

    def _flange(self) -> tuple[np.ndarray, np.ndarray]:
        c = self._c
        frame = getattr(c.plant, "flange_frame", None)
        if frame is not None:
            return frame()
        q = c.plant.joint_positions()
        return kin.fk_flange(c.model, q), kin.jacobian(c.model, q)

    def _flange_at_tcp(self) -> tuple[np.ndarray, np.ndarray]:
        """Actual TCP pose and the TCP point's Jacobian (base frame)."""
        t_fl, jac = self._flange()
        tcp = self._c.arm.tcp
        if not any(tcp):
            return t_fl, jac
        memo = self._tcp_memo
        if memo is None or memo[0] != tcp:
            memo = self._tcp_memo = (tcp, kin.pose_to_matrix(tcp))
        t = t_fl @ memo[1]
        lx, ly, lz = (t[:3, 3] - t_fl[:3, 3]).tolist()
        j = jac.copy()
        # the TCP point's linear velocity: v_flange + w x lever, i.e. j_lin -= skew(lever) @ j_rot
        j[:3] -= np.array(((0.0, -lz, ly), (lz, 0.0, -lx), (-ly, lx, 0.0))) @ jac[3:]
        return t, j

    def _motion_pose(self, q: np.ndarray) -> np.ndarray:
        c = self._c
        key = q.tobytes()
        memo = self._fk_memo
        if memo is not None and memo[0] == key and memo[1] == c.arm.tcp:
            return memo[2]
        t = kin.fk_flange(c.model, q) @ kin.pose_to_matrix(c.arm.tcp)
        self._fk_memo = (key, c.arm.tcp, t)
        return t

    def _task_rotation(self, m: _Mode, t_act: np.ndarray) -> np.ndarray:
        r = m.frame[:3, :3]
        if m.ftype == 2:
            return r
        z = r[:, 2]
        if m.ftype == 1:
            y = m.frame[:3, 3] - t_act[:3, 3]
        else:
            v = np.asarray(self._c.snapshot().actual_TCP_speed[:3], dtype=float)
            x = v - z * float(z @ v)
            if float(np.linalg.norm(x)) > 1e-4:
                m.x_axis = x / float(np.linalg.norm(x))
            x = m.x_axis if m.x_axis is not None else r[:, 0]
            return np.column_stack((x, np.cross(z, x), z))
        n = float(np.linalg.norm(y))
        if n < 1e-6:
            return r
        y = y / n
        x = np.cross(y, z)
        if float(np.linalg.norm(x)) < 1e-6:
            x = r[:, 0] - y * float(y @ r[:, 0])
        x = x / float(np.linalg.norm(x))
        return np.column_stack((x, y, np.cross(x, y)))

    def _admittance(self, m: _Mode) -> None:
        # In Python floats on 3- and 6-lists (numpy costs ~1 us a call on vectors this small,
        # and this runs every tick of a mode), one loop per quantity rather than a list per
        # intermediate; numpy only for the 6x6 least-squares step.
        c = self._c
        plant = c.plant
        q_target = c.arm.target_q
        if self._q_set is None or q_target is not self._q_set:
            self._q_motion = np.array(q_target)  # the program's motion moved (or we start)
        assert self._q_motion is not None
        t_m = self._motion_pose(self._q_motion).tolist()
        t_a_np, jac = self._flange_at_tcp()
        t_a = t_a_np.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._task_rotation(m, t_a_np).tolist()
        rt = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
        w0, w1, w2, w3, w4, w5 = self.wrench()
        # the measurement in the task frame: rt.T @ force, rt.T @ torque
        meas = (
            r00 * w0 + r10 * w1 + r20 * w2,
            r01 * w0 + r11 * w1 + r21 * w2,
            r02 * w0 + r12 * w1 + r22 * w2,
            r00 * w3 + r10 * w4 + r20 * w5,
            r01 * w3 + r11 * w4 + r21 * w5,
            r02 * w3 + r12 * w4 + r22 * w5,
        )
        sel, cmd, lim, v_old = m.sel, m.wrench, m.lim, m.v
        # free space: a fast approach; an axis that feels a contact: the gain the contact's
        # stiffness allows (a stable force loop), for a while after the contact too
        step = c.step_count
        force = m.kind == "force"
        until = m.contact_until
        scaling = self.gain_scaling
        alpha = 0.3 + 0.7 * self.damping
        v_des = [0.0] * 6
        for i in range(6):
            mi = meas[i]
            if force:
                if abs(mi) > CONTACT_N[i]:
                    until[i] = step + CONTACT_HOLD_TICKS
                gain = _CONTACT_GAIN_L[i] if until[i] >= step else _FREE_GAIN_L[i]
            else:
                gain = m.gain if i < 3 else m.rot_gain
            v = min(max(gain * scaling * ((cmd[i] + mi) * sel[i]), -lim[i]), lim[i])
            # damping: a compliant axis speeds up at once, and slows down at the damping's rate
            if abs(v) < abs(v_old[i]):
                v = v_old[i] + alpha * (v - v_old[i])
            v_des[i] = v
        m.v = v_des
        dt = TICK_S
        # translation
        pmx, pmy, pmz = t_m[0][3], t_m[1][3], t_m[2][3]
        pax, pay, paz = t_a[0][3], t_a[1][3], t_a[2][3]
        if m.ftype == 2:
            if m.s is None:
                m.s = [
                    r00 * pax + r10 * pay + r20 * paz,
                    r01 * pax + r11 * pay + r21 * paz,
                    r02 * pax + r12 * pay + r22 * paz,
                ]
            s_task = m.s
            s_task[0] += v_des[0] * dt
            s_task[1] += v_des[1] * dt
            s_task[2] += v_des[2] * dt
            o0 = sel[0] * (s_task[0] - (r00 * pmx + r10 * pmy + r20 * pmz))
            o1 = sel[1] * (s_task[1] - (r01 * pmx + r11 * pmy + r21 * pmz))
            o2 = sel[2] * (s_task[2] - (r02 * pmx + r12 * pmy + r22 * pmz))
            pdx = pmx + r00 * o0 + r01 * o1 + r02 * o2
            pdy = pmy + r10 * o0 + r11 * o1 + r12 * o2
            pdz = pmz + r20 * o0 + r21 * o1 + r22 * o2
        else:
            dp = m.dp
            dp[0] += (r00 * v_des[0] + r01 * v_des[1] + r02 * v_des[2]) * dt
            dp[1] += (r10 * v_des[0] + r11 * v_des[1] + r12 * v_des[2]) * dt
            dp[2] += (r20 * v_des[0] + r21 * v_des[1] + r22 * v_des[2]) * dt
            pdx, pdy, pdz = pmx + dp[0], pmy + dp[1], pmz + dp[2]
        # rotation
        if sel[3] or sel[4] or sel[5]:
            w_step = [(rt[k][0] * v_des[3] + rt[k][1] * v_des[4] + rt[k][2] * v_des[5]) * dt
                      for k in range(3)]  # fmt: skip
            m.r_off = _mat3(rotvec_to_rows(w_step), m.r_off)
        r_des = _mat3(m.r_off, t_m)
        # deviation of the non-compliant axes (actual vs. what the program set)
        d_pos = (pax - pdx, pay - pdy, paz - pdz)
        # r_des @ r_a.T
        ra0, ra1, ra2 = t_a[0], t_a[1], t_a[2]
        rd0, rd1, rd2 = r_des
        rot_err = rotvec_of(
            rd0[0] * ra0[0] + rd0[1] * ra0[1] + rd0[2] * ra0[2],
            rd0[0] * ra1[0] + rd0[1] * ra1[1] + rd0[2] * ra1[2],
            rd0[0] * ra2[0] + rd0[1] * ra2[1] + rd0[2] * ra2[2],
            rd1[0] * ra0[0] + rd1[1] * ra0[1] + rd1[2] * ra0[2],
            rd1[0] * ra1[0] + rd1[1] * ra1[1] + rd1[2] * ra1[2],
            rd1[0] * ra2[0] + rd1[1] * ra2[1] + rd1[2] * ra2[2],
            rd2[0] * ra0[0] + rd2[1] * ra0[1] + rd2[2] * ra0[2],
            rd2[0] * ra1[0] + rd2[1] * ra1[1] + rd2[2] * ra1[2],
            rd2[0] * ra2[0] + rd2[1] * ra2[1] + rd2[2] * ra2[2],
        )
        for i in range(6):
            if not sel[i] and lim[i] > 0.0:
                vec = d_pos if i < 3 else rot_err
                k = i % 3
                d = abs(rt[0][k] * vec[0] + rt[1][k] * vec[1] + rt[2][k] * vec[2])
                if d > lim[i]:
                    axis = ["x", "y", "z", "rx", "ry", "rz"][i]
                    reason = (
                        f"Protective stop: force mode deviation on the non-compliant axis {axis} "
                        f"({d:.4f} > {lim[i]:.4f})"
                    )
                    c.later(functools.partial(c.enter_protective_stop, reason))
                    break
        e = np.array((-d_pos[0], -d_pos[1], -d_pos[2], *rot_err))
        q_act = plant.joint_positions()
        try:
            dq = jac.T @ np.linalg.solve(jac @ jac.T + _DLS_EYE, e)
        except np.linalg.LinAlgError:
            dq = np.linalg.lstsq(jac, e, rcond=None)[0]
        q_set = q_act + dq
        prev = self._q_set if self._q_set is not None else q_set
        qd = (q_set - prev) / dt
        plant.set_joint_target(q_set, qd, _ZERO6)
        self._q_set = q_set
        c.arm.target_q = q_set
        c.arm.target_qd = qd


def _mat3(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]]) -> list[list[float]]:
    """3x3 product ``a @ b`` in floats."""
    return [
        [a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3)]
        for i in range(3)
    ]
