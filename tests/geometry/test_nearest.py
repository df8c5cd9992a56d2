"""Deterministic surface sampling and exact, chunked nearest neighbours."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from pipeline.geometry.nearest import nearest_points, sample_surface_points


def brute_force(queries: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest distances (Q,) and index (Q,) from the full (Q,P) numpy distance matrix."""
    distance = np.linalg.norm(queries[:, None, :] - points[None, :, :], axis=-1)
    return distance.min(axis=1), distance.argmin(axis=1)


def test_sample_surface_points_deterministic_and_on_the_surface():
    mesh = trimesh.creation.box((0.4, 0.2, 0.1))
    points = sample_surface_points(mesh.vertices, mesh.faces)
    assert points.shape == (340, 3) and points.dtype == torch.float64
    np.testing.assert_array_equal(
        points.numpy(), sample_surface_points(mesh.vertices, mesh.faces).numpy()
    )
    again = sample_surface_points(torch.tensor(mesh.vertices), torch.tensor(mesh.faces), seed=0)
    np.testing.assert_array_equal(points.numpy(), again.numpy())
    assert not np.array_equal(
        points.numpy(), sample_surface_points(mesh.vertices, mesh.faces, seed=1).numpy()
    )
    _, distance, _ = trimesh.proximity.closest_point(mesh, points.numpy())
    assert distance.max() < 1e-12


def test_sample_surface_points_is_area_weighted():
    # two unit-size triangles far apart, one with 3x the area of the other
    vertices = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 0], [8, 0, 0], [5, 1, 0]], dtype=np.float64
    )
    faces = np.array([[0, 1, 2], [3, 4, 5], [0, 0, 1]])  # the third face has zero area
    points = sample_surface_points(vertices, faces, n=20000, seed=3).numpy()
    share_big = (points[:, 0] >= 5).mean()
    assert abs(share_big - 0.75) < 0.015
    small = points[points[:, 0] < 5]
    # uniform inside the triangle: the mean is its centroid
    np.testing.assert_allclose(small.mean(axis=0), [1 / 3, 1 / 3, 0], atol=0.01)


def test_sample_surface_points_float32_and_differentiable():
    mesh = trimesh.creation.icosphere(subdivisions=1)
    vertices = torch.tensor(mesh.vertices, dtype=torch.float32, requires_grad=True)
    points = sample_surface_points(vertices, mesh.faces, n=50)
    assert points.dtype == torch.float32
    points.sum().backward()
    # each sample is a convex combination of its face's corners: total weight n per axis
    np.testing.assert_allclose(vertices.grad.sum(0).numpy(), [50.0, 50.0, 50.0], rtol=1e-5)


def test_sample_surface_points_rejects_bad_meshes():
    with pytest.raises(ValueError, match="zero total area"):
        sample_surface_points(np.zeros((3, 3)), np.array([[0, 1, 2]]))
    with pytest.raises(ValueError, match=r"faces \(F,3\)"):
        sample_surface_points(np.zeros((3, 3)), np.array([0, 1, 2]))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_nearest_points_matches_brute_force(dtype):
    rng = np.random.default_rng(4)
    queries = rng.normal(size=(3, 78, 3))
    points = rng.normal(size=(3, 340, 3))
    indices, vectors, distances = nearest_points(
        torch.tensor(queries, dtype=dtype), torch.tensor(points, dtype=dtype)
    )
    assert indices.shape == (3, 78) and vectors.shape == (3, 78, 3) and distances.shape == (3, 78)
    for b in range(3):
        expected_distance, expected_index = brute_force(queries[b], points[b])
        np.testing.assert_array_equal(indices[b].numpy(), expected_index)
        np.testing.assert_allclose(distances[b].numpy(), expected_distance, rtol=1e-5)
        np.testing.assert_allclose(
            vectors[b].numpy(), points[b][expected_index] - queries[b], atol=1e-6
        )


def test_nearest_points_chunking_and_broadcasting_give_the_same_answer():
    rng = np.random.default_rng(5)
    queries = torch.tensor(rng.normal(size=(4, 5, 30, 3)))
    points = torch.tensor(rng.normal(size=(70, 3)))  # one cloud for every frame
    whole = nearest_points(queries, points)
    tiny = nearest_points(queries, points, max_pairs=100)  # fewer pairs than one query row
    medium = nearest_points(queries, points, max_pairs=70 * 30 * 3)
    for chunked in (tiny, medium):
        for a, b in zip(whole, chunked, strict=True):
            np.testing.assert_array_equal(a.numpy(), b.numpy())
    expected_distance, expected_index = brute_force(queries[2, 3].numpy(), points.numpy())
    np.testing.assert_array_equal(whole[0][2, 3].numpy(), expected_index)
    np.testing.assert_allclose(whole[2][2, 3].numpy(), expected_distance, rtol=1e-12)


def test_nearest_points_resolves_close_contacts_exactly():
    # points 1e-4 m apart around 3 m from the origin: a matrix-product distance would misorder them
    base = np.array([3.0, 1.0, -2.0])
    points = base + np.array([[0.0, 0.0, 0.0], [1e-4, 0.0, 0.0], [2e-4, 0.0, 0.0]])
    queries = base + np.array([[0.6e-4, 0.0, 1e-5], [1.4e-4, 0.0, -1e-5], [-1e-4, 0.0, 0.0]])
    indices, _, _ = nearest_points(
        torch.tensor(queries, dtype=torch.float32), torch.tensor(points, dtype=torch.float32)
    )
    np.testing.assert_array_equal(indices.numpy(), [1, 1, 0])


def test_nearest_points_differentiable_in_vectors():
    queries = torch.randn(2, 6, 3, dtype=torch.float64, requires_grad=True)
    points = torch.randn(2, 9, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda q, p: nearest_points(q, p)[1], (queries, points))
    assert torch.autograd.gradcheck(lambda q, p: nearest_points(q, p)[2], (queries, points))


def test_nearest_points_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"queries \(\.\.\.,Q,3\)"):
        nearest_points(torch.zeros(5, 2), torch.zeros(4, 3))
    with pytest.raises(ValueError, match="empty"):
        nearest_points(torch.zeros(5, 3), torch.zeros(0, 3))
