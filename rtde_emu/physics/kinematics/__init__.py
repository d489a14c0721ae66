"""UR forward and inverse kinematics, Jacobian, singularities and rotation-vector pose helpers.

Poses follow URScript: ``p[x, y, z, rx, ry, rz]`` with the rotation as an axis-angle vector,
in the robot base frame, metres and radians. The modules:

* ``poses``: poses, 4x4 transforms, rotation vectors, pose errors.
* ``fk``: forward kinematics, one form per purpose, each derived from the DH table: matrices
  (``fk_frames``, ``fk_flange``, ``fk_tcp``) and the closed form of the UR structure
  (``ur_frames``, ``ur_flange``); its docstring tells which runs where.
* ``velocity``: the geometric Jacobian, the per-tick TCP readout (``tcp_readout``: the DH
  chain in floats, pose, ``J(q) qd`` and elbow in one pass), singularities.
* ``ik``: the analytic IK (``ik_all``, ``ik_nearest`` as URScript's ``get_inverse_kin``).

This package re-exports the public names of all four.
"""

from __future__ import annotations

from rtde_emu.physics.kinematics.fk import (
    dh_stack,
    dh_transforms,
    fk_flange,
    fk_frames,
    fk_tcp,
    is_ur_type,
    ur_flange,
    ur_frames,
)
from rtde_emu.physics.kinematics.ik import (
    EXACT_ORIENTATION_ERROR,
    EXACT_POSITION_ERROR,
    ik_all,
    ik_nearest,
    nearest_equivalent,
)
from rtde_emu.physics.kinematics.poses import (
    Mat4,
    Pose,
    matrix_to_pose,
    matrix_to_rotvec,
    pose_error,
    pose_to_matrix,
    rotvec_to_matrix,
)
from rtde_emu.physics.kinematics.velocity import (
    Vec6,
    jacobian,
    singularity,
    tcp_parts,
    tcp_readout,
)

__all__ = [
    "EXACT_ORIENTATION_ERROR",
    "EXACT_POSITION_ERROR",
    "Mat4",
    "Pose",
    "Vec6",
    "dh_stack",
    "dh_transforms",
    "fk_flange",
    "fk_frames",
    "fk_tcp",
    "ik_all",
    "ik_nearest",
    "is_ur_type",
    "jacobian",
    "matrix_to_pose",
    "matrix_to_rotvec",
    "nearest_equivalent",
    "pose_error",
    "pose_to_matrix",
    "rotvec_to_matrix",
    "singularity",
    "tcp_parts",
    "tcp_readout",
    "ur_flange",
    "ur_frames",
]
