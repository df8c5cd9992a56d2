"""Rotation conversions against scipy, edge cases at 0 and pi, and resampling in time."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from pipeline.geometry.rotations import (
    axis_angle_to_matrix,
    axis_angle_to_quaternion,
    euler_to_matrix,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    matrix_to_rotation_6d,
    quaternion_conjugate,
    quaternion_multiply,
    quaternion_to_axis_angle,
    quaternion_to_matrix,
    relative_rotation_angle,
    resample_linear,
    resample_rotations,
    resample_times,
    rotation_6d_to_matrix,
    slerp,
)

DTYPES = [torch.float32, torch.float64]
TOL = {torch.float32: 2e-5, torch.float64: 1e-10}


def random_axis_angle(n: int, seed: int = 0) -> np.ndarray:
    """(n,3) axis-angles with angles spread over [0, pi)."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return axis * rng.uniform(0.0, np.pi, size=(n, 1))


def unit_axes(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(n, 3))
    return axis / np.linalg.norm(axis, axis=1, keepdims=True)


@pytest.mark.parametrize("dtype", DTYPES)
def test_axis_angle_to_matrix_matches_scipy(dtype):
    aa = random_axis_angle(500)
    ours = axis_angle_to_matrix(torch.tensor(aa, dtype=dtype))
    assert ours.dtype == dtype
    np.testing.assert_allclose(
        ours.double().numpy(), Rotation.from_rotvec(aa).as_matrix(), atol=TOL[dtype]
    )


@pytest.mark.parametrize("dtype", DTYPES)
def test_conversions_batched_over_leading_dims(dtype):
    aa = torch.tensor(random_axis_angle(24), dtype=dtype).reshape(2, 3, 4, 3)
    matrix = axis_angle_to_matrix(aa)
    assert matrix.shape == (2, 3, 4, 3, 3)
    assert matrix_to_axis_angle(matrix).shape == (2, 3, 4, 3)
    assert matrix_to_quaternion(matrix).shape == (2, 3, 4, 4)
    assert matrix_to_rotation_6d(matrix).shape == (2, 3, 4, 6)
    np.testing.assert_allclose(
        matrix_to_axis_angle(matrix).numpy(), aa.numpy(), atol=TOL[dtype] * 10
    )


@pytest.mark.parametrize("dtype", DTYPES)
def test_matrix_to_axis_angle_matches_scipy(dtype):
    matrices = Rotation.random(500, random_state=3).as_matrix()
    ours = matrix_to_axis_angle(torch.tensor(matrices, dtype=dtype)).double().numpy()
    np.testing.assert_allclose(
        ours, Rotation.from_matrix(matrices).as_rotvec(), atol=TOL[dtype] * 10
    )


@pytest.mark.parametrize("dtype", DTYPES)
def test_quaternion_round_trips_match_scipy(dtype):
    rotations = Rotation.random(500, random_state=4)
    expected = rotations.as_quat(scalar_first=True)
    expected[expected[:, 0] < 0] *= -1  # ours has w >= 0
    from_matrix = matrix_to_quaternion(torch.tensor(rotations.as_matrix(), dtype=dtype))
    np.testing.assert_allclose(from_matrix.double().numpy(), expected, atol=TOL[dtype] * 10)
    from_aa = axis_angle_to_quaternion(torch.tensor(rotations.as_rotvec(), dtype=dtype))
    np.testing.assert_allclose(from_aa.double().numpy(), expected, atol=TOL[dtype] * 10)
    q = torch.tensor(expected, dtype=dtype)
    np.testing.assert_allclose(
        quaternion_to_matrix(q).double().numpy(), rotations.as_matrix(), atol=TOL[dtype]
    )
    np.testing.assert_allclose(
        quaternion_to_axis_angle(q).double().numpy(), rotations.as_rotvec(), atol=TOL[dtype] * 10
    )


