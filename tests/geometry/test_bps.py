"""BPS basis generation, the published basis file, and the 'deltas' encoding vs brute force."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from pipeline.geometry.bps import bps_basis, bps_deltas, load_bps_basis
from pipeline.geometry.nearest import sample_surface_points

PUBLISHED = ("interact", "bps_basis_set_1024_1.npy")


def brute_force_deltas(points: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """(B,3) nearest point minus basis point, from the full (B,P) distance matrix."""
    distance = np.linalg.norm(basis[:, None, :] - points[None, :, :], axis=-1)
    return points[distance.argmin(axis=1)] - basis


def test_bps_basis_deterministic_and_uniform_in_the_ball():
    basis = bps_basis(4096, seed=0)
    assert basis.shape == (4096, 3) and basis.dtype == torch.float32
    np.testing.assert_array_equal(basis.numpy(), bps_basis(4096, seed=0).numpy())
    assert not np.array_equal(basis.numpy(), bps_basis(4096, seed=1).numpy())
    radius = np.linalg.norm(basis.double().numpy(), axis=1)
    assert radius.max() <= 1.0
    # uniform in volume: P(r < s) = s^3 and the mean is at the centre
    for s in (0.5, 0.8):
        assert abs((radius < s).mean() - s**3) < 0.03
    np.testing.assert_allclose(basis.double().numpy().mean(axis=0), np.zeros(3), atol=0.05)
    wide = bps_basis(4096, radius=2.0, dtype=torch.float64).numpy()
    assert np.linalg.norm(wide, axis=1).max() <= 2.0 and np.linalg.norm(wide, axis=1).max() > 1.9


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_bps_deltas_match_brute_force(dtype):
    mesh = trimesh.creation.torus(major_radius=0.5, minor_radius=0.2)
    cloud = sample_surface_points(mesh.vertices, mesh.faces, n=2000, seed=0).to(dtype)
    basis = bps_basis(1024, seed=0, dtype=dtype)
    deltas, distances = bps_deltas(cloud, basis)
    assert deltas.shape == (1024, 3) and distances.shape == (1024,) and deltas.dtype == dtype
    expected = brute_force_deltas(cloud.double().numpy(), basis.double().numpy())
    np.testing.assert_allclose(deltas.double().numpy(), expected, atol=1e-6)
    np.testing.assert_allclose(
        distances.double().numpy(), np.linalg.norm(expected, axis=1), atol=1e-6
    )


def test_bps_deltas_batched_and_differentiable():
    rng = np.random.default_rng(1)
    clouds = torch.tensor(rng.normal(size=(2, 3, 50, 3)), requires_grad=True)
    basis = bps_basis(64, seed=2, dtype=torch.float64)
    deltas, distances = bps_deltas(clouds, basis)
    assert deltas.shape == (2, 3, 64, 3) and distances.shape == (2, 3, 64)
    np.testing.assert_allclose(
        deltas[1, 2].detach().numpy(),
        brute_force_deltas(clouds[1, 2].detach().numpy(), basis.numpy()),
        atol=1e-12,
    )
    deltas.sum().backward()
    # every basis point pulls one unit per axis on its nearest cloud point
    np.testing.assert_allclose(clouds.grad.sum(dim=(2, 3)).numpy(), np.full((2, 3), 64 * 3.0))


@pytest.mark.real
def test_published_basis_loads_and_encodes(real_dir):
    path = real_dir.joinpath(*PUBLISHED)
    if not path.is_file():
        pytest.skip(f"published BPS basis absent: {path}")
    basis = load_bps_basis(path)
    assert basis.shape == (1024, 3) and basis.dtype == torch.float32
    assert np.linalg.norm(basis.numpy(), axis=1).max() <= 1.0 + 1e-6
    mesh = trimesh.creation.box((0.6, 0.4, 0.2))
    cloud = sample_surface_points(mesh.vertices, mesh.faces, n=1000, seed=0).float()
    deltas, _ = bps_deltas(cloud, basis)
    np.testing.assert_allclose(
        deltas.numpy(), brute_force_deltas(cloud.numpy(), basis.numpy()), atol=1e-6
    )


def test_load_bps_basis_errors_name_the_file(tmp_path):
    missing = tmp_path / "missing.npy"
    with pytest.raises(FileNotFoundError, match="missing.npy"):
        load_bps_basis(missing)
    wrong = tmp_path / "wrong.npy"
    np.save(wrong, np.zeros((512, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"wrong\.npy.*\(1024, 3\).*\(512, 3\)"):
        load_bps_basis(wrong)
    assert load_bps_basis(wrong, n=None).shape == (512, 3)
    flat = tmp_path / "flat.npy"
    np.save(flat, np.zeros(3072, dtype=np.float32))
    with pytest.raises(ValueError, match=r"flat\.npy.*expected shape"):
        load_bps_basis(flat)
    pickled = tmp_path / "pickled.npy"
    np.save(pickled, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="pickled.npy.*not a plain"):
        load_bps_basis(pickled)
    corrupt = tmp_path / "corrupt.npy"
    corrupt.write_bytes(b"not an array")
    with pytest.raises(ValueError, match="corrupt.npy"):
        load_bps_basis(corrupt)
