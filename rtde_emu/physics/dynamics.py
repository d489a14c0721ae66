"""Arm dynamics for the URScript dynamics builtins, answered from the plant.

Theory of operation
-------------------
``get_mass_matrix``, ``get_coriolis_and_centrifugal_torques`` and ``get_joint_torques`` ask
about the arm's rigid-body model. The controller layer must not touch MuJoCo, so this module
is the one place that does:

* with a MuJoCo plant (anything exposing ``.model`` / ``.data``), a scratch ``MjData`` is set
  to the requested joint state (fingers and objects as in the live simulation) and
  ``mj_forward`` gives the joint-space inertia ``M(q)`` (``mj_fullM``, the 6x6 arm block, the
  Hand-E included as part of the wrist) and the bias forces. The bias at the requested
  velocity minus the bias at rest is the Coriolis and centrifugal part ``C(q, qd) qd``.
  External joint torques are the constraint forces (contacts, joint limits) acting on the arm
  joints, negated: the torque the motors spend beyond what moving the arm itself needs.
* with any other plant (the kinematic plant) a point-mass model stands in: UR's link masses
  at their centres of mass in the DH frames (the same table the kinematic plant uses for its
  gravity torques) plus the 1.0 kg Hand-E, each with a small isotropic rotational inertia
  (radius of gyration :data:`GYRATION_RADIUS_M`). ``C qd`` comes from the Christoffel
  identity ``C qd = dM/dt qd - 1/2 d/dq (qd' M qd)`` by central differences. That plant is
  ideal, so its external torques are zero.

Both are evaluated on demand; nothing here runs on the tick path unless a script asks.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematic_plant import HANDE_COM_M, HANDE_MASS_KG, LINK_COMS_M
from rtde_emu.physics.kinematics import fk_frames, jacobian
from rtde_emu.physics.plant import ARM_JOINT_NAMES
from rtde_emu.physics.robots import UR3E, RobotModel

Mat = NDArray[np.float64]

GYRATION_RADIUS_M = 0.04
"""Radius of gyration of every link in the point-mass model (keeps M positive definite)."""

_GRAVITY = np.array([0.0, 0.0, -9.81])
_DIFF_STEP = 1e-6

_scratch: weakref.WeakKeyDictionary[Any, tuple[Any, Any, list[int]]] = weakref.WeakKeyDictionary()


def _mujoco_of(plant: object) -> tuple[Any, Any] | None:
    model = getattr(plant, "model", None)
    data = getattr(plant, "data", None)
    if model is None or data is None or not hasattr(model, "nv"):
        return None
    return model, data


def _scratch_for(plant: Any, model: Any) -> tuple[Any, Any, list[int]]:
    import mujoco

    entry = _scratch.get(plant)
    if entry is None or entry[0] is not model:
        dofs = [int(model.joint(n).dofadr[0]) for n in ARM_JOINT_NAMES]
        entry = (model, mujoco.MjData(model), dofs)
        _scratch[plant] = entry
    return entry


def _mujoco_state(plant: Any, q: FloatVec, qd: FloatVec) -> tuple[Mat, Mat, Mat]:
    import mujoco

    model, live = _mujoco_of(plant)  # type: ignore[misc]
    _, d, dofs = _scratch_for(plant, model)
    qpos = [int(model.joint(n).qposadr[0]) for n in ARM_JOINT_NAMES]
    d.qpos[:] = live.qpos
    d.qvel[:] = 0.0
    d.qpos[qpos] = np.asarray(q, dtype=float)
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)  # MuJoCo 4 signature: (model, data, dst)
    m = full[np.ix_(dofs, dofs)].copy()
    gravity = np.array(d.qfrc_bias[dofs])
    d.qvel[dofs] = np.asarray(qd, dtype=float)
    mujoco.mj_forward(model, d)
    coriolis = np.array(d.qfrc_bias[dofs]) - gravity
    return m, coriolis, gravity


def _frames(model: RobotModel, q: FloatVec) -> list[Mat]:
    """The base frame followed by DH frames 1..6 (``fk_frames`` starts at frame 1)."""
    return [np.eye(4), *fk_frames(model, q)]


def _points(model: RobotModel, q: FloatVec) -> list[tuple[int, Mat, float]]:
    frames = _frames(model, q)
    pts: list[tuple[int, Mat, float]] = []
    for i in range(6):
        com = frames[i + 1] @ np.array([*(model.link_coms or LINK_COMS_M)[i], 1.0])
        pts.append((i, com[:3], model.link_masses[i]))
    tool = frames[6] @ np.array([*HANDE_COM_M, 1.0])
    pts.append((5, tool[:3], HANDE_MASS_KG))
    return pts


def _point_mass_matrix(model: RobotModel, q: FloatVec) -> Mat:
    frames = _frames(model, q)
    axes = [frames[j][:3, 2] for j in range(6)]
    origins = [frames[j][:3, 3] for j in range(6)]
    m = np.zeros((6, 6))
    for link, p, mass in _points(model, q):
        jv = np.zeros((3, 6))
        jw = np.zeros((3, 6))
        for j in range(link + 1):
            jv[:, j] = np.cross(axes[j], p - origins[j])
            jw[:, j] = axes[j]
        m += mass * (jv.T @ jv + GYRATION_RADIUS_M**2 * (jw.T @ jw))
    return m


def _point_gravity(model: RobotModel, q: FloatVec) -> Mat:
    frames = _frames(model, q)
    tau = np.zeros(6)
    for j in range(6):
        axis, origin = frames[j][:3, 2], frames[j][:3, 3]
        for link, p, mass in _points(model, q):
            if link >= j:
                tau[j] -= float(axis @ np.cross(p - origin, mass * _GRAVITY))
    return tau


def _point_coriolis(model: RobotModel, q: FloatVec, qd: FloatVec) -> Mat:
    qv = np.asarray(q, dtype=float)
    qdv = np.asarray(qd, dtype=float)
    if not np.any(qdv):
        return np.zeros(6)
    h = _DIFF_STEP
    m_dot = (_point_mass_matrix(model, qv + h * qdv) - _point_mass_matrix(model, qv - h * qdv)) / (
        2 * h
    )
    grad = np.zeros(6)
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        grad[k] = (
            qdv @ _point_mass_matrix(model, qv + e) @ qdv
            - qdv @ _point_mass_matrix(model, qv - e) @ qdv
        ) / (2 * h)
    out: Mat = m_dot @ qdv - 0.5 * grad
    return out


def mass_matrix(plant: object, q: FloatVec, *, model: RobotModel = UR3E) -> Mat:
    """Joint-space inertia matrix M(q) of the arm (6x6, kg m^2)."""
    if _mujoco_of(plant) is not None:
        return _mujoco_state(plant, q, np.zeros(6))[0]
    return _point_mass_matrix(model, q)


def coriolis_and_centrifugal_torques(
    plant: object, q: FloatVec, qd: FloatVec, *, model: RobotModel = UR3E
) -> Mat:
    """``C(q, qd) qd`` (6, Nm): the torques the arm's own motion needs besides M qdd and g."""
    if _mujoco_of(plant) is not None:
        return _mujoco_state(plant, q, qd)[1]
    return _point_coriolis(model, q, qd)


