"""Forward kinematics of a UR arm: one FK per purpose, each derived from the DH table.

DH convention: standard (distal) DH, ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
(``robots.RobotModel``). Three forms of the same product serve three purposes:

* **Matrices** (:func:`fk_frames`, for planning, the generated models, the dynamics): the six
  link transforms built at once (:func:`dh_stack`) and multiplied in numpy. :func:`fk_flange`
  is its last frame, :func:`fk_tcp` that frame times the TCP offset, as a pose.
* **The scalar chain** (``velocity.tcp_readout``): the same product link by link in floats,
  with the joint axes and origins on the way, for the TCP pose, ``J(q) qd`` and the elbow of
  every published snapshot; the Jacobian of any DH table (``velocity.jacobian_dh``) is its
  speed for a unit speed of each joint. Scalar code: for a 6-link chain floats beat small
  numpy arrays several times over.
* **The closed form of the UR structure** (:func:`ur_frames`): every UR arm has
  ``alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)``, ``a1 = a4 = a5 = a6 = 0`` and ``d2 = d3 = 0``
  (:func:`ur_structure`), so its frames can be written out: frame 1 has x1 = (c1, s1, 0),
  y1 = e3, z1 = (s1, -c1, 0); the shoulder, elbow and wrist 1 turn about z1 in the plane of
  x1 and y1; z4 = c1 s234 e1 + s1 s234 e2 - c234 e3, z5 = -s5 x4 + c5 z1 with
  x4 = c234 x1 + s234 y1. It costs a third of the chain, and runs every tick of a tool-space
  move: the Jacobian, and the IK's check of its candidates (:func:`ur_flange`: the flange
  alone, the product summed in the order whose rounding the IK's tie-breaks depend on).

The three agree to rounding; tests/physics/test_kinematics.py proves it for every arm of
``robots.ARMS`` over random joints and TCPs (hypothesis).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import wraps
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics.poses import Mat4, Pose, matrix_to_pose, pose_to_matrix
from rtde_emu.physics.robots import RobotModel

Point = tuple[float, float, float]
Rotation = tuple[float, float, float, float, float, float, float, float, float]
"""A 3x3 rotation, row-major."""

_T = TypeVar("_T")
_ZERO3: Point = (0.0, 0.0, 0.0)


def per_model(fn: Callable[[RobotModel], _T]) -> Callable[[RobotModel], _T]:
    """Memoise ``fn`` per model object, by identity: a RobotModel hashes all of its ~40
    fields (tens of microseconds), and the functions here run on every tick of a motion."""
    memo: dict[int, tuple[RobotModel, _T]] = {}

    @wraps(fn)
    def wrapper(model: RobotModel) -> _T:
        hit = memo.get(id(model))
        if hit is not None and hit[0] is model:
            return hit[1]
        value = fn(model)
        if len(memo) >= 64:  # models made on the fly (tests): forget the oldest
            memo.pop(next(iter(memo)))
        memo[id(model)] = (model, value)
        return value

    return wrapper


# ---------------------------------------------------------------------------------------------
# Matrices
# ---------------------------------------------------------------------------------------------


@per_model
def _dh_constants(model: RobotModel) -> tuple[NDArray[np.float64], ...]:
    alpha = np.asarray(model.dh_alpha, dtype=float)
    return (
        np.asarray(model.dh_theta, dtype=float),
        np.cos(alpha),
        np.sin(alpha),
        np.asarray(model.dh_a, dtype=float),
        np.asarray(model.dh_d, dtype=float),
    )


def dh_stack(model: RobotModel, q: FloatVec) -> NDArray[np.float64]:
    """The six DH link transforms T_{i-1,i} as one (6, 4, 4) array (built vectorised)."""
    theta0, ca, sa, a, d = _dh_constants(model)
    th = np.asarray(q, dtype=float) + theta0
    ct, st = np.cos(th), np.sin(th)
    t = np.zeros((6, 4, 4))
    t[:, 0, 0] = ct
    t[:, 0, 1] = -st * ca
    t[:, 0, 2] = st * sa
    t[:, 0, 3] = a * ct
    t[:, 1, 0] = st
    t[:, 1, 1] = ct * ca
    t[:, 1, 2] = -ct * sa
    t[:, 1, 3] = a * st
    t[:, 2, 1] = sa
    t[:, 2, 2] = ca
    t[:, 2, 3] = d
    t[:, 3, 3] = 1.0
    return t


def dh_transforms(model: RobotModel, q: FloatVec) -> list[Mat4]:
    """Return the six DH link transforms T_{i-1,i} for joint vector ``q``."""
    return list(dh_stack(model, q))


def fk_frames(model: RobotModel, q: FloatVec) -> list[Mat4]:
    """Base-frame transforms of DH frames 1..6 (index 1 is the elbow, index 5 the flange)."""
    links = dh_stack(model, q)
    t1 = links[0]
    t2 = t1 @ links[1]
    t3 = t2 @ links[2]
    t4 = t3 @ links[3]
    t5 = t4 @ links[4]
    return [t1, t2, t3, t4, t5, t5 @ links[5]]


def fk_flange(model: RobotModel, q: FloatVec) -> Mat4:
    """Homogeneous transform of the tool flange (tool0) in the base frame."""
    return fk_frames(model, q)[5]


def fk_tcp(model: RobotModel, q: FloatVec, tcp: FloatVec = (0, 0, 0, 0, 0, 0)) -> Pose:
    """TCP pose in the base frame for joints ``q`` and TCP offset ``tcp`` (flange frame)."""
    return matrix_to_pose(fk_flange(model, q) @ pose_to_matrix(tcp))


# ---------------------------------------------------------------------------------------------
# The closed form of the UR structure
# ---------------------------------------------------------------------------------------------


@per_model
def ur_structure(model: RobotModel) -> RobotModel:
    """Check once per model that the DH table has the UR structure the closed forms assume
    (the closed-form FK here, the analytic IK); ValueError if not."""
    a, d, al = model.dh_a, model.dh_d, model.dh_alpha
    half = math.pi / 2
    ur_type = (
        all(abs(a[i]) < 1e-12 for i in (0, 3, 4, 5))
        and abs(d[1]) < 1e-12
        and abs(d[2]) < 1e-12
        and all(
            abs(x - y) < 1e-9 for x, y in zip(al, (half, 0.0, 0.0, half, -half, 0.0), strict=True)
        )
    )
    if not ur_type:
        raise ValueError(f"{model.name}: DH table is not a UR-type arm; analytic IK does not apply")
    return model


@per_model
def is_ur_type(model: RobotModel) -> bool:
    """Whether the closed forms apply to the model (:func:`ur_structure`)."""
    try:
        ur_structure(model)
    except ValueError:
        return False
    return True


def ur_frames(
    model: RobotModel, q: FloatVec, flange_axes: bool
) -> tuple[float, float, Point, Point, Point, Point, Point, Point, Point, Point, Point]:
    """The frames of a UR-type arm in closed form (see the module docstring), base frame.

    Returns:
        ``(s1, c1, z4, z5, o2, o3, o4, o5, o6, x6, y6)``: the sine and cosine of joint 1 (the
        axis of joints 2..4 is z1 = (s1, -c1, 0)), the axes of joints 5 and 6 (z5 is the
        flange's z axis), the origins of DH frames 2 to 6 (o6: the flange; o1 = (0, 0, d1))
        and, with ``flange_axes``, the flange's x and y axes (else zeros).
    """
    off = model.dh_theta
    d1, d4, d5, d6 = model.dh_d[0], model.dh_d[3], model.dh_d[4], model.dh_d[5]
    a2, a3 = model.dh_a[1], model.dh_a[2]
    t1 = float(q[0]) + off[0]
    t2 = float(q[1]) + off[1]
    t23 = t2 + float(q[2]) + off[2]
    t234 = t23 + float(q[3]) + off[3]
    t5 = float(q[4]) + off[4]
    c1, s1 = math.cos(t1), math.sin(t1)
    c234, s234 = math.cos(t234), math.sin(t234)
    c5, s5 = math.cos(t5), math.sin(t5)
    r2 = a2 * math.cos(t2)
    z2_ = d1 + a2 * math.sin(t2)
    x14 = r2 + a3 * math.cos(t23)
    y14 = z2_ - d1 + a3 * math.sin(t23)
    # axes: z1 = z2 = z3 = (s1, -c1, 0); x4, z4, z5
    x4 = (c1 * c234, s1 * c234, s234)
    z4 = (c1 * s234, s1 * s234, -c234)
    z5 = (-s5 * x4[0] + c5 * s1, -s5 * x4[1] - c5 * c1, -s5 * x4[2])
    # origins: o1, o2, o3, o4 = o3 + d4 z1, o5 = o4 + d5 z4, o6 = o5 + d6 z5
    o2 = (c1 * r2, s1 * r2, z2_)
    o3 = (c1 * x14, s1 * x14, d1 + y14)
    o4 = (o3[0] + d4 * s1, o3[1] - d4 * c1, o3[2])
    o5 = (o4[0] + d5 * z4[0], o4[1] + d5 * z4[1], o4[2] + d5 * z4[2])
    o6 = (o5[0] + d6 * z5[0], o5[1] + d6 * z5[1], o5[2] + d6 * z5[2])
    if not flange_axes:
        return s1, c1, z4, z5, o2, o3, o4, o5, o6, _ZERO3, _ZERO3
    t6 = float(q[5]) + off[5]
    c6, s6 = math.cos(t6), math.sin(t6)
    # flange axes: x6 = c5 c6 x4 + s5 c6 z1 - s6 z4, y6 = -c5 s6 x4 - s5 s6 z1 - c6 z4
    k1, k2 = c5 * c6, s5 * c6
    m1, m2 = -c5 * s6, -s5 * s6
    x6 = (k1 * x4[0] + k2 * s1 - s6 * z4[0], k1 * x4[1] - k2 * c1 - s6 * z4[1],
          k1 * x4[2] - s6 * z4[2])  # fmt: skip
    y6 = (m1 * x4[0] + m2 * s1 - c6 * z4[0], m1 * x4[1] - m2 * c1 - c6 * z4[1],
          m1 * x4[2] - c6 * z4[2])  # fmt: skip
    return s1, c1, z4, z5, o2, o3, o4, o5, o6, x6, y6


def ur_flange(model: RobotModel, q: FloatVec) -> tuple[Rotation, Point]:
    """The flange of a UR-type arm in scalars: (row-major rotation, position).

    The IK's FK check (every candidate, every tick of a tool-space move) in closed form:
    ``T06 = T01 T14 T46`` with ``T01 T14`` = (R04 = [x4 z1 z4], p04: the planar 2R in frame 1)
    and ``T46 = Rz(th5) Tz(d5) Rx(-pi/2) Rz(th6) Tz(d6)``. It is the same product as
    :func:`ur_frames` (the rotation to the bit), summed in another order for the position:
    the IK's tolerant fallback picks among candidates with mathematically equal errors by
    their rounding, so this order is kept (tests/physics/test_kinematics.py checks it against
    :func:`fk_frames` and :func:`ur_frames` for every arm).
    """
    d1, d4, d5, d6 = model.dh_d[0], model.dh_d[3], model.dh_d[4], model.dh_d[5]
    a2, a3 = model.dh_a[1], model.dh_a[2]
    off = model.dh_theta
    t1 = q[0] + off[0]
    t2 = q[1] + off[1]
    t23 = t2 + q[2] + off[2]
    t234 = t23 + q[3] + off[3]
    t5 = q[4] + off[4]
    t6 = q[5] + off[5]
    c1, s1 = math.cos(t1), math.sin(t1)
    c234, s234 = math.cos(t234), math.sin(t234)
    c5, s5 = math.cos(t5), math.sin(t5)
    c6, s6 = math.cos(t6), math.sin(t6)
    x14 = a2 * math.cos(t2) + a3 * math.cos(t23)  # frame 4 in frame 1
    y14 = a2 * math.sin(t2) + a3 * math.sin(t23)
    # R04 (rows) and R46 = [[c5c6, -c5s6, -s5], [s5c6, -s5s6, c5], [-s6, -c6, 0]], with
    # p46 = (-s5 d6, c5 d6, d5)
    a00, a01, a02 = c1 * c234, s1, c1 * s234
    a10, a11, a12 = s1 * c234, -c1, s1 * s234
    a20, a21, a22 = s234, 0.0, -c234
    b00, b01, b02 = c5 * c6, -c5 * s6, -s5
    b10, b11, b12 = s5 * c6, -s5 * s6, c5
    b20, b21 = -s6, -c6
    px, py, pz = -s5 * d6, c5 * d6, d5
    rotation = (
        a00 * b00 + a01 * b10 + a02 * b20,
        a00 * b01 + a01 * b11 + a02 * b21,
        a00 * b02 + a01 * b12 + a02 * 0.0,
        a10 * b00 + a11 * b10 + a12 * b20,
        a10 * b01 + a11 * b11 + a12 * b21,
        a10 * b02 + a11 * b12 + a12 * 0.0,
        a20 * b00 + a21 * b10 + a22 * b20,
        a20 * b01 + a21 * b11 + a22 * b21,
        a20 * b02 + a21 * b12 + a22 * 0.0,
    )
    position = (
        c1 * x14 + s1 * d4 + a00 * px + a01 * py + a02 * pz,
        s1 * x14 - c1 * d4 + a10 * px + a11 * py + a12 * pz,
        y14 + d1 + a20 * px + a21 * py + a22 * pz,
    )
    return rotation, position


__all__ = [
    "Point",
    "Rotation",
    "dh_stack",
    "dh_transforms",
    "fk_flange",
    "fk_frames",
    "fk_tcp",
    "is_ur_type",
    "per_model",
    "ur_flange",
    "ur_frames",
    "ur_structure",
]
