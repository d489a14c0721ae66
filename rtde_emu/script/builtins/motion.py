"""Module motion of the script manual: moves, streaming motion, stops, force and freedrive
modes, path offsets and conveyor tracking."""

from __future__ import annotations

from collections.abc import Generator

from rtde_emu.script.api import RobotApi
from rtde_emu.script.builtins._base import (
    Args,
    Builtin,
    SyncImpl,
    index_in,
    int_in,
    motion_target,
    number_in,
    params,
    pose,
    setting,
    wait_motion,
)
from rtde_emu.script.errors import ScriptValueError
from rtde_emu.script.values import (
    Pose,
    from_floats,
    to_bool,
    to_float,
    to_int,
    to_pose_list,
    to_vector,
    to_whole,
)

# OptiMove (optimovej/optimovel, PolyScope 5.21+): a and v are fractions (0, 1] of what the
# arm can do. The emulator maps them onto movej/movel with these maxima (its own choice: UR
# does not publish the scale): 3.14 rad/s and 15 rad/s^2 in joint space, 1 m/s and 5 m/s^2
# for the tool.
OPTIMOVE_JOINT_MAX = (15.0, 3.14)  # (acceleration, speed)
OPTIMOVE_TOOL_MAX = (5.0, 1.0)

ENCODER_RANGES = {0: 1 << 32, 1: 1 << 8, 2: 1 << 16, 3: 1 << 24, 4: 1 << 32}
"""``range_id`` of encoder_enable_set_tick_count -> ticks before the count wraps."""
PATH_OFFSET_TYPES = {1: "base", 2: "tcp", 3: "motion", 4: "world"}


def _floats(a: Args, *names: str) -> list[float]:
    return [to_float(a[i], n) for i, n in enumerate(names, start=1)]


def _movej(api: RobotApi, a: Args) -> Generator[None, None, None]:
    target, is_pose = motion_target(a[0])
    yield from wait_motion(api.movej(target, is_pose, *_floats(a, "a", "v", "t", "r")))


def _movel(api: RobotApi, a: Args) -> Generator[None, None, None]:
    target, is_pose = motion_target(a[0])
    yield from wait_motion(api.movel(target, is_pose, *_floats(a, "a", "v", "t", "r")))


def _movep(api: RobotApi, a: Args) -> Generator[None, None, None]:
    """movep(pose, a, v, r): tool-space move; with r > 0 it blends into the next move."""
    target, is_pose = motion_target(a[0])
    yield from wait_motion(api.movep(target, is_pose, *_floats(a, "a", "v", "r")))


def _movec(api: RobotApi, a: Args) -> Generator[None, None, None]:
    """movec(pose_via, pose_to, a, v, r, mode): circular arc; joint vectors are FK'd first."""
    points = []
    for value in (a[0], a[1]):
        target, is_pose = motion_target(value)
        points.append(target if is_pose else api.get_forward_kin(target, None))
    acc, vel, r = (to_float(a[i], n) for i, n in ((2, "a"), (3, "v"), (4, "r")))
    # UR's External Control script passes raw_point[15] / MULT_jointstate (a float)
    mode = to_whole(a[5], "mode")
    if mode not in (0, 1):
        raise ScriptValueError(f"movec: mode must be 0 or 1, got {mode}")
    yield from wait_motion(api.movec(points[0], points[1], acc, vel, r, mode))


def _fraction(v: object, what: str) -> float:
    f = to_float(v, what)
    if not 0.0 < f <= 1.0:
        raise ScriptValueError(f"{what} must be a fraction in (0, 1], got {f}")
    return f


def _optimovej(api: RobotApi, a: Args) -> Generator[None, None, None]:
    target, is_pose = motion_target(a[0])
    acc = _fraction(a[1], "a") * OPTIMOVE_JOINT_MAX[0]
    vel = _fraction(a[2], "v") * OPTIMOVE_JOINT_MAX[1]
    yield from wait_motion(api.movej(target, is_pose, acc, vel, 0.0, to_float(a[3], "r")))


