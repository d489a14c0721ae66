"""Joint limits, path checks and UR's controller texts for the errors they raise.

* **Limits** (UR3e: +-2 pi on every joint but the unlimited wrist 3; 180 deg/s on base,
  shoulder and elbow, 360 deg/s on the wrists). movej refuses a goal outside the position
  limits (:func:`check_joint_limits`; its straight joint path then stays inside) and slows to
  the speed limits. movel (and movep, movec) keeps its path but not always its speed: where
  the IK needs a joint faster than its safety limit at the planned path speed, the whole move
  is slowed uniformly until every joint fits, as the controller's trajectory limiter scales a
  move down rather than break a joint speed limit (URSim runs UR's client-library suite on a
  UR20, whose shoulder needs 2.6 rad/s at 2.5 m/s there, above its 2.3 rad/s limit). Choice:
  the slowing is done once, when the move is planned; the real limiter scales on the fly, so
  only the local shape of the speed profile differs. Next to a singularity the speed needed is
  unbounded and the move is refused instead (C204A7). A path whose IK branch would carry a
  limited joint past +-2 pi is refused with the joint-limit text (the nearest in-range solution
  would be a jump).
* **Reachability** (:func:`path_check`): before a tool-space move starts, the goal and samples
  along the path are solved by IK; any failure or configuration flip raises ``MotionError``
  and nothing moves. During the motion an IK failure, or a joint step above
  ``JOINT_JUMP_FACTOR * qd_max * dt`` in one tick (:func:`jumping_joint`: a wrist flip near a
  singularity), raises ``MotionError``; the controller turns that into a protective stop.
* **Texts.** Errors end with UR's controller texts: C150 "Position close to joint limits",
  C191A2 "Joint speed limit violated", C204A7 "Robot approaching singularity - Acceleration
  threshold failed"; a speed-limit breach next to a singular configuration
  (``kinematics.singularity`` with wide tolerances) is reported as C204A7.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from rtde_emu.geometry import FloatVec
from rtde_emu.physics.kinematics import ik_all, ik_nearest, jacobian, pose_to_matrix, singularity
from rtde_emu.physics.pacing import checkpoint
from rtde_emu.physics.robots import RobotModel
from rtde_emu.physics.trajectory.motion import JointSpeedError, MotionError, Vec
from rtde_emu.physics.trajectory.profiles import profile_speed

# A joint step above this many times qd_max * dt in one tick is a jump -> MotionError.
JOINT_JUMP_FACTOR = 1.5
# Path check before a movel: at most this joint change between neighbouring samples.
MAX_SAMPLE_JUMP = 0.5 * math.pi

# UR's joint names, as the controller's messages spell them.
JOINT_NAMES = ("Base", "Shoulder", "Elbow", "Wrist 1", "Wrist 2", "Wrist 3")
# UR controller message texts (code, then text) that the planner's errors end with.
MSG_JOINT_LIMITS = "C150: Position close to joint limits"
MSG_SINGULARITY = (
    "C204A7: Path sanity check failed: Robot approaching singularity - "
    "Acceleration threshold failed"
)
MSG_JOINT_SPEED = "C191A2: Safety system violation: Joint speed limit violated"
# A movel whose IK path needs a joint faster than its safety limit is refused. The limit is
# PolyScope's default safety joint speed limit: the joint's nominal maximum plus 11 deg/s
# (191 deg/s for a 180 deg/s joint, as the e-series safety settings show by default). UR's
# client library moves a UR5e linearly at up to 3.18 rad/s on a wrist (above its nominal
# 3.14 rad/s) and URSim runs it.
SAFETY_SPEED_MARGIN = 11.0 * math.pi / 180.0


def safety_speed_limits(model: RobotModel) -> NDArray[np.float64]:
    """The default safety joint speed limits (rad/s) a linear move is checked against."""
    limits: NDArray[np.float64] = np.asarray(model.qd_max) + SAFETY_SPEED_MARGIN
    return limits


class ToolPath(Protocol):
    """A tool-space path as the checks see it: ``LinearMotion`` (a line) and its subclasses."""

    what: str  # the command name in error messages

    @property
    def length(self) -> float: ...

    @property
    def tcp(self) -> tuple[float, ...]: ...

    def pose_matrix(self, s: float) -> NDArray[np.float64]: ...

    def unit_twist(self, s: float) -> Vec: ...


def check_joint_limits(model: RobotModel, q: FloatVec, what: str) -> None:
    """Raise MotionError when ``q`` leaves the joint position limits (wrist 3 may be unlimited)."""
    for j in range(6):
        if j == 5 and model.wrist3_unlimited:
            continue
        lo, hi = model.q_min[j], model.q_max[j]
        if not (lo - 1e-9 <= float(q[j]) <= hi + 1e-9):
            raise MotionError(
                f"{what}: {JOINT_NAMES[j]} target {float(q[j]):.4f} rad is outside its limits "
                f"[{lo:.4f}, {hi:.4f}] rad. {MSG_JOINT_LIMITS}"
            )


def jumping_joint(q_prev: Vec, q: Vec, qd_max: Vec, dt: float) -> int | None:
    """The joint that jumps from ``q_prev`` to ``q`` in one tick of ``dt``, or None.

    A jump is a step above ``JOINT_JUMP_FACTOR * qd_max * dt``; of several, the one furthest
    relative to its speed limit.
    """
    # in floats, the same operations in the same order as numpy's elementwise ones (the
    # check runs every tick of a linear, blended or servo motion: 7 small numpy calls cost
    # ~12 us of it, this ~3 us)
    qs = q.tolist() if isinstance(q, np.ndarray) else [float(x) for x in q]
    ps = q_prev.tolist() if isinstance(q_prev, np.ndarray) else [float(x) for x in q_prev]
    vs = qd_max.tolist() if isinstance(qd_max, np.ndarray) else [float(x) for x in qd_max]
    jumped = False
    for a, b, v in zip(qs, ps, vs, strict=True):
        if abs(a - b) > JOINT_JUMP_FACTOR * v * dt + 1e-9:
            jumped = True
            break
    if not jumped:
        return None
    return int(np.argmax(np.abs(q - q_prev) / qd_max))  # rare: the error's joint, as before


def limit_error(what: str, j: int, where: str) -> MotionError:
    """The error for a path that carries joint ``j`` out of its position limits."""
    return MotionError(
        f"{what}: {JOINT_NAMES[j]} would leave its position limits {where}. {MSG_JOINT_LIMITS}"
    )


def jump_error(
    model: RobotModel, what: str, j: int, jump: float, q: Vec, where: str
) -> MotionError:
    """The error for a joint that would jump: a 2*pi unwrap is a joint limit, else a singularity.

    Near a joint limit the IK solution nearest the path wraps a full turn; anywhere else a jump
    means the path crosses a singularity (wrist flip, shoulder or elbow branch change).
    """
    limited = not (j == 5 and model.wrist3_unlimited)
    if limited and abs(jump - 2.0 * math.pi) < 0.5 * math.pi:
        return limit_error(what, j, where)
    kind = singularity(model, q, shoulder_tol=0.05, elbow_tol=0.1, wrist_tol=0.1) or "wrist"
    return MotionError(
        f"{what}: {JOINT_NAMES[j]} would jump {jump:.3f} rad {where} ({kind} singularity). "
        f"{MSG_SINGULARITY}"
    )


def beyond_limits(
    model: RobotModel, t_tcp: NDArray[np.float64], q_near: Vec, tcp: FloatVec
) -> int | None:
    """The limited joint that the IK branch continuing from ``q_near`` would push out of range.

    ``ik_nearest`` only returns solutions inside the joint limits, so where the natural
    continuation of a path leaves them it picks a distant solution instead (a jump). This looks
    for the solution nearest ``q_near`` without the limits: if it is close and out of range, the
    path leaves the joint limits there (rather than crossing a singularity).
    """
    flange = t_tcp @ np.linalg.inv(pose_to_matrix(tcp)) if any(tcp) else t_tcp
    best: tuple[float, Vec] | None = None
    for sol in ik_all(model, flange, q6_free=float(q_near[5])):
        q = sol + 2.0 * math.pi * np.round((q_near - sol) / (2.0 * math.pi))
        dist = float(np.max(np.abs(q - q_near)))
        if best is None or dist < best[0]:
            best = (dist, q)
    if best is None or best[0] > MAX_SAMPLE_JUMP:
        return None
    for j in range(6):
        if j == 5 and model.wrist3_unlimited:
            continue
        if not (model.q_min[j] - 1e-9 <= best[1][j] <= model.q_max[j] + 1e-9):
            return j
    return None


def step_error(
    model: RobotModel, path: ToolPath, s: float, q_prev: Vec, j: int, q: Vec, where: str
) -> MotionError:
    """The error for joint ``j`` jumping from ``q_prev`` to ``q`` at path position ``s``: the
    path leaving the joint limits there, or else a jump (:func:`jump_error`)."""
    out = beyond_limits(model, path.pose_matrix(s), q_prev, path.tcp)
    if out is not None:
        return limit_error(path.what, out, where)
    return jump_error(model, path.what, j, float(abs(q[j] - q_prev[j])), q, where)


def _follow_finely(
    model: RobotModel,
    path: ToolPath,
    q: Vec,
    s_from: float,
    s_to: float,
    tcp: FloatVec,
    depth: int = 0,
) -> Vec | None:
    """The joints at path position ``s_to``, followed from ``q`` at ``s_from`` by halving the
    step until no step jumps (at most 2^7 steps); None where the path really leaves its branch
    (a singularity or a joint limit: the caller reports which)."""
    q_new = ik_nearest(model, path.pose_matrix(s_to), q, tcp)
    if q_new is None:
        return None
    if float(np.max(np.abs(q_new - q))) <= MAX_SAMPLE_JUMP / 4.0:
        return q_new
    if depth >= 7:
        return None
    mid = 0.5 * (s_from + s_to)
    q_mid = _follow_finely(model, path, q, s_from, mid, tcp, depth + 1)
    if q_mid is None:
        return None
    return _follow_finely(model, path, q_mid, mid, s_to, tcp, depth + 1)


def path_check(
    model: RobotModel, path: ToolPath, q_start: Vec, n: int, v_path: float, a_path: float
) -> Vec:
    """Solve IK at ``n`` samples along the path; return the goal joints or raise MotionError.

    Besides reachability, each sample's joint speeds at the planned path speed (the trapezoid
    ``v_path``/``a_path`` evaluated at that point of the path) must stay within the safety
    limits: where they do not, :class:`JointSpeedError` says by how much, and the planner slows
    the move (see the module docstring). A sample where the Jacobian is singular, or where the
    speed limit is broken next to a singular configuration, is reported as a singularity.
    """
    what = path.what
    length = path.length
    tcp = path.tcp
    if ik_nearest(model, path.pose_matrix(length), q_start, tcp) is None:
        raise MotionError(f"{what}: Inverse kinematics failed, the target pose is not reachable")
    qd_max = safety_speed_limits(model)
    q = q_start
    worst = 0.0
    too_fast: MotionError | None = None  # raised once the whole path is known to be reachable
    for i in range(1, n + 1):
        checkpoint()  # beside the tick: give way to it (physics/pacing.py)
        s = length * i / n
        pct = f"at {100 * i / n:.0f}% of the path"
        q_new = ik_nearest(model, path.pose_matrix(s), q, tcp)
        if q_new is None:
            raise MotionError(f"{what}: Inverse kinematics failed, the path is not reachable {pct}")
        jump = np.abs(q_new - q)
        if float(np.max(jump)) > MAX_SAMPLE_JUMP:
            # between two coarse samples the nearest solution may belong to another branch
            # although the path itself stays on its own (a folded big arm's wrist turning
            # quickly): follow it in finer steps before calling it a jump
            q_fine = _follow_finely(model, path, q, length * (i - 1) / n, s, tcp)
            if q_fine is None:
                raise step_error(model, path, s, q, int(np.argmax(jump)), q_new, pct)
            q_new = q_fine
        q = q_new
        s_mid = length * (i - 0.5) / n
        sd = profile_speed(s_mid, length, v_path, a_path)
        if sd <= 0.0 or (too_fast is not None and not isinstance(too_fast, JointSpeedError)):
            continue
        try:
            qd_unit = np.linalg.solve(jacobian(model, q, tcp), path.unit_twist(s_mid))
        except np.linalg.LinAlgError:
            raise MotionError(f"{what}: Position in singularity {pct}. {MSG_SINGULARITY}") from None
        ratio = np.abs(qd_unit) * sd / qd_max
        j = int(np.argmax(ratio))
        if ratio[j] > 1.0:
            kind = singularity(model, q, shoulder_tol=0.05, elbow_tol=0.1, wrist_tol=0.1)
            if kind is not None:
                too_fast = MotionError(
                    f"{what}: the path passes close to a {kind} singularity {pct}. "
                    f"{MSG_SINGULARITY}"
                )
            elif ratio[j] > worst:
                worst = float(ratio[j])
                if too_fast is None or isinstance(too_fast, JointSpeedError):
                    too_fast = JointSpeedError(
                        f"{what}: {JOINT_NAMES[j]} would need {abs(qd_unit[j]) * sd:.2f} rad/s "
                        f"{pct}, above its {float(qd_max[j]):.2f} rad/s limit. "
                        f"{MSG_JOINT_SPEED}",
                        worst,
                    )
    if too_fast is not None:
        raise too_fast
    return q


__all__ = [
    "JOINT_JUMP_FACTOR",
    "JOINT_NAMES",
    "MAX_SAMPLE_JUMP",
    "MSG_JOINT_LIMITS",
    "MSG_JOINT_SPEED",
    "MSG_SINGULARITY",
    "SAFETY_SPEED_MARGIN",
    "ToolPath",
    "beyond_limits",
    "check_joint_limits",
    "jump_error",
    "jumping_joint",
    "limit_error",
    "path_check",
    "safety_speed_limits",
    "step_error",
]
