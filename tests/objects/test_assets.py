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


def _bad_meshes() -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
    box = trimesh.creation.box((0.4, 0.3, 0.2))
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    nan = v.copy()
    nan[3] = np.nan
    sheet = v.copy()
    sheet[:, 2] = 0.0  # the box squashed flat: faces with area, no inside
    line = np.zeros_like(v)
    line[:, 0] = np.arange(len(v))  # every triangle on one line: no area
    return {
        "empty": (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), r"expected \(V>=4, 3\) vertices"),
        "two-triangles": (np.zeros((4, 3)), np.array([[0, 1, 2], [0, 2, 3]]), r"expected \(V>=4, 3\)"),
        "nan-vertex": (nan, f, "1 vertices are not finite"),
        "bad-index": (v, np.where(f == 7, 8, f), r"face indices span \[0, 8\], expected \[0, 7\]"),
        "sheet": (sheet, f, "expected a surface that encloses a volume"),
        "line": (line, f, "expected a surface that encloses a volume"),
    }


@pytest.mark.parametrize("kind", sorted(_bad_meshes()))
def test_empty_or_degenerate_mesh_rejected_with_its_name(kind):
    vertices, faces, why = _bad_meshes()[kind]
    basis = bps_basis(8).double().numpy()
    with pytest.raises(ValueError, match=rf"object '{kind}': empty or degenerate mesh .*{why}"):
        object_assets(vertices, faces, basis, AssetConfig(), kind)