def _optimovel(api: RobotApi, a: Args) -> Generator[None, None, None]:
    target, is_pose = motion_target(a[0])
    acc = _fraction(a[1], "a") * OPTIMOVE_TOOL_MAX[0]
    vel = _fraction(a[2], "v") * OPTIMOVE_TOOL_MAX[1]
    # a path the joints cannot make at these speeds is slowed until they can, as for movel
    yield from wait_motion(api.movel(target, is_pose, acc, vel, 0.0, to_float(a[3], "r")))


def _stopj(api: RobotApi, a: Args) -> Generator[None, None, None]:
    yield from wait_motion(api.stopj(to_float(a[0], "a")))


def _stopl(api: RobotApi, a: Args) -> Generator[None, None, None]:
    """stopl(a, aRot=a): the rotational deceleration follows the linear one in the emulator."""
    if not isinstance(a[1], str):
        to_float(a[1], "aRot")
    yield from wait_motion(api.stopl(to_float(a[0], "a")))


def _speedj(api: RobotApi, a: Args) -> Generator[None, None, None]:
    qd = to_vector(a[0], 6, "qd")
    yield from wait_motion(api.speedj(qd, to_float(a[1], "a"), to_float(a[2], "t")))


def _speedl(api: RobotApi, a: Args) -> Generator[None, None, None]:
    xd = to_vector(a[0], 6, "xd")
    acc = to_float(a[1], "a")
    a_rot = acc if isinstance(a[3], str) else to_float(a[3], "aRot")
    yield from wait_motion(api.speedl(xd, acc, to_float(a[2], "t"), a_rot))


def _servo_args(a: Args) -> list[float]:
    return [to_float(a[i], n) for i, n in enumerate(("a", "v", "t", "lookahead_time", "gain"), 1)]


def _servoj(api: RobotApi, a: Args) -> Generator[None, None, None]:
    yield from wait_motion(api.servoj(to_vector(a[0], 6, "q"), *_servo_args(a)))


def _servol(api: RobotApi, a: Args) -> Generator[None, None, None]:
    """servol: the pose's IK solution nearest the current joints, servoed in joint space."""
    q = api.get_inverse_kin(to_pose_list(a[0], "pose"), None, 1e-10, 1e-10, None)
    yield from wait_motion(api.servoj(q, *_servo_args(a)))


def _servoc(api: RobotApi, a: Args) -> Generator[None, None, None]:
    target = to_pose_list(a[0], "pose")
    yield from wait_motion(api.servoc(target, *_floats(a, "a", "v", "r")))


def _direct_torque(api: RobotApi, a: Args) -> Generator[None, None, None]:
    """direct_torque(torque, friction_comp, viscous_scale, coulomb_scale): the torques for one
    cycle plus gravity compensation (controller/force.py); the compensation flags and scales are
    accepted, the emulated joints keep their damping (physics/mujoco_plant.py)."""
    h = api.direct_torque(to_vector(a[0], 6, "torque"), to_bool(a[1], "friction_comp"))
    yield from wait_motion(h)


def _set_pos(api: RobotApi, a: Args) -> None:
    api.set_pos(to_vector(a[0], 6, "q"))


# --- force mode, screw driving, freedrive ----------------------------------------------------


def _force_mode(api: RobotApi, a: Args) -> None:
    frame = to_pose_list(a[0], "task_frame")
    selection = [int(x) for x in to_vector(a[1], 6, "selection_vector")]
    if any(x not in (0, 1) for x in selection):
        raise ScriptValueError("force_mode: selection_vector elements must be 0 or 1")
    kind = to_whole(a[3], "type")  # 2.0 from UR's External Control script
    if kind not in (1, 2, 3):
        raise ScriptValueError(f"force_mode: type must be 1, 2 or 3, got {a[3]}")
    api.force_mode(
        frame, selection, to_vector(a[2], 6, "wrench"), kind, to_vector(a[4], 6, "limits")
    )


