"""What port 4242 needs from the robot, apart from the HTTP service that serves it.

:class:`RobotSource` is the question set (``qpos``, ``world``, ``live``, ``clients``);
:class:`HubSource` answers it from the robot in this process. The emulator answers its HTTP
process (server/http_process.py) through a :class:`HubSource` and so needs neither aiohttp
nor the service (server/http.py) itself: they are imported in the HTTP process only, which
keeps them out of the emulator's start-up. The other way round, the HTTP process imports this
module but not the robot's (the hub, the controller, the state: types only here), which keeps
them out of that process's start-up (0.3 s of CPU while the robot itself is starting).
"""

from __future__ import annotations

import asyncio
import math
from typing import TYPE_CHECKING, Any

from rtde_emu.physics.robots import UR3E, RobotModel

if TYPE_CHECKING:
    from rtde_emu.controller.world import WorldSnapshot
    from rtde_emu.server.base import CellMember, Hub
    from rtde_emu.state import RobotState

CAMERA_PORT = 4242
FRAME_TIMEOUT_S = 10.0


class RobotSource:
    """What port 4242 needs from the robot, asked with ``await`` (see :class:`HubSource`).

    ``qpos()``: the last tick's simulation state (float64 bytes; None without a MuJoCo scene).
    ``world()``: the ``/world`` JSON without its ``camera`` part. ``live()``: one live view
    sample. ``clients()``: the robot's TCP clients as ``{"interface", "peer"}`` dicts.
    """

    async def qpos(self) -> bytes | None:
        raise NotImplementedError

    async def world(self) -> dict[str, Any]:
        raise NotImplementedError

    async def live(self) -> dict[str, Any]:
        raise NotImplementedError

    async def clients(self) -> list[dict[str, str]]:
        raise NotImplementedError


class HubSource(RobotSource):
    """The robot of ``hub`` itself, in this process: the emulator's side of the HTTP bridge
    (server/http_process.py), and the HTTP service's tests."""

    def __init__(self, hub: Hub) -> None:
        self.hub = hub

    async def qpos(self) -> bytes | None:
        # the last tick's qpos (the snapshot holds it): no round trip through the tick thread
        raw = self.hub.controller.snapshot().raw
        return None if raw is None else raw.qpos

    async def world(self) -> dict[str, Any]:
        fut = self.hub.controller.world_snapshot()
        snap = await asyncio.wait_for(asyncio.wrap_future(fut), FRAME_TIMEOUT_S)
        out = world_json(
            self.hub.controller.snapshot(), snap, await self.clients(), self.hub.controller.model
        )
        if self.hub.cell is not None:
            out["cell"] = cell_json(self.hub.cell)
        return out

    async def live(self) -> dict[str, Any]:
        return live_sample(self.hub.controller.snapshot(), self.hub.controller.model)

    async def clients(self) -> list[dict[str, str]]:
        """The robot's TCP clients (HTTP requests are not clients of the robot)."""
        return sorted(
            ({"interface": c.name, "peer": c.peer} for c in list(self.hub.connections)),
            key=lambda c: (c["interface"], c["peer"]),
        )


def arm_json(model: RobotModel) -> dict[str, Any]:
    """``/world``'s ``arm``: which UR arm this is (physics/robots.py)."""
    return {
        "name": model.name,
        "key": model.key,
        "series": model.series,
        "reach_m": model.reach_m,
        "payload_kg": model.payload_kg,
        "dashboard_model": model.dashboard_model,
    }


def cell_json(members: list[CellMember]) -> list[dict[str, Any]]:
    """``/world``'s ``cell``: every arm of the cell, its address, base pose and state."""
    out = []
    for m in members:
        s = m.controller.snapshot()
        out.append({
            "name": m.name,
            "host": m.host,
            "arm": arm_json(m.controller.model),
            "base": {"position": list(m.pos), "yaw_deg": round(math.degrees(m.yaw), 6)},
            "robot_mode": s.robot_mode.name,
            "safety_mode": s.safety_mode.name,
            "actual_q": list(s.actual_q),
        })  # fmt: skip
    return out


def world_json(
    s: RobotState,
    snap: WorldSnapshot,
    clients: list[dict[str, str]],
    model: RobotModel = UR3E,
) -> dict[str, Any]:
    """``/world``: the arm, the robot's state, the free objects' poses and the clients (no
    camera part)."""
    g = s.gripper
    return {
        "step": snap.step,
        "time_s": snap.step * 0.002,
        "arm": arm_json(model),
        "robot": {
            "robot_mode": s.robot_mode.name,
            "safety_mode": s.safety_mode.name,
            "runtime_state": s.runtime_state.name,
            "program": s.program_name,
            "program_line": s.script_control_line,
            "actual_q": list(s.actual_q),
            "actual_qd": list(s.actual_qd),
            "actual_TCP_pose": list(s.actual_TCP_pose),
            "actual_TCP_speed": list(s.actual_TCP_speed),
            "actual_TCP_force": list(s.actual_TCP_force),
            "tcp_offset": list(s.tcp_offset),
            "remote_control": s.remote_control,
            "gripper": {"act": g.act, "sta": g.sta, "obj": g.obj, "pos": g.pos, "pre": g.pre},
        },
        "objects": {
            name: {"position": list(p[:3]), "quaternion": list(p[3:])}
            for name, p in sorted(snap.objects.items())
        },
        "clients": clients,
    }


def live_sample(s: RobotState, model: RobotModel = UR3E) -> dict[str, Any]:
    """One live view sample: what the page plots and shows (rounded: it is for the eye)."""
    v = s.actual_TCP_speed
    return {
        "t": round(s.step * 0.002, 3),
        "arm": model.name,
        "q": [round(x, 5) for x in s.actual_q],
        "qd": [round(x, 4) for x in s.actual_qd],
        "tcp": [round(x, 5) for x in s.actual_TCP_pose],
        "v": round(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), 4),
        "mode": s.robot_mode.name,
        "safety": s.safety_mode.name,
        "runtime": s.runtime_state.name,
        "program": s.program_name,
        "line": s.script_control_line,
        "remote": s.remote_control,
        "gripper": s.gripper.pos,
    }
