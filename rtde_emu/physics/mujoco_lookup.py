"""What the MuJoCo plant looks up in a compiled scene at load (physics/mujoco_plant.py).

The names the plant needs resolved to indices (joints, their actuators, sites), the scene's
``<custom><numeric>`` defaults, the geoms' classes for collision reporting and the tool's
geoms, and the check that the physics timestep divides the controller tick. Nothing here
runs in a tick; the geom class constants are compared by the plant's collision reading.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from rtde_emu.physics.plant import FINGER_JOINT_NAMES, PhysicsError

# geom classes for collision reporting; robot classes compare >= _ROBOT
_ENVIRONMENT, _OBJECT, _ROBOT, _FINGER = 0, 1, 2, 3


def _substeps(tick_s: float, timestep: float) -> int:
    if not (timestep > 0.0 and math.isfinite(timestep)):
        raise PhysicsError(f"bad physics timestep {timestep!r}")
    ratio = tick_s / timestep
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise PhysicsError(
            f"physics timestep {timestep} s does not divide the {tick_s} s controller tick "
            f"into a whole number of steps ({ratio:.6g})"
        )
    return int(n)


def _joint(model: mujoco.MjModel, name: str, what: str) -> int:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        raise PhysicsError(f"the scene has no joint {name!r}")
    return int(model.jnt_qposadr[jid] if what == "qpos" else model.jnt_dofadr[jid])


def _actuator_of(model: mujoco.MjModel, joint_name: str) -> int:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint_name)
    for a in range(model.nu):
        if (
            model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == jid
        ):
            return a
    raise PhysicsError(f"the scene has no actuator on joint {joint_name!r}")


def _site(model: mujoco.MjModel, name: str) -> int:
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid < 0:
        raise PhysicsError(f"the scene has no site {name!r}")
    return int(sid)


def _custom_numeric(model: mujoco.MjModel, name: str, size: int) -> tuple[float, ...] | None:
    """A scene's ``<custom><numeric name=... data=.../>`` of ``size`` values, or None."""
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if nid < 0:
        return None
    adr, n = int(model.numeric_adr[nid]), int(model.numeric_size[nid])
    if n != size:
        raise PhysicsError(f"scene numeric {name!r} needs {size} values, has {n}")
    values = tuple(float(v) for v in model.numeric_data[adr : adr + n])
    if not all(math.isfinite(v) for v in values):
        raise PhysicsError(f"scene numeric {name!r} is not finite")
    return values


def _has_site(model: mujoco.MjModel, name: str) -> bool:
    return bool(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name) >= 0)


def _tool_geoms(model: mujoco.MjModel, tool0_site: int) -> list[bool]:
    """Per geom: does it belong to the tool (the bodies beyond the flange's body)?"""
    flange_body = int(model.site_bodyid[tool0_site])
    out: list[bool] = []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        on_tool = False
        while b > 0 and not on_tool:
            parent = int(model.body_parentid[b])
            on_tool = parent == flange_body
            b = parent
        out.append(on_tool)
    return out


def _classify_geoms(
    model: mujoco.MjModel, tool0_site: int, finger_joints: Sequence[str] = FINGER_JOINT_NAMES
) -> tuple[list[int], list[str]]:
    """Per geom: environment / free object / robot / finger, and its body's name.

    Another arm of a cell is environment for this one: touching it is a collision."""
    robot_root = int(model.body_rootid[model.site_bodyid[tool0_site]])
    finger_bodies = {
        int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)])
        for n in finger_joints
    }
    free_roots = {
        int(model.jnt_bodyid[j])
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
    }
    classes: list[int] = []
    names: list[str] = []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        root = int(model.body_rootid[b])
        if root == robot_root:
            classes.append(_FINGER if b in finger_bodies else _ROBOT)
        elif root in free_roots:
            classes.append(_OBJECT)
        else:
            classes.append(_ENVIRONMENT)
        names.append(model.body(b).name or "world")
    return classes, names


def _index(indices: list[int]) -> slice | NDArray[np.intp]:
    """A slice when the indices are consecutive (cheap views), else an index array."""
    if indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices, dtype=np.intp)