def _free_axes(v: object) -> list[int]:
    axes = [int(x) for x in to_vector(v, 6, "freeAxes")]
    if any(x not in (0, 1) for x in axes):
        raise ScriptValueError("freedrive_mode: freeAxes elements must be 0 or 1")
    return axes


def _feature(api: RobotApi, v: object) -> list[float]:
    """The freedrive feature: a pose, or "base" / "tool" for those frames."""
    if isinstance(v, str):
        name = v.strip().lower()
        if name == "base":
            return [0.0] * 6
        if name == "tool":
            return api.get_actual_tcp_pose()
        raise ScriptValueError(
            f'freedrive_mode: feature must be a pose, "base" or "tool", got {v!r}'
        )
    return to_pose_list(v, "feature")


def _freedrive(api: RobotApi, a: Args) -> None:
    api.freedrive_mode(True, _free_axes(a[0]), _feature(api, a[1]))


def _screw_driving(api: RobotApi, a: Args) -> None:
    f = to_float(a[0], "f")
    v_limit = to_float(a[1], "v_limit")
    if v_limit <= 0:
        raise ScriptValueError(f"screw_driving: v_limit must be positive, got {v_limit}")
    api.configure("screw_driving", (f, v_limit))


def _tool_wrench_limit(api: RobotApi, a: Args) -> None:
    frame = to_pose_list(a[0], "frame_offset")
    limits = [to_float(a[i], n) for i, n in enumerate(("Fx", "Fy", "Fz", "Mx", "My", "Mz"), 1)]
    if any(x < 0 for x in limits):
        raise ScriptValueError("tool_wrench_limit_set: limits must not be negative")
    api.configure("tool_wrench_limit", (tuple(frame), tuple(limits)))


def _get(name: str) -> SyncImpl:
    def impl(api: RobotApi, a: Args) -> object:
        return api.get_setting(name)

    return impl


def _jerk_gain(api: RobotApi, a: Args) -> None:
    api.configure("jerk_gain_scaling", number_in(a[0], 0.1, 1.0, "gain"))


def _motion_version(api: RobotApi, a: Args) -> None:
    v = to_int(a[0], "version")
    if v not in (0, 1):
        raise ScriptValueError(f"motion_version_set: version must be 0 or 1, got {v}")
    api.configure("motion_version", v)


def _hardness(api: RobotApi, a: Args) -> None:
    kind = to_int(a[0], "type")
    if kind not in (0, 1):
        raise ScriptValueError(
            f"set_safety_mode_transition_hardness: type must be 0 or 1, got {kind}"
        )
    api.configure("safety_mode_transition_hardness", kind)


def _pause_on_error_code(api: RobotApi, a: Args) -> None:
    code = to_int(a[0], "code")
    argument = None if a[1] is None else to_int(a[1], "argument")
    api.configure("pause_on_error_code", (code, argument))


def _deviation_warning(api: RobotApi, a: Args) -> None:
    api.configure(
        "position_deviation_warning",
        (to_bool(a[0], "enabled"), number_in(a[1], 0.0, 1.0, "threshold")),
    )


def _reset_revolution_counter(api: RobotApi, a: Args) -> None:
    api.configure("revolution_counter_q_near", tuple(to_vector(a[0], 6, "qNear")))


# --- path offset -----------------------------------------------------------------------------


def _offset_type(v: object) -> str:
    t = to_int(v, "type")
    if t not in PATH_OFFSET_TYPES:
        raise ScriptValueError(
            f"path offset type must be 1 (base), 2 (tcp), 3 (motion) or 4 (world), got {t}"
        )
    return PATH_OFFSET_TYPES[t]


def _path_offset_set(api: RobotApi, a: Args) -> None:
    api.path_offset_set(to_pose_list(a[0], "offset"), _offset_type(a[1]))


def _path_offset_get(api: RobotApi, a: Args) -> Pose:
    return pose(api.path_offset_get(_offset_type(a[0])))


