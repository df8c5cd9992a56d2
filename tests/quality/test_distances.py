from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.geometry.sdf import mesh_signed_distance
from pipeline.quality.distances import ObjectSDF, object_frame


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
