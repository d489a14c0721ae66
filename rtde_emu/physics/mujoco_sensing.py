"""The MuJoCo plant's readings of its tool: poses in the base frame and the force sensing.

:class:`ToolSensing` is the base class of the MuJoCo plant (through
:class:`rtde_emu.physics.mujoco_readings.PlantReadings`, its joint and gripper readings, to
:class:`rtde_emu.physics.mujoco_plant.MujocoPlant`) and holds its readings of the tool (the
bodies beyond the flange): the pose of a site (``tool0``, ``tcp``) in the base frame, the
contact wrench the world exerts on the tool plus the push (:meth:`~ToolSensing.tcp_wrench`,
what the flange sensor measures), the tool's mass,
centre of mass and frames for the flange sensor's payload model
(:meth:`~ToolSensing.tool_gravity`, :meth:`~ToolSensing.tool_gravity_floats`), and the
flange's pose and Jacobian (:meth:`~ToolSensing.flange_frame`). The cached readings are
computed once per stepped tick (the plant's cache, keyed by its tick generation). The plant
sets every attribute declared below (its ``__init__`` and ``reset``); these methods only read
them.
"""

from __future__ import annotations

from typing import cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from rtde_emu.physics.mujoco_lookup import _site
from rtde_emu.state import ZERO6, Vec6

__all__ = ["ToolGravity", "ToolSensing", "Vector"]

Vector = NDArray[np.float64]
Floats3 = list[float]
# the flange sensor's inputs in floats (MujocoPlant.tool_gravity_floats)
ToolGravity = tuple[float, Floats3, Floats3, Floats3, tuple[Floats3, Floats3, Floats3], Floats3]