def _path_offset_disable(api: RobotApi, a: Args) -> None:
    acc = to_float(a[0], "a")
    if acc <= 0:
        raise ScriptValueError(f"path_offset_disable: a must be positive, got {acc}")
    api.path_offset_disable(acc)


def _path_offset_alpha(api: RobotApi, a: Args) -> None:
    alpha = to_float(a[0], "alpha")
    if not 0.0 < alpha <= 1.0:
        raise ScriptValueError(
            f"path_offset_set_alpha_filter: alpha must be in (0, 1], got {alpha}"
        )
    api.path_offset_configure(alpha=alpha)


def _path_offset_max(api: RobotApi, a: Args) -> None:
    trans, rot = to_float(a[0], "transLimit"), to_float(a[1], "rotLimit")
    if trans < 0 or rot < 0:
        raise ScriptValueError("path_offset_set_max_offset: limits must not be negative")
    api.path_offset_configure(max_translation=trans, max_rotation=rot)


# --- encoders and conveyor tracking ----------------------------------------------------------


def _encoder(v: object) -> int:
    return index_in(v, 2, "encoder_index")


def _decoder_type(v: object) -> int:
    t = to_int(v, "decoder_type")
    if t not in (0, 1, 2, 3, 4):
        raise ScriptValueError(f"decoder type must be 0..4, got {t}")
    return t


def _encoder_pulse_decode(api: RobotApi, a: Args) -> None:
    pins = (int_in(a[2], 8, 11, "A"), int_in(a[3], 8, 11, "B"))
    api.encoder_configure(_encoder(a[0]), "pulse", _decoder_type(a[1]), pins)


def _range_id(v: object) -> int:
    r = to_int(v, "range_id")
    if r not in ENCODER_RANGES:
        raise ScriptValueError(f"range_id must be 0..4, got {r}")
    return r


def _encoder_set_tick_count_mode(api: RobotApi, a: Args) -> None:
    api.encoder_configure(_encoder(a[0]), "set", _range_id(a[1]), ())


def _encoder_set(api: RobotApi, a: Args) -> None:
    api.encoder_set_tick_count(_encoder(a[0]), to_int(a[1], "count"))


def _encoder_get(api: RobotApi, a: Args) -> float:
    return float(api.encoder_get_tick_count(_encoder(a[0])))


def _encoder_unwind(api: RobotApi, a: Args) -> float:
    """A tick difference corrected for one wrap of the encoder's range."""
    span = float(api.encoder_range(_encoder(a[0])))
    d = to_float(a[1], "delta_tick_count")
    if d > span / 2:
        return d - span
    if d < -span / 2:
        return d + span
    return d


def _conveyor_pulse_decode(api: RobotApi, a: Args) -> None:
    """Deprecated form of encoder_enable_pulse_decode for encoder 0 on inputs 0..3."""
    pins = (int_in(a[1], 0, 3, "A"), int_in(a[2], 0, 3, "B"))
    api.encoder_configure(0, "pulse", _decoder_type(a[0]), pins)


def _set_conveyor_tick_count(api: RobotApi, a: Args) -> None:
    """Deprecated: encoder 0 as a set-tick-count encoder of the given resolution."""
    api.encoder_configure(0, "set", _range_id(a[1]), ())
    api.encoder_set_tick_count(0, to_int(a[0], "tick_count"))


def _positive(v: object, what: str) -> float:
    x = to_float(v, what)
    if x == 0:
        raise ScriptValueError(f"{what} must not be zero")
    return x


def _track_linear(api: RobotApi, a: Args) -> None:
    direction = to_pose_list(a[0], "direction")
    ticks = _positive(a[1], "ticks_per_meter")
    api.track_conveyor("linear", direction, ticks, False, _encoder(a[2]))


def _track_circular(api: RobotApi, a: Args) -> None:
    center = to_pose_list(a[0], "center")
    ticks = _positive(a[1], "ticks_per_revolution")
    api.track_conveyor("circular", center, ticks, to_bool(a[2], "rotate_tool"), _encoder(a[3]))


