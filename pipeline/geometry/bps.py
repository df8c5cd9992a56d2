"""Basis point sets (BPS): a fixed set of points in the unit ball and the 'deltas' encoding.

A point cloud is encoded, for each basis point, by the vector from the basis point to its
nearest cloud point (Prokudin et al. 2019). InterAct encodes the centred object mesh with
a published 1024-point basis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from pipeline.geometry.nearest import nearest_points


def bps_basis(
    n: int = 1024, seed: int = 0, radius: float = 1.0, dtype: torch.dtype = torch.float32
) -> torch.Tensor:
    """``n`` points (n,3) drawn uniformly in the ball of ``radius`` about the origin; deterministic.

    Built from numpy's PCG64 uniform stream by inverse transform (direction: uniform
    cos(polar) and azimuth; radius: cube root of a uniform), so a seed gives the same
    basis on every machine and numpy version.
    """
    if n <= 0:
        raise ValueError(f"bps_basis: n must be positive, got {n}")
    u = np.random.default_rng(seed).random((n, 3))
    cos_polar = 2.0 * u[:, 0] - 1.0
    sin_polar = np.sqrt(1.0 - cos_polar**2)
    azimuth = 2.0 * np.pi * u[:, 1]
    r = radius * np.cbrt(u[:, 2])
    points = r[:, None] * np.stack(
        [sin_polar * np.cos(azimuth), sin_polar * np.sin(azimuth), cos_polar], axis=1
    )
    return torch.from_numpy(points).to(dtype)


def load_bps_basis(
    path: str | Path, n: int | None = 1024, dtype: torch.dtype = torch.float32
) -> torch.Tensor:
    """Read a basis from a ``.npy`` file of shape (n,3) (e.g. ``bps_basis_set_1024_1.npy``).

    ``n=None`` accepts any number of points. Raises FileNotFoundError or ValueError naming
    the file and the expected shape.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"BPS basis file not found: {path}")
    try:
        basis = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise ValueError(f"BPS basis file {path}: not a plain .npy array ({error})") from error
    expected = f"({n}, 3)" if n is not None else "(n, 3)"
    if basis.ndim != 2 or basis.shape[1] != 3 or (n is not None and basis.shape[0] != n):
        raise ValueError(f"BPS basis file {path}: expected shape {expected}, got {basis.shape}")
    if not np.issubdtype(basis.dtype, np.floating) or not np.isfinite(basis).all():
        raise ValueError(f"BPS basis file {path}: expected finite floats, got dtype {basis.dtype}")
    return torch.from_numpy(np.ascontiguousarray(basis)).to(dtype)


def bps_deltas(points: torch.Tensor, basis: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """BPS 'deltas' of point clouds (...,P,3) against a basis (B,3).

    Returns deltas (...,B,3) = nearest cloud point minus basis point, and their lengths
    (...,B) (the 'dists' encoding). Differentiable in ``points``.
    """
    basis = basis.to(points)
    _, deltas, distances = nearest_points(basis, points)
    return deltas, distances
