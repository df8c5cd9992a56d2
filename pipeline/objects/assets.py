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


def compute_assets(vertices: np.ndarray, faces: np.ndarray, basis: np.ndarray, cfg: AssetConfig,
                   name: str) -> dict[str, np.ndarray]:
    """sample_points (n,3), bps (B,3), sdf_values (D,H,W), sdf_origin (3,), sdf_spacing () of a mesh."""
    v = torch.as_tensor(np.asarray(vertices, dtype=np.float64))
    f = torch.as_tensor(np.asarray(faces, dtype=np.int64))
    if v.ndim != 2 or v.shape[0] < 4 or f.ndim != 2 or f.shape[0] < 4:
        raise ValueError(f"object {name!r}: empty or degenerate mesh "
                         f"(vertices {tuple(v.shape)}, faces {tuple(f.shape)}); expected a closed surface")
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
