"""The controller as URScript sees it, part 3: encoders, conveyor tracking, path offsets,
the world model and frame tracking (a part of ``ScriptApi``).

Theory of operation
-------------------
* **Encoders** (two, as on the controller): a pulse decoder counts edges of two digital
  inputs once per tick (quadrature, both edges, rising or falling edge of input A), or the
  program sets the count (``encoder_set_tick_count``) within a range that wraps. RTDE
  ``encoder0_raw``/``encoder1_raw`` show the counts.
* **Tracking offsets.** Conveyor tracking, path offsets and frame tracking all move the TCP
  away from the programmed path by a base-frame transform ``O``: the motion planners keep
  planning the programmed path (``target_q`` and ``get_target_tcp_pose_along_path`` report
  it, as the manual's "along path" functions do), and :meth:`Tracking.apply_offsets`,
  called by the controller right after the motion step, sends the arm
  ``IK(O * FK(q_programmed))``. Linear conveyors shift along their direction by
  ``ticks / ticks_per_meter``; circular ones rotate about the centre pose's z axis by
  ``2 pi ticks / ticks_per_revolution`` (the tool's orientation only with ``rotate_tool``);
  path offsets apply in base, world or TCP coordinates (``motion`` is taken as TCP), through
  the alpha filter and the max offset limits; frame tracking follows the named frame from
  where it was when tracking started. Stopping a tracking keeps the arm where the offset put
  it (the offset becomes part of the programmed position) and brings it to rest with the
  function's deceleration ``a``.
  Cost: nothing when no tracking is active; while one is, one forward and one inverse
  kinematics solution per tick (about 0.2 ms on the kinematic plant), skipped while neither
  the programmed arm nor the offset changes.
* **The world model** lives as long as the program: it is emptied when the program stops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rtde_emu.controller.parts import RobotCore
from rtde_emu.physics import kinematics as kin
from rtde_emu.script import RobotApiError, spatial
from rtde_emu.script.worldmodel import IDENTITY, Robot, WorldModel
from rtde_emu.state import TICK_S

ENCODER_RANGES = {0: 1 << 32, 1: 1 << 8, 2: 1 << 16, 3: 1 << 24, 4: 1 << 32}
Pose6 = tuple[float, float, float, float, float, float]


@dataclass(slots=True)
class Encoder:
    kind: str = "off"  # off, pulse, set
    mode: int = 0  # decoder type (pulse) or range id (set)
    pins: tuple[int, ...] = ()
    count: int = 0
    last: tuple[bool, bool] = (False, False)

    @property
    def span(self) -> int:
        return ENCODER_RANGES[self.mode] if self.kind == "set" else 1 << 32

    def wrap(self, n: int) -> int:
        if self.kind == "set" and self.mode != 0:
            return n % self.span
        return (n + (1 << 31)) % (1 << 32) - (1 << 31)  # 32-bit signed

    def step(self, a: bool, b: bool) -> None:
        pa, pb = self.last
        self.last = (a, b)
        m = self.mode
        if m == 1:  # quadrature: 4 counts per cycle, sign from the phase order
            if a != pa or b != pb:
                forward = (a != pb) if a != pa else (b == pa)
                self.count = self.wrap(self.count + (1 if forward else -1))
        elif (m == 2 and a != pa) or (m == 3 and a and not pa) or (m == 4 and pa and not a):
            self.count = self.wrap(self.count + 1)


@dataclass(slots=True)
class Conveyor:
    kind: str
    frame: Pose6
    ticks: float
    rotate_tool: bool
    encoder: int
    start: int


@dataclass(slots=True)
class PathOffset:
    enabled: bool = False
    target: Pose6 = IDENTITY
    kind: str = "base"
    value: Pose6 = IDENTITY  # after the alpha filter
    alpha: float = 1.0
    max_translation: float = math.inf
    max_rotation: float = math.inf


@dataclass(slots=True)
class FrameTracking:
    name: str
    start: Pose6


class Tracking:
    """Encoders, conveyor tracking, path offsets, world model of ``ScriptApi``."""

    SCRIPT_API = (
        "get_target_tcp_pose_along_path", "get_target_tcp_speed_along_path",
        "path_offset_enable", "path_offset_disable", "path_offset_set", "path_offset_get",
        "path_offset_configure", "encoder_configure", "encoder_set_tick_count",
        "encoder_get_tick_count", "encoder_range", "track_conveyor", "stop_conveyor_tracking",
        "world_model", "world_robot", "frame_tracking",
    )  # fmt: skip
    """The methods of ``rtde_emu.script.RobotApi`` this part answers."""

    def __init__(self, core: RobotCore) -> None:
        self._c = core
        self.reset()

    def reset(self) -> None:
        """As at boot (also ``emu reset``): no tracking, encoders off, an empty world model."""
        self.encoders = [Encoder(), Encoder()]
        self.conveyor: Conveyor | None = None
        self.path_offset = PathOffset()
        self.frame_tracked: FrameTracking | None = None
        self.world = WorldModel()
        self._q_sent: np.ndarray | None = None
        self._qd_sent = np.zeros(6)
        self._memo: tuple[object, list[float], tuple[float, ...]] | None = None

    # ---- per tick
    def tick(self, running: bool) -> None:
        regs = self._c.registers
        for enc in self.encoders:
            if enc.kind == "pulse":
                a, b = (bool(regs.digital_in >> pin & 1) for pin in enc.pins)
                enc.step(a, b)
        if not running:
            if self.tracking_active:  # trackings end with the program; the arm stays put
                self._settle_tracking()
                self._clear_tracking()
            if self.world.frames:
                self.world.clear()

    @property
    def tracking_active(self) -> bool:
        return (
            self.conveyor is not None or self.path_offset.enabled or self.frame_tracked is not None
        )

    def apply_offsets(self) -> None:
        """After the motion step: send the arm the programmed TCP moved by the offsets."""
        if not self.tracking_active:
            self._q_sent = None
            self._memo = None
            return
        c = self._c
        if not c.modes.can_move and self._q_sent is not None:
            c.plant.set_joint_target(self._q_sent, np.zeros(6), np.zeros(6))  # hold
            return
        arm = c.arm
        q_prog = arm.target_q
        key = (q_prog.tobytes(), arm.tcp)
        if self._memo is not None and self._memo[0] == key:
            tcp = self._memo[1]  # the programmed arm has not moved: no FK
        else:
            tcp = list(kin.fk_tcp(c.model, q_prog, arm.tcp))
        moved = self._offset_pose(tcp)
        if self._memo is not None and self._memo[0] == key and self._memo[2] == moved:
            q = self._q_sent  # nor has the offset: no IK (an arm at rest, a fixed offset)
        else:
            near = q_prog if self._q_sent is None else self._q_sent
            q = kin.ik_nearest(c.model, moved, near, tcp=arm.tcp)
        self._memo = None if q is None else (key, tcp, moved)
        if q is None:
            c.later(lambda: c.enter_protective_stop("Tracking offset leads out of reach"))
            self._clear_tracking()
            return
        qd = (q - (self._q_sent if self._q_sent is not None else q)) / TICK_S
        self._q_sent = q
        self._qd_sent = qd
        c.plant.set_joint_target(q, qd, np.zeros(6))

    def _offset_pose(self, tcp: list[float]) -> Pose6:
        pose: Pose6 = tuple(tcp)  # type: ignore[assignment]
        if self.conveyor is not None:
            pose = self._conveyor_offset(self.conveyor, pose)
        if self.frame_tracked is not None:
            now = self.world.world_pose(self.frame_tracked.name, self.world_robot())
            delta = spatial.pose_trans(now, spatial.pose_inv(self.frame_tracked.start))
            pose = spatial.pose_trans(delta, pose)
        po = self.path_offset
        if po.enabled:
            po.value = _filtered(po.value, _clamped(po.target, po), po.alpha)
            if po.kind == "tcp" or po.kind == "motion":
                pose = spatial.pose_trans(pose, po.value)
            else:
                rot = spatial.matmul(
                    spatial.rotvec_to_matrix(po.value[3:6]), spatial.rotvec_to_matrix(pose[3:6])
                )
                r = spatial.matrix_to_rotvec(rot)
                pose = (pose[0] + po.value[0], pose[1] + po.value[1], pose[2] + po.value[2],
                        r[0], r[1], r[2])  # fmt: skip
        return pose

    def _conveyor_offset(self, cv: Conveyor, pose: Pose6) -> Pose6:
        ticks = self.encoders[cv.encoder].count - cv.start
        if cv.kind == "linear":
            d = cv.frame[0:3]
            n = math.sqrt(sum(x * x for x in d)) or 1.0
            s = ticks / cv.ticks
            return (pose[0] + d[0] / n * s, pose[1] + d[1] / n * s, pose[2] + d[2] / n * s,
                    pose[3], pose[4], pose[5])  # fmt: skip
        angle = 2.0 * math.pi * ticks / cv.ticks
        axis = spatial.apply(spatial.rotvec_to_matrix(cv.frame[3:6]), (0.0, 0.0, 1.0))
        rot = spatial.rotvec_to_matrix((axis[0] * angle, axis[1] * angle, axis[2] * angle))
        rel = (pose[0] - cv.frame[0], pose[1] - cv.frame[1], pose[2] - cv.frame[2])
        p = spatial.apply(rot, rel)
        r = pose[3:6]
        if cv.rotate_tool:
            r = spatial.matrix_to_rotvec(spatial.matmul(rot, spatial.rotvec_to_matrix(pose[3:6])))
        return (p[0] + cv.frame[0], p[1] + cv.frame[1], p[2] + cv.frame[2], r[0], r[1], r[2])

    def _settle_tracking(self, decel: float = 20.0) -> None:
        """The offset becomes part of the programmed position; the arm decelerates from the
        speed the tracking gave it with ``decel`` rad/s^2 (the functions' ``a``)."""
        arm = self._c.arm
        if self._q_sent is not None:
            arm.halt_at(self._q_sent)
            arm.target_qd = np.array(self._qd_sent)  # moving as the tracking moved it
            arm.begin_stop(decel)
        self._q_sent = None

    def _clear_tracking(self) -> None:
        self.conveyor = None
        self.path_offset = PathOffset()
        self.frame_tracked = None
        self._q_sent = None

    # ---- path along / offsets
    def get_target_tcp_pose_along_path(self) -> list[float]:
        return list(self._c.snapshot().target_TCP_pose)

    def get_target_tcp_speed_along_path(self) -> list[float]:
        return list(self._c.snapshot().target_TCP_speed)

    def path_offset_enable(self) -> None:
        po = self.path_offset
        po.enabled = True

    def path_offset_disable(self, a: float) -> None:
        if self.path_offset.enabled:
            self._settle_others(lambda: setattr(self, "path_offset", PathOffset()), a)

    def path_offset_set(self, offset: list[float], kind: str) -> None:
        po = self.path_offset
        if not po.enabled:
            raise RobotApiError("path_offset_set: call path_offset_enable() first")
        if kind != po.kind:
            po.value = IDENTITY
        po.kind = kind
        po.target = tuple(float(x) for x in offset)  # type: ignore[assignment]

    def path_offset_get(self, kind: str) -> list[float]:
        po = self.path_offset
        if not po.enabled:
            return list(IDENTITY)
        return list(po.value)

    def path_offset_configure(self, **settings: float) -> None:
        for key, value in settings.items():
            setattr(self.path_offset, key, float(value))

    def _settle_others(self, clear: object, decel: float = 20.0) -> None:
        """Stop one tracking: settle the arm where it is, keep the others going."""
        self._settle_tracking(decel)
        assert callable(clear)
        clear()
        if self.tracking_active:  # the remaining offsets start from here
            if self.conveyor is not None:
                self.conveyor.start = self.encoders[self.conveyor.encoder].count
            if self.frame_tracked is not None:
                ft = self.frame_tracked
                ft.start = self.world.world_pose(ft.name, self.world_robot())
            po = self.path_offset
            po.value = po.target = IDENTITY

    # ---- encoders and conveyors
    def encoder_configure(self, index: int, kind: str, mode: int, pins: Sequence[int]) -> None:
        enc = self.encoders[index]
        enc.kind = "off" if kind == "pulse" and mode == 0 else kind
        enc.mode = mode
        enc.pins = tuple(pins)
        enc.count = 0
        regs = self._c.registers
        enc.last = tuple(bool(regs.digital_in >> p & 1) for p in pins) if pins else (False, False)  # type: ignore[assignment]

    def encoder_set_tick_count(self, index: int, count: int) -> None:
        enc = self.encoders[index]
        if enc.kind != "set":
            raise RobotApiError(
                f"encoder {index} is not configured for set tick count "
                "(encoder_enable_set_tick_count)"
            )
        if not 0 <= count < enc.span and enc.mode != 0:
            raise RobotApiError(
                f"encoder {index}: tick count {count} outside its range 0..{enc.span - 1}"
            )
        enc.count = enc.wrap(count)

    def encoder_get_tick_count(self, index: int) -> float:
        return float(self.encoders[index].count)

    def encoder_range(self, index: int) -> int:
        return self.encoders[index].span

    def track_conveyor(
        self, kind: str, frame: list[float], ticks: float, rotate_tool: bool, encoder: int
    ) -> None:
        start = self.encoders[encoder].count
        self.conveyor = Conveyor(kind, tuple(frame), ticks, rotate_tool, encoder, start)  # type: ignore[arg-type]

    def stop_conveyor_tracking(self, a: float) -> None:
        if self.conveyor is not None:
            self._settle_others(lambda: setattr(self, "conveyor", None), a)

    # ---- world model
    def world_model(self) -> WorldModel:
        return self.world

    def world_robot(self) -> Robot:
        c = self._c
        flange = kin.fk_tcp(c.model, c.snapshot().actual_q)
        return Robot(tuple(flange), tuple(c.arm.tcp))

    def frame_tracking(self, frame: str | None) -> None:
        if frame is None:
            if self.frame_tracked is not None:
                self._settle_others(lambda: setattr(self, "frame_tracked", None))
            return
        self.frame_tracked = FrameTracking(frame, self.world.world_pose(frame, self.world_robot()))


def _clamped(p: Pose6, po: PathOffset) -> Pose6:
    t = max(abs(p[0]), abs(p[1]), abs(p[2]))
    r = math.sqrt(p[3] * p[3] + p[4] * p[4] + p[5] * p[5])
    ft = min(1.0, po.max_translation / t) if t > 0 else 1.0
    fr = min(1.0, po.max_rotation / r) if r > 0 else 1.0
    return (p[0] * ft, p[1] * ft, p[2] * ft, p[3] * fr, p[4] * fr, p[5] * fr)


def _filtered(old: Pose6, new: Pose6, alpha: float) -> Pose6:
    if alpha >= 1.0:
        return new
    return tuple(o + alpha * (n - o) for o, n in zip(old, new, strict=True))  # type: ignore[return-value]
