"""Rigid transforms, yaw, heading and the rotation between two directions."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from pipeline.geometry.frames import (
    canonical_transform,
    compose_transforms,
    from_homogeneous,
    heading_of_matrix,
    heading_of_vector,
    invert_transform,
    rotate_about_y,
    rotation_about_y,
    rotation_between_vectors,
    to_homogeneous,
    transform_points,
)

DTYPES = [torch.float32, torch.float64]
TOL = {torch.float32: 1e-5, torch.float64: 1e-12}


def random_transforms(n: int, dtype: torch.dtype, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    rotation = torch.tensor(Rotation.random(n, random_state=seed).as_matrix(), dtype=dtype)
    translation = torch.tensor(np.random.default_rng(seed).normal(size=(n, 3)), dtype=dtype)
    return rotation, translation


@pytest.mark.parametrize("dtype", DTYPES)
def test_transform_compose_invert(dtype):
    rot_a, t_a = random_transforms(8, dtype, 0)
    rot_b, t_b = random_transforms(8, dtype, 1)
    points = torch.tensor(np.random.default_rng(2).normal(size=(8, 50, 3)), dtype=dtype)
    moved = transform_points(rot_a, t_a, points)
    expected = np.einsum("bij,bnj->bni", rot_a.numpy(), points.numpy()) + t_a.numpy()[:, None]
    np.testing.assert_allclose(moved.numpy(), expected, atol=TOL[dtype])
    rot_ab, t_ab = compose_transforms(rot_a, t_a, rot_b, t_b)
    np.testing.assert_allclose(
        transform_points(rot_ab, t_ab, points).numpy(),
        transform_points(rot_a, t_a, transform_points(rot_b, t_b, points)).numpy(),
        atol=TOL[dtype],
    )
    rot_inv, t_inv = invert_transform(rot_a, t_a)
    np.testing.assert_allclose(
        transform_points(rot_inv, t_inv, moved).numpy(), points.numpy(), atol=TOL[dtype]
    )


def test_transform_broadcasts_one_pose_over_frames():
    rotation, translation = random_transforms(1, torch.float64, 3)
    points = torch.randn(4, 10, 3, dtype=torch.float64)
    moved = transform_points(rotation[0], translation[0], points)
    assert moved.shape == (4, 10, 3)
    np.testing.assert_allclose(
        moved[2].numpy(), (points[2] @ rotation[0].T + translation[0]).numpy()
    )


def test_homogeneous_round_trip():
    rotation, translation = random_transforms(5, torch.float64, 4)
    matrix = to_homogeneous(rotation, translation)
    assert matrix.shape == (5, 4, 4)
    np.testing.assert_array_equal(matrix[:, 3].numpy(), np.tile([0.0, 0, 0, 1], (5, 1)))
    points = torch.randn(5, 7, 3, dtype=torch.float64)
    homogeneous = torch.cat([points, torch.ones(5, 7, 1, dtype=torch.float64)], -1)
    np.testing.assert_allclose(
        (homogeneous @ matrix.transpose(1, 2))[..., :3].numpy(),
        transform_points(rotation, translation, points).numpy(),
    )
    back_rotation, back_translation = from_homogeneous(matrix)
    np.testing.assert_array_equal(back_rotation.numpy(), rotation.numpy())
    np.testing.assert_array_equal(back_translation.numpy(), translation.numpy())


@pytest.mark.parametrize("dtype", DTYPES)
def test_rotation_about_y_matches_scipy(dtype):
    angles = np.linspace(-np.pi, np.pi, 13)
    ours = rotation_about_y(torch.tensor(angles, dtype=dtype))
    np.testing.assert_allclose(
        ours.double().numpy(),
        Rotation.from_rotvec(np.outer(angles, [0, 1, 0])).as_matrix(),
        atol=TOL[dtype],
    )
    # a quarter turn about +y takes +z to +x
    turned = rotate_about_y(
        torch.tensor([[0.0, 0.0, 1.0]], dtype=dtype), torch.tensor(np.pi / 2, dtype=dtype)
    )
    np.testing.assert_allclose(turned.numpy(), [[1.0, 0.0, 0.0]], atol=TOL[dtype])


@pytest.mark.parametrize("dtype", DTYPES)
def test_rotation_between_vectors(dtype):
    rng = np.random.default_rng(5)
    source = torch.tensor(rng.normal(size=(200, 3)), dtype=dtype)
    target = torch.tensor(rng.normal(size=(200, 3)), dtype=dtype)
    # parallel, antiparallel (also along coordinate axes) and random pairs
    source[:3] = torch.tensor([[0.0, 1.0, 0.0], [0.0, 0.0, 2.0], [1.0, 1.0, 1.0]], dtype=dtype)
    target[:3] = torch.tensor([[0.0, 3.0, 0.0], [0.0, 0.0, -1.0], [-1.0, -1.0, -1.0]], dtype=dtype)
    rotation = rotation_between_vectors(source, target)
    unit_source = source / source.norm(dim=-1, keepdim=True)
    unit_target = target / target.norm(dim=-1, keepdim=True)
    np.testing.assert_allclose(
        (rotation @ unit_source[..., None])[..., 0].numpy(),
        unit_target.numpy(),
        atol=TOL[dtype] * 10,
    )
    np.testing.assert_allclose(
        torch.linalg.det(rotation).numpy(), np.ones(200), atol=TOL[dtype] * 10
    )
    # the smallest rotation: it turns by exactly the angle between the vectors
    cos_between = (unit_source * unit_target).sum(-1).clamp(-1, 1)
    trace = rotation.diagonal(dim1=-2, dim2=-1).sum(-1)
    np.testing.assert_allclose(
        ((trace - 1) / 2)[3:].numpy(), cos_between[3:].numpy(), atol=TOL[dtype] * 10
    )


def test_rotation_between_vectors_levels_a_tilted_ground():
    normal = torch.tensor([0.05, 0.99, -0.1], dtype=torch.float64)
    level = rotation_between_vectors(normal, torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64))
    rng = np.random.default_rng(6)
    in_plane = torch.tensor(rng.normal(size=(100, 3)))
    in_plane = in_plane - (in_plane @ normal)[:, None] * normal / normal.dot(
        normal
    )  # points on the tilted plane
    np.testing.assert_allclose((in_plane @ level.T)[:, 1].numpy(), np.zeros(100), atol=1e-12)


@pytest.mark.parametrize("dtype", DTYPES)
def test_heading(dtype):
    angles = np.random.default_rng(7).uniform(-np.pi, np.pi, size=50)
    yaw = rotation_about_y(torch.tensor(angles, dtype=dtype))
    np.testing.assert_allclose(heading_of_matrix(yaw).numpy(), angles, atol=TOL[dtype] * 10)
    # a pitched/rolled body keeps the heading of its forward axis' ground projection
    tilt = torch.tensor(Rotation.from_euler("x", 0.4).as_matrix(), dtype=dtype)
    np.testing.assert_allclose(heading_of_matrix(yaw @ tilt).numpy(), angles, atol=TOL[dtype] * 10)
    forward = torch.tensor([[1.0, 0.3, 0.0], [0.0, -2.0, 1.0], [-1.0, 0.0, -1.0]], dtype=dtype)
    np.testing.assert_allclose(
        heading_of_vector(forward).numpy(), [np.pi / 2, 0.0, -3 * np.pi / 4], atol=TOL[dtype]
    )


def test_canonical_transform_puts_pelvis_at_origin_facing_plus_z():
    rng = np.random.default_rng(8)
    pelvis = torch.tensor(rng.normal(size=(20, 3)))
    heading = torch.tensor(rng.uniform(-np.pi, np.pi, size=20))
    orient = rotation_about_y(heading) @ torch.tensor(Rotation.from_euler("x", 0.2).as_matrix())
    rotation, translation = canonical_transform(pelvis, heading)
    moved = transform_points(rotation, translation, pelvis[:, None])[:, 0]
    np.testing.assert_allclose(moved[:, [0, 2]].numpy(), np.zeros((20, 2)), atol=1e-12)
    np.testing.assert_allclose(moved[:, 1].numpy(), pelvis[:, 1].numpy(), atol=1e-12)
    np.testing.assert_allclose(
        heading_of_matrix(rotation @ orient).numpy(), np.zeros(20), atol=1e-12
    )
