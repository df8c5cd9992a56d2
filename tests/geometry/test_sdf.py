"""SDF grids vs trimesh's exact signed distance; lookup outside the grid; open meshes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch
import trimesh

from pipeline.geometry.sdf import (
    DEFAULT_SPACING,
    SDFGrid,
    is_watertight,
    mesh_signed_distance,
    sdf_lookup,
)

NEAR_BAND = 0.05  # m: the accuracy requirement covers points this close to the surface
MAE_LIMIT = 0.002  # m, issue 5


def l_shape() -> trimesh.Trimesh:
    """A non-convex L (two 1 m x 0.3 m bars joined at a corner), a boolean union."""
    bar_x = trimesh.creation.box((1.0, 0.3, 0.3))
    bar_x.apply_translation((0.0, -0.35, 0.0))
    bar_y = trimesh.creation.box((0.3, 1.0, 0.3))
    bar_y.apply_translation((-0.35, 0.0, 0.0))
    return trimesh.boolean.union([bar_x, bar_y], engine="manifold")


SHAPES = {
    "box": lambda: trimesh.creation.box((1.0, 0.7, 0.5)),
    "sphere": lambda: trimesh.creation.icosphere(subdivisions=3, radius=0.5),
    "torus": lambda: trimesh.creation.torus(
        major_radius=0.35, minor_radius=0.15, major_sections=48, minor_sections=24
    ),
    "l_shape": l_shape,
}


def near_surface_points(mesh: trimesh.Trimesh, n: int, seed: int) -> np.ndarray:
    """(n,3) points offset from the surface along the normal by up to the band, plus jitter."""
    rng = np.random.default_rng(seed)
    points, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    offset = rng.uniform(-NEAR_BAND, NEAR_BAND, size=(n, 1))
    return points + mesh.face_normals[face] * offset + rng.normal(scale=0.005, size=(n, 3))


@pytest.fixture(scope="module", params=sorted(SHAPES))
def shape_grid(request):
    mesh = SHAPES[request.param]()
    assert mesh.is_watertight
    grid = SDFGrid.from_mesh(mesh.vertices, mesh.faces, name=request.param)
    return request.param, mesh, grid


def test_sdf_matches_trimesh_near_the_surface(shape_grid):
    name, mesh, grid = shape_grid
    assert grid.spacing == DEFAULT_SPACING
    points = near_surface_points(mesh, 1500, seed=1)
    truth = -trimesh.proximity.signed_distance(mesh, points)  # trimesh: positive inside
    near = np.abs(truth) <= NEAR_BAND
    ours = grid.lookup(torch.tensor(points)).numpy()
    error = np.abs(ours - truth)[near]
    print(
        f"SDF {name}: grid {grid.values.shape}, {near.sum()} points within 5 cm, "
        f"MAE {error.mean() * 1e3:.3f} mm, max {error.max() * 1e3:.3f} mm"
    )
    assert error.mean() <= MAE_LIMIT
    # every point clearly off the surface (beyond interpolation error) has the right sign
    clear = near & (np.abs(truth) > 0.005)
    np.testing.assert_array_equal(np.sign(ours[clear]), np.sign(truth[clear]))


def test_sdf_sign_deep_inside_and_far_outside(shape_grid):
    name, mesh, grid = shape_grid
    rng = np.random.default_rng(2)
    low, high = mesh.bounds
    points = rng.uniform(low - 0.3, high + 0.3, size=(4000, 3))  # also beyond the grid box
    inside = mesh.contains(points)
    truth = -trimesh.proximity.signed_distance(mesh, points)
    ours = grid.lookup(torch.tensor(points)).numpy()
    clear = np.abs(truth) > 0.005
    assert inside.any() and (~inside).any()
    np.testing.assert_array_equal(ours[clear] < 0, inside[clear], err_msg=f"sign wrong on {name}")


def test_grid_nodes_hold_exact_distances(shape_grid):
    """Lookup at a node returns the node's value, which is the exact signed distance there."""
    _, mesh, grid = shape_grid
    rng = np.random.default_rng(3)
    index = np.stack([rng.integers(0, n, size=200) for n in grid.values.shape], axis=1)
    nodes = grid.origin + grid.spacing * index
    at_nodes = grid.lookup(torch.tensor(nodes)).numpy()
    np.testing.assert_allclose(at_nodes, grid.values[tuple(index.T)], atol=1e-6)
    np.testing.assert_allclose(at_nodes, -trimesh.proximity.signed_distance(mesh, nodes), atol=1e-6)


def test_lookup_outside_the_box_adds_the_distance_to_the_box():
    values = np.arange(2 * 3 * 4, dtype=np.float32).reshape(2, 3, 4)
    origin = np.array([1.0, 2.0, 3.0])
    spacing = 0.5
    corner_high = origin + spacing * (np.array(values.shape) - 1)
    points = torch.tensor(np.stack([origin - [0.3, 0.0, 0.4], corner_high + [0.0, 1.0, 0.0]]))
    ours = sdf_lookup(values, origin, spacing, points).numpy()
    np.testing.assert_allclose(ours, [values[0, 0, 0] + 0.5, values[-1, -1, -1] + 1.0], rtol=1e-6)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_lookup_is_trilinear_batched_and_differentiable(dtype):
    # a linear field is reproduced exactly by trilinear interpolation, with its gradient
    origin = np.array([-0.2, 0.1, 0.0])
    spacing = 0.1
    axes = [origin[i] + spacing * np.arange(n) for i, n in enumerate((5, 6, 7))]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    slope = np.array([0.3, -0.5, 0.8])
    values = nodes @ slope + 0.1
    low, high = origin, origin + spacing * np.array([4, 5, 6])
    points = torch.tensor(
        np.random.default_rng(4).uniform(low, high, size=(2, 3, 10, 3)), dtype=dtype
    )
    points.requires_grad_()
    ours = sdf_lookup(values, origin, spacing, points)
    assert ours.shape == (2, 3, 10) and ours.dtype == dtype
    np.testing.assert_allclose(
        ours.detach().numpy(), points.detach().numpy() @ slope + 0.1, atol=1e-5
    )
    ours.sum().backward()
    np.testing.assert_allclose(points.grad.numpy(), np.broadcast_to(slope, points.shape), atol=1e-4)
    box_points = torch.tensor(
        [[0.013, 0.27, 0.33], [-1.0, 0.23, 0.37]], dtype=torch.float64, requires_grad=True
    )
    assert torch.autograd.gradcheck(
        lambda p: sdf_lookup(np.sin(7 * values), origin, spacing, p), (box_points,)
    )