class ToolSensing:
    """The tool's readings of a :class:`~rtde_emu.physics.mujoco_plant.MujocoPlant`."""

    # set by MujocoPlant (see its __init__ and reset)
    _m: mujoco.MjModel
    _d: mujoco.MjData
    _av: slice | NDArray[np.intp]
    _site_base: int
    _site_tool0: int
    _site_tcp: int
    _geom_body_name: list[str]
    _tool_geom: list[bool]
    _tool_roots: list[int]
    _tool_mass: float
    _tool_weights: Vector
    _force6: Vector
    _push: Vector | None
    _jp: Vector
    _jr: Vector
    _base_is_world: bool
    _generation: int
    _cache: dict[str, tuple[int, object]]
    # views made once: the one tool root's centre of mass (None: several roots), tool0's
    # rotation, the tcp's and tool0's positions, the gravity vector
    _tool_views: tuple[Vector | None, Vector, Vector, Vector, Vector]

    # ------------------------------------------------------------------ readings
    def flange_pose(self) -> Vector:
        return self.site_pose("tool0")

    def site_pose(self, name: str) -> Vector:
        """4x4 transform of the named site (``tool0``, ``tcp`` ...) in the base frame.

        Of the joints as they are now: a step computes site poses before it integrates.
        """
        d = self._d
        mujoco.mj_kinematics(self._m, d)
        sid = self._site_tool0 if name == "tool0" else _site(self._m, name)
        t = np.eye(4)
        t[:3, :3] = d.site_xmat[sid].reshape(3, 3)
        t[:3, 3] = d.site_xpos[sid]
        return self._base_inverse() @ t

    def tcp_wrench(self) -> Vector:
        """Contact wrench the world exerts on the Hand-E (see :meth:`Plant.tcp_wrench`).

        Sums ``mj_contactForce`` over the contacts between a Hand-E geom and anything else;
        a contact normal points from geom 1 to geom 2, so the force on geom 2 is ``+f``.
        """
        hit = self._cache.get("wrench")
        if hit is not None and hit[0] == self._generation:
            return np.array(hit[1])
        wrench = self._tcp_wrench()
        self._cache["wrench"] = (self._generation, wrench.copy())
        return wrench

    def tcp_wrench_floats(self) -> Vec6:
        """:meth:`tcp_wrench` as six floats, for the flange sensor's model, which runs every
        tick: no contact and no push (an arm in free space) is zero without a look at the
        contacts."""
        hit = self._cache.get("wrench_f")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        if self._push is None and self._d.ncon == 0:
            value: Vec6 = ZERO6
        else:
            w0, w1, w2, w3, w4, w5 = self.tcp_wrench().tolist()
            value = (w0, w1, w2, w3, w4, w5)
        self._cache["wrench_f"] = (self._generation, value)
        return value

    def _tcp_wrench(self) -> Vector:
        m, d = self._m, self._d
        out = np.zeros(6)
        pushed = self._push is not None
        if pushed:
            out += cast(Vector, self._push)
        ncon = d.ncon
        tool = self._tool_geom
        contact = d.contact
        pairs = contact.geom[:ncon].tolist() if ncon else []
        rows = [i for i, (g1, g2) in enumerate(pairs) if tool[g1] != tool[g2]]
        if not rows:
            # no contact between the tool and anything else: the push only (zero in any frame)
            return self.to_base(out) if pushed else out
        # the tool's contacts: one mj_contactForce each, the rest in floats (a numpy call on
        # these few-row arrays costs more than the arithmetic; this runs every tick of a press)
        tcx, tcy, tcz = self._tool_views[2].tolist()
        frames = contact.frame[:ncon].tolist()  # per contact: normal, tangent 1, tangent 2
        points = contact.pos[:ncon].tolist()
        f = self._force6
        fx_s = fy_s = fz_s = mx_s = my_s = mz_s = 0.0
        for i in rows:
            mujoco.mj_contactForce(m, d, i, f)
            f0, f1, f2, f3, f4, f5 = f.tolist()
            sign = 1.0 if tool[pairs[i][1]] else -1.0  # the force on geom 2 is +f
            n0, n1, n2, u0, u1, u2, w0, w1, w2 = frames[i]
            fx = sign * (f0 * n0 + f1 * u0 + f2 * w0)
            fy = sign * (f0 * n1 + f1 * u1 + f2 * w1)
            fz = sign * (f0 * n2 + f1 * u2 + f2 * w2)
            px, py, pz = points[i]
            rx, ry, rz = px - tcx, py - tcy, pz - tcz  # lever arm from the TCP
            fx_s += fx
            fy_s += fy
            fz_s += fz
            mx_s += sign * (f3 * n0 + f4 * u0 + f5 * w0) + ry * fz - rz * fy
            my_s += sign * (f3 * n1 + f4 * u1 + f5 * w1) + rz * fx - rx * fz
            mz_s += sign * (f3 * n2 + f4 * u2 + f5 * w2) + rx * fy - ry * fx
        out += (fx_s, fy_s, fz_s, mx_s, my_s, mz_s)
        return self.to_base(out)

    def to_base(self, w: Vector) -> Vector:
        """A wrench ``(F, T)`` in the world frame (as :attr:`push` holds it) in the base frame."""
        if self._base_is_world:
            return w.copy()
        r = self._d.site_xmat[self._site_base].reshape(3, 3)  # world -> base: r.T
        return np.concatenate((r.T @ w[:3], r.T @ w[3:]))

    def tool_gravity(self) -> tuple[float, Vector, Vector, Vector, Vector]:
        """The simulated tool (bodies beyond the flange) for the flange sensor's payload model:
        ``(mass kg, centre of mass, gravity vector, site tcp, 4x4 pose of tool0)``, base frame,
        as of the last step (no kinematics recomputed)."""
        hit = self._cache.get("tool")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        d, s = self._d, self._site_base
        if self._base_is_world:
            mass = self._tool_mass
            if mass > 0.0:
                com = self._tool_weights @ d.subtree_com[self._tool_roots]
            else:
                com = np.zeros(3)
            fl = np.eye(4)
            fl[:3, :3] = d.site_xmat[self._site_tool0].reshape(3, 3)
            fl[:3, 3] = d.site_xpos[self._site_tool0]
            value = (mass, com, self._m.opt.gravity.copy(), d.site_xpos[self._site_tcp].copy(), fl)
            self._cache["tool"] = (self._generation, value)
            return value
        rt, o = d.site_xmat[s].reshape(3, 3).T, d.site_xpos[s]
        mass = self._tool_mass
        com = (
            rt @ (self._tool_weights @ d.subtree_com[self._tool_roots] - o)
            if mass > 0.0
            else np.zeros(3)
        )
        fl = np.eye(4)
        fl[:3, :3] = rt @ d.site_xmat[self._site_tool0].reshape(3, 3)
        fl[:3, 3] = rt @ (d.site_xpos[self._site_tool0] - o)
        value = (mass, com, rt @ self._m.opt.gravity, rt @ (d.site_xpos[self._site_tcp] - o), fl)
        self._cache["tool"] = (self._generation, value)
        return value

    def tool_gravity_floats(self) -> ToolGravity:
        """:meth:`tool_gravity` in Python floats, for the flange sensor's model, which runs
        every tick: ``(mass, com, gravity, site tcp, rotation rows of tool0, origin of
        tool0)``. With the base at the world's origin (the usual mounting) it is read straight
        from MuJoCo's arrays, about 3 us against the arrays' 26 us on this machine."""
        hit = self._cache.get("tool_f")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        if self._base_is_world:
            root_com, rot_tool0, pos_tcp, pos_tool0, gravity = self._tool_views
            mass = self._tool_mass
            if mass <= 0.0:
                com = [0.0, 0.0, 0.0]
            elif root_com is not None:
                com = root_com.tolist()
            else:
                com = (self._tool_weights @ self._d.subtree_com[self._tool_roots]).tolist()
            r = rot_tool0.tolist()
            rows = (r[0:3], r[3:6], r[6:9])
            value = (
                mass, com, gravity.tolist(), pos_tcp.tolist(), rows, pos_tool0.tolist(),
            )  # fmt: skip
        else:
            mass, com_a, g_a, site_a, fl = self.tool_gravity()
            value = (
                mass, com_a.tolist(), g_a.tolist(), site_a.tolist(),
                tuple(fl[:3, :3].tolist()), fl[:3, 3].tolist(),
            )  # fmt: skip
        self._cache["tool_f"] = (self._generation, value)
        return value

    def tool_body_names(self) -> frozenset[str]:
        """Names of the bodies beyond the flange (the tool): what the flange sensor weighs."""
        names = self._geom_body_name
        return frozenset(names[g] for g in range(self._m.ngeom) if self._tool_geom[g])

    def flange_frame(self) -> tuple[Vector, Vector]:
        """``(4x4 pose of tool0 in the base frame, 6x6 Jacobian of the tool0 origin)`` at the
        joints of the last step, from MuJoCo's own kinematics (no FK in Python)."""
        hit = self._cache.get("frame")
        if hit is not None and hit[0] == self._generation:
            return hit[1]  # type: ignore[return-value]
        m, d = self._m, self._d
        sid = self._site_tool0
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jp, jr = self._jp, self._jr
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        b = self._site_base
        t = np.eye(4)
        if self._base_is_world:
            t[:3, :3] = d.site_xmat[sid].reshape(3, 3)
            t[:3, 3] = d.site_xpos[sid]
            jac = np.empty((6, 6))
            jac[:3] = jp[:, self._av]
            jac[3:] = jr[:, self._av]
        else:
            rt = d.site_xmat[b].reshape(3, 3).T  # world -> base
            t[:3, :3] = rt @ d.site_xmat[sid].reshape(3, 3)
            t[:3, 3] = rt @ (d.site_xpos[sid] - d.site_xpos[b])
            jac = np.vstack((rt @ jp[:, self._av], rt @ jr[:, self._av]))
        value = (t, jac)
        self._cache["frame"] = (self._generation, value)
        return value

    # ------------------------------------------------------------------ internals
    def _base_inverse(self) -> Vector:
        d, s = self._d, self._site_base
        r = d.site_xmat[s].reshape(3, 3)
        inv = np.eye(4)
        inv[:3, :3] = r.T
        inv[:3, 3] = -r.T @ d.site_xpos[s]
        return inv