def _stop_tracking(api: RobotApi, a: Args) -> None:
    acc = to_float(a[0], "a")
    if acc <= 0:
        raise ScriptValueError(f"stop_conveyor_tracking: a must be positive, got {acc}")
    api.stop_conveyor_tracking(acc)


_SERVO_DEFAULTS = dict(a=0.0, v=0.0, t=0.002, lookahead_time=0.1, gain=300)
_SERVO = ("q", "a", "v", "t", "lookahead_time", "gain")
_ZERO_POSE = Pose((0.0, 0.0, 0.0, 0.0, 0.0, 0.0))

BUILTINS: tuple[Builtin, ...] = (
    Builtin("movej", params("q", "a", "v", "t", "r", a=1.4, v=1.05, t=0, r=0), _movej, True),
    Builtin("movel", params("pose", "a", "v", "t", "r", a=1.2, v=0.25, t=0, r=0), _movel, True),
    Builtin("movep", params("pose", "a", "v", "r", a=1.2, v=0.25, r=0), _movep, True),
    Builtin(
        "movec",
        params("pose_via", "pose_to", "a", "v", "r", "mode", a=1.2, v=0.25, r=0, mode=0),
        _movec,
        True,
    ),
    Builtin("optimovej", params("q", "a", "v", "r", a=0.3, v=0.3, r=0), _optimovej, True),
    Builtin("optimovel", params("pose", "a", "v", "r", a=0.3, v=0.3, r=0), _optimovel, True),
    Builtin("stopj", params("a"), _stopj, True),
    Builtin("stopl", params("a", "aRot", aRot="a"), _stopl, True),
    Builtin("speedj", params("qd", "a", "t", a=1.4, t=0.0), _speedj, True),
    Builtin("speedl", params("xd", "a", "t", "aRot", a=1.2, t=0.0, aRot="a"), _speedl, True),
    Builtin("servoj", params(*_SERVO, **_SERVO_DEFAULTS), _servoj, True),
    Builtin("servol", params("pose", *_SERVO[1:], **_SERVO_DEFAULTS), _servol, True),
    Builtin("servoc", params("pose", "a", "v", "r", a=1.2, v=0.25, r=0.0), _servoc, True),
    Builtin(
        "direct_torque",
        params("torque", "friction_comp", "viscous_scale", "coulomb_scale",
               friction_comp=True, viscous_scale=(1.0,) * 6, coulomb_scale=(1.0,) * 6),
        _direct_torque,
        True,
    ),
    Builtin("set_pos", params("q"), _set_pos),
    # force mode and screw driving (see the controller for what each changes)
    Builtin(
        "force_mode",
        params("task_frame", "selection_vector", "wrench", "type", "limits"),
        _force_mode,
    ),
    Builtin("end_force_mode", (), lambda api, a: api.end_force_mode()),
    Builtin(
        "force_mode_set_damping",
        params("damping"),
        lambda api, a: api.force_mode_set_damping(to_float(a[0], "damping")),
    ),
    Builtin(
        "force_mode_set_gain_scaling",
        params("scaling"),
        lambda api, a: api.force_mode_set_gain_scaling(to_float(a[0], "scaling")),
    ),
    Builtin("force_mode_get_damping", (), _get("force_mode_damping")),
    Builtin("force_mode_get_gain_scaling", (), _get("force_mode_gain_scaling")),
    Builtin("screw_driving", params("f", "v_limit"), _screw_driving),
    Builtin("end_screw_driving", (), setting("screw_driving", None)),
    Builtin(
        "tool_wrench_limit_set",
        params("frame_offset", "Fx", "Fy", "Fz", "Mx", "My", "Mz"),
        _tool_wrench_limit,
    ),
    Builtin("tool_wrench_limit_disable", (), setting("tool_wrench_limit", None)),
    # freedrive
    Builtin("teach_mode", (), lambda api, a: api.teach_mode(True)),
    Builtin("end_teach_mode", (), lambda api, a: api.teach_mode(False)),
    Builtin(
        "freedrive_mode",
        params("freeAxes", "feature", freeAxes=(1, 1, 1, 1, 1, 1), feature=_ZERO_POSE),
        _freedrive,
    ),
    Builtin(
        "freedrive_mode_no_incorrect_payload_check",
        (),
        lambda api, a: api.freedrive_mode(True, [1] * 6, [0.0] * 6),
    ),
    Builtin(
        "end_freedrive_mode", (), lambda api, a: api.freedrive_mode(False, [0] * 6, [0.0] * 6)
    ),
    Builtin("get_freedrive_status", (), lambda api, a: int(api.get_freedrive_status())),
    # motion settings
    Builtin("jerk_gain_scaling_set", params("gain"), _jerk_gain),
    Builtin("jerk_gain_scaling_get", (), _get("jerk_gain_scaling")),
    Builtin("motion_version_set", params("version"), _motion_version),
    Builtin("motion_version_get", (), _get("motion_version")),
    Builtin("set_safety_mode_transition_hardness", params("type"), _hardness),
    Builtin("pause_on_error_code", params("code", "argument", argument=None), _pause_on_error_code),
    Builtin(
        "position_deviation_warning",
        params("enabled", "threshold", threshold=0.8),
        _deviation_warning,
    ),
    Builtin(
        "reset_revolution_counter",
        params("qNear", qNear=(0.0,) * 6),
        _reset_revolution_counter,
    ),
    Builtin(
        "get_target_tcp_pose_along_path",
        (),
        lambda api, a: pose(api.get_target_tcp_pose_along_path()),
    ),
    Builtin(
        "get_target_tcp_speed_along_path",
        (),
        lambda api, a: from_floats(api.get_target_tcp_speed_along_path()),
    ),
    # path offset
    Builtin("path_offset_enable", (), lambda api, a: api.path_offset_enable()),
    Builtin("path_offset_disable", params("a", a=20), _path_offset_disable),
    Builtin("path_offset_set", params("offset", "type"), _path_offset_set),
    Builtin("path_offset_get", params("type"), _path_offset_get),
    Builtin("path_offset_set_alpha_filter", params("alpha"), _path_offset_alpha),
    Builtin("path_offset_set_max_offset", params("transLimit", "rotLimit"), _path_offset_max),
    # encoders and conveyor tracking
    Builtin(
        "encoder_enable_pulse_decode",
        params("encoder_index", "decoder_type", "A", "B"),
        _encoder_pulse_decode,
    ),
    Builtin(
        "encoder_enable_set_tick_count",
        params("encoder_index", "range_id"),
        _encoder_set_tick_count_mode,
    ),
    Builtin("encoder_set_tick_count", params("encoder_index", "count"), _encoder_set),
    Builtin("encoder_get_tick_count", params("encoder_index"), _encoder_get),
    Builtin(
        "encoder_unwind_delta_tick_count",
        params("encoder_index", "delta_tick_count"),
        _encoder_unwind,
    ),
    Builtin("conveyor_pulse_decode", params("type", "A", "B"), _conveyor_pulse_decode),
    Builtin(
        "set_conveyor_tick_count",
        params("tick_count", "absolute_encoder_resolution", absolute_encoder_resolution=0),
        _set_conveyor_tick_count,
    ),
    Builtin(
        "get_conveyor_tick_count", (), lambda api, a: int(api.encoder_get_tick_count(0))
    ),
    Builtin(
        "track_conveyor_linear",
        params("direction", "ticks_per_meter", "encoder_index", encoder_index=0),
        _track_linear,
    ),
    Builtin(
        "track_conveyor_circular",
        params("center", "ticks_per_revolution", "rotate_tool", "encoder_index",
               rotate_tool=False, encoder_index=0),
        _track_circular,
    ),
    Builtin("stop_conveyor_tracking", params("a", a=20), _stop_tracking),
)  # fmt: skip
