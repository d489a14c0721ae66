"""Inverse kinematics, Jacobian and singularity detection of the UR3e model."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.kinematics import (
    fk_flange,
    fk_tcp,
    ik_all,
    ik_nearest,
    jacobian,
    matrix_to_rotvec,
    pose_error,
    pose_to_matrix,
    singularity,
)
from rtde_emu.physics.kinematics import ik as ik_module
from rtde_emu.physics.kinematics.velocity import jacobian_dh, jacobian_ur
from rtde_emu.physics.robots import ARMS, UR3E, RobotModel

TWO_PI = 2.0 * math.pi


def _wrapped_diff(a: np.ndarray, b: np.ndarray) -> float:
    d = np.asarray(a) - np.asarray(b)
    return float(np.max(np.abs(d - TWO_PI * np.round(d / TWO_PI))))


def test_fk_of_every_ik_solution_reproduces_2000_random_poses() -> None:
    rng = np.random.default_rng(20240601)
    counts = []
    for _ in range(2000):
        q = rng.uniform(-math.pi, math.pi, 6)
        target = fk_flange(UR3E, q)
        sols = ik_all(UR3E, target, q6_free=q[5])
        counts.append(len(sols))
        assert 1 <= len(sols) <= 8
        for s in sols:
            pe, oe = pose_error(fk_flange(UR3E, s), target)
            assert pe < 1e-9 and oe < 1e-9
        assert min(_wrapped_diff(s, q) for s in sols) < 1e-7  # the generating q is among them
    assert max(counts) == 8  # generic poses have all eight branches


def test_ik_nearest_returns_q_itself_when_q_near_is_q() -> None:
    rng = np.random.default_rng(7)
    tcp = (0.01, -0.02, 0.12, 0.1, -0.2, 0.3)
    for i in range(500):
        q = rng.uniform(-TWO_PI, TWO_PI, 6)
        pose = fk_tcp(UR3E, q, tcp if i % 2 else (0, 0, 0, 0, 0, 0))
        got = ik_nearest(UR3E, pose, q, tcp if i % 2 else (0, 0, 0, 0, 0, 0))
        assert got is not None
        assert np.max(np.abs(got - q)) < 1e-7  # unwrapped toward q, not just equal mod 2*pi


def test_ik_nearest_accepts_a_4x4_tcp_transform() -> None:
    q = np.array([0.4, -1.1, 1.3, -1.6, -1.2, 0.5])
    got = ik_nearest(UR3E, fk_flange(UR3E, q), q)
    assert got is not None and np.max(np.abs(got - q)) < 1e-9


def test_ik_nearest_picks_the_branch_nearest_q_near() -> None:
    q = np.array([0.4, -1.6, 1.0, -0.6, 1.2, 0.5])
    target = fk_flange(UR3E, q)
    others = [s for s in ik_all(UR3E, target) if _wrapped_diff(s, q) > 1e-6]
    assert len(others) == 7
    for other in others:
        near = other + 0.05  # a seed close to another branch selects that branch
        got = ik_nearest(UR3E, target, near)
        assert got is not None and _wrapped_diff(got, other) < 1e-7
        assert np.max(np.abs(got - near)) <= math.pi + 0.05


def test_ik_nearest_unwraps_toward_q_near_within_limits() -> None:
    q = np.array([0.4, -1.1, 1.3, -1.6, -1.2, 0.5])
    pose = fk_tcp(UR3E, q)
    near = q + np.array([-TWO_PI, TWO_PI, 0.0, TWO_PI, 0.0, 3 * TWO_PI])
    got = ik_nearest(UR3E, pose, near)
    assert got is not None
    assert np.max(np.abs(got - near)) < 1e-7
    assert abs(got[5] - (q[5] + 3 * TWO_PI)) < 1e-7  # wrist 3 unlimited


def _brute_force_nearest(sols: list[np.ndarray], near: np.ndarray) -> float:
    """Smallest Euclidean distance over all solutions and their in-limit 2*pi equivalents."""
    best = math.inf
    for s in sols:
        total = 0.0
        for j in range(6):
            cands = [s[j] + TWO_PI * k for k in range(-4, 5)]
            if j < 5:
                cands = [c for c in cands if -TWO_PI <= c <= TWO_PI]
            total += min((c - near[j]) ** 2 for c in cands)
        best = min(best, total)
    return math.sqrt(best)


def test_ik_nearest_minimises_euclidean_joint_distance_within_limits() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, 6)
        target = fk_flange(UR3E, q)
        near = rng.uniform(-7.5, 7.5, 6)  # partly outside the +-2*pi limits
        got = ik_nearest(UR3E, target, near)
        assert got is not None
        assert np.all(np.abs(got[:5]) <= TWO_PI + 1e-9)
        pe, oe = pose_error(fk_flange(UR3E, got), target)
        assert pe < 1e-9 and oe < 1e-9
        expected = _brute_force_nearest(ik_all(UR3E, target, q6_free=near[5]), near)
        assert float(np.linalg.norm(got - near)) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize(
    "pose",
    [
        (1.0, 0.0, 0.2, 0.0, math.pi, 0.0),  # beyond reach (UR3e ~0.5 m)
        (0.0, 0.0, 0.9, 0.0, 0.0, 0.0),  # above reach
        (0.0, 0.02, 0.3, 0.0, math.pi, 0.0),  # wrist point inside the shoulder cylinder
        (10.0, 0.0, 0.0, 0.0, 0.0, 0.0),  # URScript example movej(p[10,0,0,0,0,0])
    ],
)
def test_unreachable_pose_has_no_solution(pose: tuple[float, ...]) -> None:
    q_near = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
    assert ik_nearest(UR3E, pose, q_near) is None
    assert ik_all(UR3E, pose_to_matrix(pose)) == []


def test_loose_tolerance_accepts_a_near_miss_and_reports_it() -> None:
    # Stretch the arm fully along -x, then ask for 2 mm beyond: no exact solution exists.
    q = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    pose = np.array(fk_tcp(UR3E, q))
    beyond = pose.copy()
    beyond[0] -= 0.002
    assert ik_nearest(UR3E, beyond, q) is None
    got = ik_nearest(UR3E, beyond, q, max_position_error=0.005, max_orientation_error=0.01)
    assert got is not None
    pe, oe = pose_error(fk_flange(UR3E, got), pose_to_matrix(beyond))
    assert 0.0019 < pe <= 0.005 and oe <= 0.01
    assert ik_nearest(UR3E, beyond, q, max_position_error=0.001, max_orientation_error=0.01) is None


def test_wrist_singular_pose_keeps_wrist3_at_q_near() -> None:
    q = np.array([0.3, -1.2, 1.0, -0.5, 0.0, 0.7])  # q5 = 0: axes 4 and 6 aligned
    got = ik_nearest(UR3E, fk_tcp(UR3E, q), q)
    assert got is not None and np.max(np.abs(got - q)) < 1e-7


@given(
    arm=st.sampled_from(ARMS),
    q=st.lists(st.floats(-6.3, 6.3), min_size=6, max_size=6),
    tcp=st.lists(st.floats(-0.3, 0.3), min_size=6, max_size=6),
)
@settings(max_examples=300, deadline=None)
def test_the_closed_form_jacobian_of_every_arm_is_the_dh_product(
    arm: RobotModel, q: list[float], tcp: list[float]
) -> None:
    # the closed form (every tick of a tool-space move) against the link-by-link definition
    for t in (tcp, [0.0] * 6):
        diff = np.abs(jacobian_ur(arm, q, t) - jacobian_dh(arm, q, t))
        assert float(np.max(diff)) < 1e-12


@given(
    arm=st.sampled_from(ARMS),
    q=st.lists(st.floats(-6.3, 6.3), min_size=6, max_size=6),
)
@settings(max_examples=300, deadline=None)
def test_the_three_forms_of_the_forward_kinematics_agree_for_every_arm(
    arm: RobotModel, q: list[float]
) -> None:
    # matrices (planning), the scalar chain (the tick's readout) and the UR closed form (the
    # IK's check and the Jacobian): the same DH product, kept apart only for speed
    frames = kin.fk_frames(arm, q)
    assert np.array_equal(kin.fk_flange(arm, q), frames[5])
    offset = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    (x, y, z, *_), _, elbow = kin.tcp_readout(arm, q, (0.0,) * 6, kin.tcp_parts(offset))
    tcp_point = frames[5][:3, :3] @ offset[:3] + frames[5][:3, 3]
    assert np.allclose((x, y, z), tcp_point, rtol=0, atol=1e-14)
    assert np.allclose(elbow, frames[1][:3, 3], rtol=0, atol=1e-14)
    r, p = kin.ur_flange(arm, q)
    assert np.allclose(np.reshape(r, (3, 3)), frames[5][:3, :3], rtol=0, atol=1e-14)
    assert np.allclose(p, frames[5][:3, 3], rtol=0, atol=1e-14)
    s1, c1, z4, z5, o2, o3, o4, o5, o6, x6, y6 = kin.ur_frames(arm, q, True)
    assert r == (x6[0], y6[0], z5[0], x6[1], y6[1], z5[1], x6[2], y6[2], z5[2])  # to the bit
    assert kin.ur_frames(arm, q, False)[:9] == (s1, c1, z4, z5, o2, o3, o4, o5, o6)
    assert np.allclose((s1, -c1, 0.0), frames[0][:3, 2], rtol=0, atol=1e-14)
    for o, frame in zip((o2, o3, o4, o5, o6), frames[1:], strict=True):
        assert np.allclose(o, frame[:3, 3], rtol=0, atol=1e-14)
    assert np.allclose(z4, frames[3][:3, 2], rtol=0, atol=1e-14)
    assert np.allclose(z5, frames[4][:3, 2], rtol=0, atol=1e-14)


def test_jacobian_matches_finite_differences() -> None:
    q = np.array([0.3, -1.2, 1.0, -0.5, 0.8, 0.7])
    tcp = (0.01, 0.02, 0.1, 0.1, 0.2, 0.3)
    jac = jacobian(UR3E, q, tcp)
    tcp_m = pose_to_matrix(tcp)
    t0 = fk_flange(UR3E, q) @ tcp_m
    eps = 1e-7
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        t1 = fk_flange(UR3E, q + dq) @ tcp_m
        col = np.concatenate(
            [
                (t1[:3, 3] - t0[:3, 3]) / eps,
                np.array(matrix_to_rotvec(t1[:3, :3] @ t0[:3, :3].T)) / eps,
            ]
        )
        assert np.max(np.abs(col - jac[:, i])) < 1e-6


@pytest.mark.parametrize(
    ("q", "expected"),
    [
        ((0.3, -1.2, 1.0, -0.5, 1.2, 0.7), None),
        ((0.3, -1.2, 1.0, -0.5, 0.004, 0.7), "wrist"),
        ((0.3, -1.2, 1.0, -0.5, math.pi, 0.7), "wrist"),
        ((0.3, -1.2, 0.003, -0.5, 1.2, 0.7), "elbow"),
        ((0.3, -0.6, math.pi, -0.5, 1.2, 0.7), "elbow"),
        # Wrist point straight above the base: the two shoulder branches merge.
        ((0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.5, 0.0), "shoulder"),
    ],
)
def test_singularity_names_the_degenerate_joint(q: tuple[float, ...], expected: str | None) -> None:
    assert singularity(UR3E, q) == expected


def test_shoulder_singular_pose_still_solves_nearest() -> None:
    q = np.array([0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.5, 0.0])
    assert singularity(UR3E, q) == "shoulder"
    got = ik_nearest(UR3E, fk_tcp(UR3E, q), q)
    assert got is not None and np.max(np.abs(got - q)) < 1e-7


def test_ik_nearest_is_fast() -> None:
    rng = np.random.default_rng(3)
    qs = rng.uniform(-math.pi, math.pi, (200, 6))
    poses = [fk_tcp(UR3E, q) for q in qs]
    per_call = math.inf
    for _ in range(3):  # best of three: the machine is shared
        t0 = time.perf_counter()
        for pose, q in zip(poses, qs, strict=True):
            ik_nearest(UR3E, pose, q)
        per_call = min(per_call, (time.perf_counter() - t0) / len(qs))
    print(f"\nik_nearest: {per_call * 1e6:.1f} us per call")
    assert per_call < 2e-3  # generous: shared CI machines; the target is well under 0.2 ms


def test_tcp_readout_matches_fk_jacobian_and_frames_over_random_states() -> None:
    from rtde_emu.physics.kinematics import fk_frames, jacobian, tcp_parts, tcp_readout

    rng = np.random.default_rng(7)
    for _ in range(500):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, 6)
        qd = rng.uniform(-3.0, 3.0, 6) * (rng.random() > 0.2)  # some at rest
        tcp = (*rng.uniform(-0.2, 0.2, 3), *rng.uniform(-3.0, 3.0, 3))
        pose, speed, elbow = tcp_readout(UR3E, tuple(q), tuple(qd), tcp_parts(tcp))
        assert np.allclose(pose, fk_tcp(UR3E, q, tcp), rtol=0, atol=1e-13)
        assert np.allclose(speed, jacobian(UR3E, q, tcp) @ qd, rtol=0, atol=1e-13)
        assert np.allclose(elbow, fk_frames(UR3E, q)[1][:3, 3], rtol=0, atol=1e-15)


def test_ik_nearest_on_the_followed_branch_equals_the_full_table(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The one-branch shortcut of ik_nearest returns exactly what the eight-row table gives.

    Near a solution (a path followed tick by tick), at random far references, near the wrist
    and elbow singularities and near the joint limits.
    """
    from rtde_emu.physics import kinematics as kin

    rng = np.random.default_rng(11)
    tcp = (0.0, 0.0, 0.15, 0.0, 0.0, 0.0)
    cases = []
    for k in range(3000):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, 6)
        if k % 5 == 0:
            q[4] = rng.uniform(-1e-3, 1e-3)  # wrist nearly singular
        if k % 7 == 0:
            q[2] = rng.uniform(-1e-3, 1e-3)  # elbow nearly stretched
        step = rng.uniform(0.0, 0.02, 6) if k % 3 else rng.uniform(-np.pi, np.pi, 6)
        cases.append((fk_tcp(UR3E, q, tcp), q + step))
    shortcut = ik_module.follow_branch
    used = []

    def counted(*args: object) -> object:
        out = shortcut(*args)  # type: ignore[arg-type]
        used.append(out is not None)
        return out

    monkeypatch.setattr(ik_module, "follow_branch", counted)
    fast = [kin.ik_nearest(UR3E, pose, near, tcp) for pose, near in cases]
    assert sum(used) > 1000  # the shortcut answered most near-path cases itself
    monkeypatch.setattr(ik_module, "follow_branch", lambda *a: None)
    full = [kin.ik_nearest(UR3E, pose, near, tcp) for pose, near in cases]
    taken = 0
    for a, b in zip(fast, full, strict=True):
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a, b)
            taken += 1
    assert taken > 2500
