from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pipeline.geometry.bps import bps_basis
from pipeline.objects.assets import AssetConfig, object_assets


def test_assets_shapes_determinism_and_cache(tmp_path):
    box = trimesh.creation.box((0.4, 0.3, 0.2))
    basis = bps_basis(64, seed=0).double().numpy()
    cfg = AssetConfig(n_points=340, bps_dense_points=4000, sdf_spacing=0.02)
    a = object_assets(box.vertices, box.faces, basis, cfg, "box", cache_dir=tmp_path)
    assert a["sample_points"].shape == (340, 3) and a["bps"].shape == (64, 3)
    # the surface samples lie on the box
    half = np.array([0.2, 0.15, 0.1])
    assert np.all(np.abs(np.abs(a["sample_points"]) - half).min(axis=1) < 1e-6)
    # sign: the centre is inside, a far corner of the grid outside
    assert a["sdf_values"].min() < -0.05 and a["sdf_values"].max() > 0
    assert len(list(tmp_path.glob("*.npz"))) == 1
    b = object_assets(box.vertices, box.faces, basis, cfg, "box", cache_dir=tmp_path)  # from cache
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_degenerate_mesh_rejected_with_its_name():
    basis = bps_basis(8).double().numpy()
    flat = np.zeros((4, 3))
    with pytest.raises(ValueError, match="object 'flatbox'"):
        object_assets(flat, np.array([[0, 1, 2], [0, 2, 3]]), basis, AssetConfig(), "flatbox")