def test_sdf_gradient_points_away_from_the_surface():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    grid = SDFGrid.from_mesh(mesh.vertices, mesh.faces, spacing=0.02, name="sphere")
    direction = torch.nn.functional.normalize(torch.randn(100, 3, dtype=torch.float64), dim=-1)
    points = (
        direction * torch.linspace(0.2, 0.6, 100, dtype=torch.float64)[:, None]
    ).requires_grad_()
    grid.lookup(points).sum().backward()
    cosine = (torch.nn.functional.normalize(points.grad, dim=-1) * direction).sum(-1)
    assert cosine.min().item() > 0.95


def test_open_box_gets_correct_signs_and_a_warning():
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    top = np.flatnonzero(box.face_normals[:, 1] > 0.9)  # the two triangles of the +y face
    assert len(top) == 2
    open_faces = np.delete(box.faces, top, axis=0)
    assert not is_watertight(box.vertices, open_faces) and is_watertight(box.vertices, box.faces)
    with pytest.warns(UserWarning, match="open_box.*not watertight"):
        grid = SDFGrid.from_mesh(box.vertices, open_faces, name="open_box")
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.8, 0.8, size=(4000, 3))
    truth = -trimesh.proximity.signed_distance(box, points)  # the closed box
    # away from the hole (the top face) and off the surface, the sign must be right
    judged = (points[:, 1] < 0.3) & (np.abs(truth) > 0.01)
    ours = grid.lookup(torch.tensor(points)).numpy()
    np.testing.assert_array_equal(np.sign(ours[judged]), np.sign(truth[judged]))
    assert (truth[judged] < 0).sum() > 100  # the test judged inside points too


def test_watertight_mesh_builds_without_warning():
    box = trimesh.creation.box((0.2, 0.2, 0.2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        grid = SDFGrid.from_mesh(box.vertices, box.faces, name="small_box")
    assert grid.values.dtype == np.float32 and grid.values.shape == (31, 31, 31)


def test_mesh_split_at_seams_counts_as_watertight():
    box = trimesh.creation.box((0.3, 0.3, 0.3))
    # one vertex copy per face corner, as loaders leave meshes with per-face attributes
    vertices = box.vertices[box.faces].reshape(-1, 3)
    faces = np.arange(len(vertices)).reshape(-1, 3)
    assert is_watertight(vertices, faces)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        grid = SDFGrid.from_mesh(vertices, faces, name="split_box")
    np.testing.assert_allclose(
        grid.lookup(torch.zeros(1, 3, dtype=torch.float64)).numpy(), [-0.15], atol=1e-6
    )


def test_inward_facing_mesh_keeps_negative_inside():
    box = trimesh.creation.box((0.4, 0.4, 0.4))
    flipped = box.faces[:, ::-1]
    inside = mesh_signed_distance(box.vertices, flipped, np.zeros((1, 3)))
    outside = mesh_signed_distance(box.vertices, flipped, np.array([[0.5, 0.0, 0.0]]))
    np.testing.assert_allclose([inside[0], outside[0]], [-0.2, 0.3], atol=1e-12)


def test_bad_meshes_are_rejected_by_name():
    box = trimesh.creation.box((0.2, 0.2, 0.2))
    with pytest.raises(ValueError, match="'empty'.*vertices"):
        SDFGrid.from_mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), name="empty")
    with pytest.raises(ValueError, match="'no_faces'.*faces"):
        SDFGrid.from_mesh(box.vertices, np.zeros((0, 3), dtype=np.int64), name="no_faces")
    with pytest.raises(ValueError, match="'flat'.*degenerate"):
        SDFGrid.from_mesh(np.zeros((3, 3)), np.array([[0, 1, 2]]), name="flat")
    with pytest.raises(ValueError, match="'bad_index'.*face indices"):
        SDFGrid.from_mesh(box.vertices, box.faces + 100, name="bad_index")
    with pytest.raises(ValueError, match="'nan'.*NaN"):
        SDFGrid.from_mesh(np.full((3, 3), np.nan), np.array([[0, 1, 2]]), name="nan")
    with pytest.raises(ValueError, match="'huge'.*max_cells=1000"):
        SDFGrid.from_mesh(box.vertices * 10, box.faces, max_cells=1000, name="huge")


def test_grid_validates_its_fields():
    with pytest.raises(ValueError, match="origin"):
        SDFGrid(origin=np.zeros(2), spacing=0.01, values=np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="spacing"):
        SDFGrid(origin=np.zeros(3), spacing=0.0, values=np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="values"):
        SDFGrid(origin=np.zeros(3), spacing=0.01, values=np.zeros((1, 2, 2)))
