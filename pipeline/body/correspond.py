"""Derive a SMPL-X marker set from a SMPL-H one, and measure how well they agree.

The paper's method: pose SMPL-H and SMPL-X bodies of the same shape and take, for each
SMPL-H marker, the nearest SMPL-X vertex — on the SMPL-X model's own surface, or on the
SMPL-H surface carried into SMPL-X topology by an official correspondence matrix
(10475 x 6890, ``x_verts = M @ h_verts``) when the user supplies one. The error figure is
the marker-to-marker distance over many random poses (markers move rigidly with the
skeleton, so it stays small when the two models agree).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pipeline.body.skinning import SubsetSkinner


@dataclass(frozen=True)
class CorrespondenceReport:
    smplx_ids: np.ndarray  # (77,)
    mean_error: float  # m, over markers and poses
    max_error: float  # m
    n_poses: int


def load_correspondence(path: str | os.PathLike) -> np.ndarray:
    """A (10475, 6890) SMPL-H -> SMPL-X matrix from .npz (dense 'matrix', or scipy save_npz)."""
    path = Path(path)
    with np.load(path, allow_pickle=False) as data:
        if "matrix" in data.files:
            m = np.asarray(data["matrix"], dtype=np.float64)
        elif {"data", "indices", "indptr", "shape"} <= set(data.files):
            import scipy.sparse

            m = scipy.sparse.load_npz(path).toarray()
        else:
            raise ValueError(f"{path}: expected a dense 'matrix' array or a scipy.sparse.save_npz file, "
                             f"found keys {data.files}")
    if m.shape != (10475, 6890):
        raise ValueError(f"{path}: correspondence has shape {m.shape}, expected (10475, 6890)")
    return m


def _rest_vertices(layer, betas: torch.Tensor) -> torch.Tensor:
    from smplx.lbs import blend_shapes

    return (layer.v_template + blend_shapes(betas[None, : layer.num_betas], layer.shapedirs[..., : layer.num_betas]))[0]


@torch.no_grad()
def derive_smplx_ids(smplh_layer, smplx_layer, smplh_ids: np.ndarray, betas: np.ndarray | None = None,
                     correspondence: np.ndarray | None = None) -> np.ndarray:
    """SMPL-X vertex ids (77,) of the SMPL-H markers ``smplh_ids`` (77,), shapes matched by ``betas``."""
    dtype = smplx_layer.shapedirs.dtype
    b = torch.zeros(max(smplh_layer.num_betas, smplx_layer.num_betas), dtype=dtype)
    if betas is not None:
        b[: len(betas)] = torch.as_tensor(np.asarray(betas), dtype=dtype)[: len(b)]
    h = _rest_vertices(smplh_layer, b.to(smplh_layer.shapedirs.dtype)).to(dtype)
    x = _rest_vertices(smplx_layer, b)
    if correspondence is not None:
        x = torch.as_tensor(correspondence, dtype=dtype) @ h
    targets = h[torch.as_tensor(smplh_ids)]
    return torch.cdist(targets, x).argmin(dim=1).numpy()


@torch.no_grad()
def correspondence_error(smplh_layer, smplx_layer, smplh_ids: np.ndarray, smplx_ids: np.ndarray,
                         n_poses: int = 256, pose_std: float = 0.4, seed: int = 0) -> tuple[float, float]:
    """(mean, max) marker-to-marker distance (m) between the two models over random poses/shapes."""
    g = torch.Generator().manual_seed(seed)
    dtype = torch.float64
    body = torch.randn(n_poses, 22, 3, generator=g, dtype=dtype) * pose_std
    hands = torch.randn(n_poses, 30, 3, generator=g, dtype=dtype) * pose_std
    betas = torch.randn(n_poses, 10, generator=g, dtype=dtype)
    transl = torch.zeros(n_poses, 3, dtype=dtype)
    h_pose = torch.cat([body, hands], dim=1)
    x_pose = torch.cat([body, torch.zeros(n_poses, 3, 3, dtype=dtype), hands], dim=1)
    h = SubsetSkinner(smplh_layer, smplh_ids).double()(betas, h_pose, transl)[0]
    x = SubsetSkinner(smplx_layer, smplx_ids).double()(betas, x_pose, transl)[0]
    d = torch.linalg.vector_norm(h - x, dim=-1)
    return float(d.mean()), float(d.max())


def correspond(smplh_layer, smplx_layer, smplh_ids: np.ndarray, correspondence: np.ndarray | None = None,
               n_poses: int = 256, seed: int = 0) -> CorrespondenceReport:
    ids = derive_smplx_ids(smplh_layer, smplx_layer, smplh_ids, correspondence=correspondence)
    mean, worst = correspondence_error(smplh_layer, smplx_layer, smplh_ids, ids, n_poses, seed=seed)
    return CorrespondenceReport(ids, mean, worst, n_poses)