def gravity_torques(plant: object, q: FloatVec, *, model: RobotModel = UR3E) -> Mat:
    """Static torques holding the arm against gravity at ``q`` (6, Nm)."""
    if _mujoco_of(plant) is not None:
        return _mujoco_state(plant, q, np.zeros(6))[2]
    return _point_gravity(model, q)


def external_joint_torques(plant: object) -> Mat:
    """Joint torques beyond what moving the arm itself needs (contacts, limits), Nm."""
    mj = _mujoco_of(plant)
    if mj is None:
        return np.zeros(6)
    model, data = mj
    dofs = [int(model.joint(n).dofadr[0]) for n in ARM_JOINT_NAMES]
    return -np.array(data.qfrc_constraint[dofs])


def jacobian_time_derivative(model: RobotModel, q: FloatVec, qd: FloatVec, tcp: FloatVec) -> Mat:
    """dJ/dt of the TCP Jacobian along the joint velocity ``qd`` (central difference)."""
    qv = np.asarray(q, dtype=float)
    qdv = np.asarray(qd, dtype=float)
    if not np.any(qdv):
        return np.zeros((6, 6))
    h = _DIFF_STEP
    return (jacobian(model, qv + h * qdv, tcp) - jacobian(model, qv - h * qdv, tcp)) / (2 * h)
