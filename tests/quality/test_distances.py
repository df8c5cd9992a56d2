from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.geometry.sdf import mesh_signed_distance
from pipeline.quality.distances import ObjectSDF, object_frame, posed_object_points


def test_signed_distance_of_a_posed_object_matches_the_exact_mesh_distance(ball):
    mesh, sdf = ball.mesh, ObjectSDF(ball.assets, dtype=torch.float64)
    rng = np.random.default_rng(0)
    rot = axis_angle_to_matrix(torch.as_tensor(rng.normal(size=(4, 3)), dtype=torch.float64))
    trans = torch.as_tensor(rng.normal(size=(4, 3)), dtype=torch.float64)
    local = torch.as_tensor(rng.uniform(-0.08, 0.08, size=(4, 50, 3)))
    world = torch.einsum("nij,nkj->nki", rot, local) + trans[:, None]
    assert torch.allclose(object_frame(world, rot, trans), local, atol=1e-12)
    exact = mesh_signed_distance(np.asarray(mesh.vertices), np.asarray(mesh.faces), local.reshape(-1, 3).numpy())
    got = sdf(world, rot, trans).reshape(-1).numpy()
    assert np.abs(got - exact).mean() < 0.002
    where = torch.zeros(4, 50, dtype=torch.bool)
    where[1, 3] = where[2, 7] = True
    assert torch.allclose(sdf(world, rot, trans, where=where), sdf(world, rot, trans)[where])


def test_missing_grid_is_named():
    with pytest.raises(KeyError, match="sdf_origin"):
        ObjectSDF({"sdf_values": np.zeros((2, 2, 2)), "sdf_spacing": 0.01})


def test_scaled_object_distances_match_the_scaled_mesh(ball):
    """``object/scale``: the distance to an object posed ``s R p + t`` is the exact distance to
    the template scaled by s in every frame; posing points and taking them back agree."""
    mesh, sdf = ball.mesh, ObjectSDF(ball.assets, dtype=torch.float64)
    rng = np.random.default_rng(1)
    rot = axis_angle_to_matrix(torch.as_tensor(rng.normal(size=(3, 3)), dtype=torch.float64))
    trans = torch.as_tensor(rng.normal(size=(3, 3)), dtype=torch.float64)
    scale = torch.tensor([0.9, 1.0, 1.2], dtype=torch.float64)
    template = torch.as_tensor(np.asarray(mesh.vertices), dtype=torch.float64)
    posed = posed_object_points(template, rot, trans, scale)
    assert torch.allclose(object_frame(posed, rot, trans, scale), template.expand(3, -1, -1), atol=1e-12)
    world = posed_object_points(torch.as_tensor(rng.uniform(-0.08, 0.08, size=(3, 40, 3))), rot, trans, scale)
    got = sdf(world, rot, trans, scale=scale)
    for k, s in enumerate(scale.tolist()):
        local = torch.einsum("ij,kj->ki", rot[k].T, world[k] - trans[k]).numpy()  # R^T (p - t), the scaled frame
        exact = mesh_signed_distance(s * np.asarray(mesh.vertices), np.asarray(mesh.faces), local)
        assert np.abs(got[k].numpy() - exact).mean() < 0.002 * s, s
    unscaled = sdf(world, rot, trans)
    assert (got[2] - unscaled[2]).abs().max() > 0.005  # the scale is not a no-op
    where = torch.rand(3, 40, generator=torch.Generator().manual_seed(0)) > 0.5
    assert torch.allclose(sdf(world, rot, trans, where=where, scale=scale), got[where])
