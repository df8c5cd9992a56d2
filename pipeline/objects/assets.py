"""Object assets, computed once per object template and cached by content.

For a centred template (V,3)/(F,3): 340 deterministic surface points (the eta feature's
targets), a BPS 'deltas' code (nearest surface point minus each basis point), and a
signed-distance grid in the object frame (penetration terms and metrics).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pipeline.geometry.bps import bps_deltas
from pipeline.geometry.nearest import sample_surface_points
from pipeline.geometry.sdf import SDFGrid

ASSET_VERSION = "1"  # bump when the computation changes, so caches refresh


@dataclass(frozen=True)
class AssetConfig:
    n_points: int = 340
    seed: int = 0
    bps_dense_points: int = 20000  # surface samples the BPS nearest point is taken from
    sdf_spacing: float = 0.01
    sdf_padding: float = 0.05


def _digest(vertices: np.ndarray, faces: np.ndarray, basis: np.ndarray, cfg: AssetConfig) -> str:
    h = hashlib.sha256(ASSET_VERSION.encode())
    for arr in (vertices.astype(np.float64), faces.astype(np.int64), basis.astype(np.float64)):
        h.update(str(arr.shape).encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(repr(cfg).encode())
    return h.hexdigest()[:24]


def check_mesh(vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    """Raise ValueError naming the object when (V,3)/(F,3) is no usable surface: too few
    vertices or faces, non-finite coordinates, face indices outside the vertices, no
    surface area, or no extent along some axis (no inside for the signed distance)."""
    v, f = np.asarray(vertices), np.asarray(faces)
    what = f"object {name!r}: empty or degenerate mesh (vertices {v.shape}, faces {f.shape})"
    if v.ndim != 2 or v.shape[1:] != (3,) or v.shape[0] < 4 or f.ndim != 2 or f.shape[1:] != (3,) or f.shape[0] < 4:
        raise ValueError(f"{what}: expected (V>=4, 3) vertices and (F>=4, 3) triangles of a closed surface")
    if not np.isfinite(v).all():
        raise ValueError(f"{what}: {int((~np.isfinite(v)).any(axis=1).sum())} vertices are not finite")
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise ValueError(f"{what}: face indices span [{f.min()}, {f.max()}], expected [0, {v.shape[0] - 1}]")
    extent = (v.max(axis=0) - v.min(axis=0)).astype(np.float64)  # float32 rounds to 0.11999999731779099
    tri = v[f].astype(np.float64)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    if extent.min() <= 1e-6 or area <= 1e-12:
        raise ValueError(f"{what}: extent {np.round(extent, 6).tolist()} m, surface area {area:.3g} m^2; "
                         f"expected a surface that encloses a volume")


def compute_assets(vertices: np.ndarray, faces: np.ndarray, basis: np.ndarray, cfg: AssetConfig,
                   name: str) -> dict[str, np.ndarray]:
    """sample_points (n,3), bps (B,3), sdf_values (D,H,W), sdf_origin (3,), sdf_spacing () of a mesh."""
    check_mesh(vertices, faces, name)
    v = torch.as_tensor(np.asarray(vertices, dtype=np.float64))
    f = torch.as_tensor(np.asarray(faces, dtype=np.int64))
    points = sample_surface_points(v, f, cfg.n_points, cfg.seed)
    dense = sample_surface_points(v, f, cfg.bps_dense_points, cfg.seed + 1)
    deltas, _ = bps_deltas(dense, torch.as_tensor(np.asarray(basis, dtype=np.float64)))
    grid = SDFGrid.from_mesh(v.numpy(), f.numpy(), spacing=cfg.sdf_spacing, padding=cfg.sdf_padding, name=name)
    return {
        "sample_points": points.numpy().astype(np.float32),
        "bps": deltas.numpy().astype(np.float32),
        "sdf_values": np.asarray(grid.values, dtype=np.float32),
        "sdf_origin": np.asarray(grid.origin, dtype=np.float64),
        "sdf_spacing": np.asarray(grid.spacing, dtype=np.float64),
    }


def object_assets(vertices: np.ndarray, faces: np.ndarray, basis: np.ndarray, cfg: AssetConfig,
                  name: str, cache_dir: str | os.PathLike | None = None) -> dict[str, np.ndarray]:
    """`compute_assets`, read from ``cache_dir`` when this exact mesh/basis/config was done before."""
    if cache_dir is None:
        return compute_assets(vertices, faces, basis, cfg, name)
    path = Path(cache_dir) / f"{_digest(vertices, faces, basis, cfg)}.npz"
    if path.exists():
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    assets = compute_assets(vertices, faces, basis, cfg, name)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(tmp, **assets)
    os.replace(tmp, path)
    return assets
