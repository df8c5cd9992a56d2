"""Surface point sampling and brute-force nearest neighbours between point sets.

Torch, batched over leading dims, float32 and float64. Random draws use numpy's PCG64
uniform stream (stable across numpy versions), so a seed gives the same points everywhere.
"""

from __future__ import annotations

import numpy as np
import torch

# Pairwise distances held at once by nearest_points (2**24 floats = 64 MiB in float32).
DEFAULT_MAX_PAIRS = 2**24


def triangle_areas(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """Areas (F,) of the triangles faces (F,3) int64 over vertices (V,3)."""
    corners = vertices[faces]
    cross = torch.linalg.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0], dim=-1)
    return 0.5 * torch.linalg.vector_norm(cross, dim=-1)


def sample_surface_points(
    vertices: torch.Tensor | np.ndarray,
    faces: torch.Tensor | np.ndarray,
    n: int = 340,
    seed: int = 0,
) -> torch.Tensor:
    """Area-weighted uniform samples on a triangle mesh: vertices (V,3), faces (F,3) -> (n,3).

    Deterministic: the same mesh and seed give the same points. Faces are drawn by inverse
    CDF of their areas (zero-area faces never), points inside a face by the square-root
    barycentric map. Differentiable in ``vertices`` (the draws are fixed).
    """
    vertices = torch.as_tensor(vertices)
    if not vertices.is_floating_point():
        vertices = vertices.to(torch.float64)
    faces = torch.as_tensor(faces, dtype=torch.int64, device=vertices.device)
    if vertices.ndim != 2 or vertices.shape[-1] != 3 or faces.ndim != 2 or faces.shape[-1] != 3:
        raise ValueError(
            f"sample_surface_points: need vertices (V,3) and faces (F,3), "
            f"got {tuple(vertices.shape)} and {tuple(faces.shape)}"
        )
    corners = vertices[faces]  # (F,3,3)
    edge_1 = corners[:, 1] - corners[:, 0]
    edge_2 = corners[:, 2] - corners[:, 0]
    area = triangle_areas(vertices, faces)
    cdf = torch.cumsum(area.detach().to(torch.float64), 0)
    if not cdf[-1] > 0:
        raise ValueError("sample_surface_points: the mesh has zero total area")
    draws = torch.from_numpy(np.random.default_rng(seed).random((n, 3))).to(vertices.device)
    face = torch.searchsorted(cdf, draws[:, 0] * cdf[-1], right=True).clamp_max(faces.shape[0] - 1)
    root = torch.sqrt(draws[:, 1:2]).to(vertices.dtype)
    v = draws[:, 2:3].to(vertices.dtype)
    # p = (1 - sqrt(r1)) a + sqrt(r1) (1 - r2) b + sqrt(r1) r2 c: uniform in the triangle
    return corners[face, 0] + root * (1.0 - v) * edge_1[face] + root * v * edge_2[face]


def nearest_points(
    queries: torch.Tensor,
    points: torch.Tensor,
    max_pairs: int = DEFAULT_MAX_PAIRS,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For each query, the nearest of ``points``: queries (...,Q,3), points (...,P,3).

    Leading dims broadcast. Returns indices (...,Q) int64 into the P axis, vectors
    (...,Q,3) ``= points[index] - query`` and distances (...,Q). The search is exact (no
    matrix-product shortcut, whose rounding misorders near-ties at contact distances) and
    chunked so at most ``max_pairs`` query-point distances exist at once. The choice of
    neighbour is not differentiable; vectors and distances are, in queries and points.
    """
    if queries.shape[-1] != 3 or points.shape[-1] != 3 or queries.ndim < 2 or points.ndim < 2:
        raise ValueError(
            f"nearest_points: need queries (...,Q,3) and points (...,P,3), "
            f"got {tuple(queries.shape)} and {tuple(points.shape)}"
        )
    n_queries, n_points = queries.shape[-2], points.shape[-2]
    if n_points == 0:
        raise ValueError("nearest_points: points is empty (P = 0)")
    batch = torch.broadcast_shapes(queries.shape[:-2], points.shape[:-2])
    flat_queries = queries.expand(*batch, n_queries, 3).reshape(-1, n_queries, 3)
    flat_points = points.expand(*batch, n_points, 3).reshape(-1, n_points, 3)
    n_batch = flat_queries.shape[0]
    query_chunk = max(1, min(n_queries, max_pairs // n_points))
    batch_chunk = max(1, max_pairs // (query_chunk * n_points))
    indices = torch.empty(n_batch, n_queries, dtype=torch.int64, device=queries.device)
    with torch.no_grad():
        for b in range(0, n_batch, batch_chunk):
            chunk_points = flat_points[b : b + batch_chunk].detach()
            for q in range(0, n_queries, query_chunk):
                chunk_queries = flat_queries[b : b + batch_chunk, q : q + query_chunk].detach()
                distance = torch.cdist(
                    chunk_queries, chunk_points, compute_mode="donot_use_mm_for_euclid_dist"
                )
                indices[b : b + batch_chunk, q : q + query_chunk] = distance.argmin(-1)
    nearest = torch.gather(flat_points, 1, indices[..., None].expand(-1, -1, 3))
    vectors = (nearest - flat_queries).reshape(*batch, n_queries, 3)
    return indices.reshape(*batch, n_queries), vectors, torch.linalg.vector_norm(vectors, dim=-1)