def test_quaternion_product_is_rotation_composition():
    a, b = Rotation.random(100, random_state=5), Rotation.random(100, random_state=6)
    qa = torch.tensor(a.as_quat(scalar_first=True))
    qb = torch.tensor(b.as_quat(scalar_first=True))
    np.testing.assert_allclose(
        quaternion_to_matrix(quaternion_multiply(qa, qb)).numpy(), (a * b).as_matrix(), atol=1e-12
    )
    identity = quaternion_multiply(qa, quaternion_conjugate(qa))
    np.testing.assert_allclose(identity.numpy(), np.tile([1.0, 0, 0, 0], (100, 1)), atol=1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_identity_and_tiny_angles(dtype):
    zero = torch.zeros(3, dtype=dtype)
    np.testing.assert_array_equal(axis_angle_to_matrix(zero).numpy(), np.eye(3))
    np.testing.assert_array_equal(
        matrix_to_axis_angle(torch.eye(3, dtype=dtype)).numpy(), np.zeros(3)
    )
    np.testing.assert_array_equal(axis_angle_to_quaternion(zero).numpy(), [1.0, 0, 0, 0])
    for angle in [1e-9, 1e-6, 1e-3, 0.9e-2, 1.1e-2]:
        aa = unit_axes(50) * angle
        ours = axis_angle_to_matrix(torch.tensor(aa, dtype=dtype))
        np.testing.assert_allclose(
            ours.double().numpy(), Rotation.from_rotvec(aa).as_matrix(), atol=TOL[dtype]
        )
        # at small angles the axis-angle itself must be recovered to relative precision
        back = matrix_to_axis_angle(torch.tensor(Rotation.from_rotvec(aa).as_matrix(), dtype=dtype))
        assert np.abs(back.double().numpy() - aa).max() <= TOL[dtype] * max(angle, 1e-3) * 10


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("offset", [0.0, 1e-9, 1e-6, 1e-4, 1e-2])
def test_matrix_to_axis_angle_near_pi(dtype, offset):
    aa = unit_axes(200) * (np.pi - offset)
    matrices = torch.tensor(Rotation.from_rotvec(aa).as_matrix(), dtype=dtype)
    back = matrix_to_axis_angle(matrices).double().numpy()
    # at exactly pi the axis sign is free; otherwise it must match
    error = np.minimum(np.linalg.norm(back - aa, axis=1), np.linalg.norm(back + aa, axis=1))
    if offset > 1e-3:
        error = np.linalg.norm(back - aa, axis=1)
    assert error.max() < TOL[dtype] * 50
    np.testing.assert_allclose(
        axis_angle_to_matrix(torch.tensor(back)).numpy(),
        matrices.double().numpy(),
        atol=TOL[dtype] * 10,
    )


def test_gradients_finite_at_zero_and_correct():
    zero = torch.zeros(4, 3, dtype=torch.float64, requires_grad=True)
    axis_angle_to_matrix(zero).square().sum().backward()
    assert torch.isfinite(zero.grad).all()
    assert torch.autograd.gradcheck(
        axis_angle_to_matrix, (torch.zeros(2, 3, dtype=torch.float64, requires_grad=True),)
    )
    assert torch.autograd.gradcheck(
        axis_angle_to_quaternion, (torch.zeros(2, 3, dtype=torch.float64, requires_grad=True),)
    )
    aa = torch.tensor(random_axis_angle(6, seed=7), requires_grad=True)
    assert torch.autograd.gradcheck(axis_angle_to_matrix, (aa,))
    matrices = axis_angle_to_matrix(torch.tensor(random_axis_angle(6, seed=8))).requires_grad_()
    assert torch.autograd.gradcheck(matrix_to_axis_angle, (matrices,))
    six = torch.randn(5, 6, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(rotation_6d_to_matrix, (six,))


@pytest.mark.parametrize("dtype", DTYPES)
def test_rotation_6d_is_first_two_rows_and_round_trips(dtype):
    matrices = torch.tensor(Rotation.random(200, random_state=9).as_matrix(), dtype=dtype)
    six = matrix_to_rotation_6d(matrices)
    np.testing.assert_array_equal(six[:, :3].numpy(), matrices[:, 0, :].numpy())
    np.testing.assert_array_equal(six[:, 3:].numpy(), matrices[:, 1, :].numpy())
    np.testing.assert_allclose(
        rotation_6d_to_matrix(six).numpy(), matrices.numpy(), atol=TOL[dtype]
    )
    # a perturbed 6D value still maps to a proper rotation
    noisy = rotation_6d_to_matrix(six * 1.7 + 0.05 * torch.randn(200, 6, dtype=dtype))
    eye = torch.eye(3, dtype=dtype).expand(200, 3, 3)
    np.testing.assert_allclose(
        (noisy @ noisy.transpose(1, 2)).numpy(), eye.numpy(), atol=TOL[dtype] * 10
    )
    np.testing.assert_allclose(torch.linalg.det(noisy).numpy(), np.ones(200), atol=TOL[dtype] * 10)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("order", ["xyz", "zyx", "yxz", "zxz", "xyx"])
def test_euler_matches_scipy(dtype, order):
    angles = np.random.default_rng(10).uniform(-np.pi, np.pi, size=(200, 3))
    extrinsic = euler_to_matrix(torch.tensor(angles, dtype=dtype), order, convention="extrinsic")
    intrinsic = euler_to_matrix(torch.tensor(angles, dtype=dtype), order, convention="intrinsic")
    np.testing.assert_allclose(
        extrinsic.double().numpy(), Rotation.from_euler(order, angles).as_matrix(), atol=TOL[dtype]
    )
    np.testing.assert_allclose(
        intrinsic.double().numpy(),
        Rotation.from_euler(order.upper(), angles).as_matrix(),
        atol=TOL[dtype],
    )


def test_euler_rejects_ambiguous_arguments():
    angles = torch.zeros(3)
    with pytest.raises(ValueError, match="lowercase"):
        euler_to_matrix(angles, "XYZ")
    with pytest.raises(ValueError, match="convention"):
        euler_to_matrix(angles, "xyz", convention="fixed")
    with pytest.raises(ValueError, match=r"\(\.\.\.,3\)"):
        euler_to_matrix(torch.zeros(4), "xyz")


@pytest.mark.parametrize("dtype", DTYPES)
def test_relative_rotation_angle(dtype):
    a, b = Rotation.random(300, random_state=11), Rotation.random(300, random_state=12)
    ours = relative_rotation_angle(
        torch.tensor(a.as_matrix(), dtype=dtype), torch.tensor(b.as_matrix(), dtype=dtype)
    )
    np.testing.assert_allclose(
        ours.double().numpy(), (a.inv() * b).magnitude(), atol=TOL[dtype] * 10
    )
    eye = torch.eye(3, dtype=dtype)
    # accurate at both ends of [0, pi], where acos(trace) loses half the digits
    for angle in [0.0, 1e-6, np.pi - 1e-6, np.pi]:
        rotated = axis_angle_to_matrix(torch.tensor(unit_axes(20) * angle, dtype=dtype))
        np.testing.assert_allclose(
            relative_rotation_angle(eye, rotated).double().numpy(), angle, atol=TOL[dtype] * 10
        )


@pytest.mark.parametrize("dtype", DTYPES)
def test_slerp_matches_scipy_and_takes_short_path(dtype):
    from scipy.spatial.transform import Slerp

    ends = Rotation.random(2, random_state=13)
    t = np.linspace(0.0, 1.0, 11)
    expected = Slerp([0.0, 1.0], ends)(t).as_matrix()
    q = torch.tensor(ends.as_quat(scalar_first=True), dtype=dtype)
    for q1 in (q[1], -q[1]):  # the antipodal quaternion is the same rotation: same arc
        ours = slerp(q[0].expand(11, 4), q1.expand(11, 4), torch.tensor(t, dtype=dtype))
        np.testing.assert_allclose(
            quaternion_to_matrix(ours).double().numpy(), expected, atol=TOL[dtype] * 10
        )
    same = slerp(q[0], q[0], 0.3)  # equal ends: no 0/0
    np.testing.assert_allclose(same.numpy(), q[0].numpy(), atol=TOL[dtype])


def constant_velocity(
    times: np.ndarray, axis: np.ndarray, rate: float, start: Rotation
) -> np.ndarray:
    """Axis-angle (T,3) of ``exp(rate * t * axis) * start``: constant angular velocity."""
    return (Rotation.from_rotvec(np.outer(rate * times, axis)) * start).as_rotvec()


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("fps_src", [120.0, 60.0, 10.0, 29.97, 25.0])
def test_resample_constant_angular_velocity_to_30fps(dtype, fps_src):
    """Issue 4: slerp of a constant-velocity rotation reproduces the analytic rotation at 30 fps."""
    axis = unit_axes(1, seed=14)[0]
    rate = 2.5  # rad/s: 0.25 rad between 10 fps samples, and the path crosses angle pi
    start = Rotation.from_rotvec([0.3, -1.2, 0.4])
    n_frames = int(4.0 * fps_src)
    t_src, t_dst = resample_times(n_frames, fps_src, 30.0)
    assert t_dst[-1] <= t_src[-1] + 1e-9 and t_dst[-1] > t_src[-1] - 1.0 / 30.0
    source = torch.tensor(constant_velocity(t_src.numpy(), axis, rate, start), dtype=dtype)
    ours = resample_rotations(source, t_src, t_dst)
    assert ours.shape == (t_dst.shape[0], 3) and ours.dtype == dtype
    truth = torch.tensor(
        Rotation.from_rotvec(constant_velocity(t_dst.numpy(), axis, rate, start)).as_matrix()
    )
    error = relative_rotation_angle(axis_angle_to_matrix(ours.double()), truth)
    print(f"resample {fps_src} -> 30 fps ({dtype}): max error {error.max().item():.2e} rad")
    assert error.max().item() < 1e-4


def test_resample_rotations_batched_over_joints():
    t_src = torch.arange(9, dtype=torch.float64) / 60.0
    t_dst = torch.arange(5, dtype=torch.float64) / 30.0
    poses = torch.tensor(random_axis_angle(9 * 21, seed=15)).reshape(9, 21, 3) * 0.3
    ours = resample_rotations(poses, t_src, t_dst)
    assert ours.shape == (5, 21, 3)
    # 60 -> 30 fps hits every other source frame exactly
    np.testing.assert_allclose(ours.numpy(), poses[::2].numpy(), atol=1e-12)


def test_resample_linear_interpolates_and_holds_ends():
    t_src = torch.tensor([0.0, 1.0, 3.0], dtype=torch.float64)
    values = torch.tensor([[0.0, 0.0], [1.0, 2.0], [3.0, 0.0]], dtype=torch.float32)
    ours = resample_linear(
        values, t_src, torch.tensor([-1.0, 0.5, 2.0, 3.0, 5.0], dtype=torch.float64)
    )
    assert ours.dtype == torch.float32
    expected = [[0.0, 0.0], [0.5, 1.0], [2.0, 1.0], [3.0, 0.0], [3.0, 0.0]]
    np.testing.assert_allclose(ours.numpy(), expected)


def test_resample_rejects_bad_times():
    values = torch.zeros(3, 3)
    with pytest.raises(ValueError, match="strictly increasing"):
        resample_linear(values, torch.tensor([0.0, 1.0, 1.0]), torch.tensor([0.5]))
    with pytest.raises(ValueError, match="at least 2"):
        resample_rotations(values[:1], torch.tensor([0.0]), torch.tensor([0.0]))
    with pytest.raises(ValueError, match="at least 2 frames"):
        resample_times(1, 60.0, 30.0)


def test_resample_times_counts():
    _, t_dst = resample_times(121, 120.0, 30.0)  # 1 s exactly: both ends included
    assert t_dst.shape[0] == 31
    _, t_dst = resample_times(30, 29.97, 30.0)
    assert t_dst[-1].item() <= 29 / 29.97 and t_dst.shape[0] == math.floor(29 / 29.97 * 30) + 1
