"""Signed-distance grids of object meshes and their differentiable trilinear lookup.

Sign convention: negative inside the object, positive outside (trimesh's
``proximity.signed_distance`` is the opposite). A grid is sampled at the nodes
``origin + spacing * (i, j, k)``: ``values[i, j, k]`` is the signed distance there, axis 0
along x, axis 1 along y, axis 2 along z, all in the mesh's own frame.

The unsigned distance at each node is exact (libigl's AABB point-to-triangle distance);
the sign comes from the generalized winding number, which degrades gracefully on meshes
with holes (real scans), where ray parity or pseudonormals give scattered wrong signs.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import igl
import numpy as np
import torch
import torch.nn.functional as F

from pipeline.geometry.nearest import triangle_areas

DEFAULT_SPACING = 0.01  # m: 1 cm nodes keep the mean error near the surface well under 2 mm
DEFAULT_PADDING = 0.05  # m beyond the mesh bounds on every side
DEFAULT_MAX_CELLS = 256**3


def _check_mesh(vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    """Raise ValueError naming the mesh when it cannot have a distance field."""
    if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.shape[0] == 0:
        raise ValueError(f"mesh {name!r}: vertices must be (V,3) with V > 0, got {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.shape[0] == 0:
        raise ValueError(f"mesh {name!r}: faces must be (F,3) with F > 0, got {faces.shape}")
    if not np.isfinite(vertices).all():
        raise ValueError(f"mesh {name!r}: vertices contain NaN or Inf")
    if faces.min() < 0 or faces.max() >= vertices.shape[0]:
        raise ValueError(
            f"mesh {name!r}: face indices must lie in [0, {vertices.shape[0] - 1}], "
            f"got [{faces.min()}, {faces.max()}]"
        )
    area = triangle_areas(torch.from_numpy(vertices), torch.from_numpy(faces))
    if not area.sum() > 0:
        raise ValueError(f"mesh {name!r}: all faces are degenerate (total area 0)")


def is_watertight(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether every edge of the mesh (V,3), (F,3) is shared by exactly two faces.

    Vertices at the same position count as one, so meshes split at texture seams (as
    OBJ/PLY loaders leave them) are judged by their geometry.
    """
    _, merged = np.unique(np.asarray(vertices), axis=0, return_inverse=True)
    welded = merged.reshape(-1)[np.asarray(faces)]
    edges = np.sort(
        np.concatenate([welded[:, [0, 1]], welded[:, [1, 2]], welded[:, [2, 0]]]), axis=1
    )
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool((counts == 2).all())


def mesh_signed_distance(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Signed distance (P,) of points (P,3) to the mesh vertices (V,3), faces (F,3); < 0 inside.

    Exact magnitude; inside where the fast generalized winding number has ``|w| > 0.5``
    (the absolute value makes a consistently inward-facing mesh work too).
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    points = np.ascontiguousarray(points, dtype=np.float64)
    squared, _, _ = igl.point_mesh_squared_distance(points, vertices, faces)
    winding = igl.fast_winding_number(vertices, faces, points)
    distance = np.sqrt(squared)
    return np.where(np.abs(winding) > 0.5, -distance, distance)


@dataclass(frozen=True, eq=False)
class SDFGrid:
    """A signed-distance grid: origin (3,) m, spacing m, values (D,H,W) along x, y, z."""

    origin: np.ndarray
    spacing: float
    values: np.ndarray

    def __post_init__(self) -> None:
        if np.shape(self.origin) != (3,):
            raise ValueError(f"SDFGrid: origin must have shape (3,), got {np.shape(self.origin)}")
        if not self.spacing > 0:
            raise ValueError(f"SDFGrid: spacing must be positive, got {self.spacing}")
        if np.ndim(self.values) != 3 or min(np.shape(self.values)) < 2:
            raise ValueError(
                "SDFGrid: values must be (D,H,W) with at least 2 nodes per axis, "
                f"got {np.shape(self.values)}"
            )

    @classmethod
    def from_mesh(
        cls,
        vertices: np.ndarray | torch.Tensor,
        faces: np.ndarray | torch.Tensor,
        spacing: float = DEFAULT_SPACING,
        padding: float = DEFAULT_PADDING,
        max_cells: int = DEFAULT_MAX_CELLS,
        name: str = "<unnamed>",
    ) -> SDFGrid:
        """Sample the signed distance of a triangle mesh (V,3), (F,3) on a grid in its frame.

        The grid covers the mesh bounds plus ``padding`` on each side, rounded out to whole
        cells. Raises ValueError (naming ``name``) for an empty or degenerate mesh or when
        the grid would exceed ``max_cells`` nodes; warns when the mesh is not watertight
        (its sign then comes from the winding number and is approximate near holes).
        """
        vertices = np.asarray(vertices, dtype=np.float64)
        faces = np.asarray(faces, dtype=np.int64)
        _check_mesh(vertices, faces, name)
        if not is_watertight(vertices, faces):
            warnings.warn(
                f"mesh {name!r} is not watertight: SDF sign from the generalized winding number, "
                "approximate near its holes",
                stacklevel=2,
            )
        low = vertices.min(axis=0) - padding
        high = vertices.max(axis=0) + padding
        shape = tuple(int(n) for n in np.ceil((high - low) / spacing - 1e-9).astype(np.int64) + 1)
        shape = tuple(max(n, 2) for n in shape)
        n_cells = int(np.prod(shape, dtype=np.int64))
        if n_cells > max_cells:
            raise ValueError(
                f"mesh {name!r}: SDF grid {shape} at spacing {spacing} m has {n_cells} nodes, "
                f"more than max_cells={max_cells}; use a larger spacing or raise max_cells"
            )
        axes = [low[i] + spacing * np.arange(shape[i]) for i in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        values = mesh_signed_distance(vertices, faces, nodes).reshape(shape)
        return cls(origin=low, spacing=float(spacing), values=values.astype(np.float32))

    def lookup(self, points: torch.Tensor) -> torch.Tensor:
        """Signed distance at points (...,3) in the mesh frame -> (...); see ``sdf_lookup``."""
        return sdf_lookup(self.values, self.origin, self.spacing, points)


def sdf_lookup(
    grid_values: torch.Tensor | np.ndarray,
    origin: torch.Tensor | np.ndarray,
    spacing: float,
    points: torch.Tensor,
) -> torch.Tensor:
    """Trilinear interpolation of a signed-distance grid at points (...,3) -> (...).

    grid_values (D,H,W) sampled at ``origin (3,) + spacing * (i, j, k)``. Differentiable in
    ``points`` (and in ``grid_values`` if it requires grad); computed in points' dtype.
    A point outside the grid's box reads the value at its nearest box point plus its
    distance to the box: positive, growing at slope 1, continuous at the box, and an upper
    bound on the true distance when the box surface is outside the object.
    """
    values = torch.as_tensor(grid_values, dtype=points.dtype, device=points.device)
    origin = torch.as_tensor(origin, dtype=points.dtype, device=points.device)
    if values.ndim != 3 or min(values.shape) < 2:
        raise ValueError(
            f"sdf_lookup: grid_values must be (D,H,W), >= 2 per axis, got {tuple(values.shape)}"
        )
    if points.shape[-1] != 3:
        raise ValueError(f"sdf_lookup: points must be (...,3), got {tuple(points.shape)}")
    extent = spacing * (torch.tensor(values.shape, dtype=points.dtype, device=points.device) - 1.0)
    upper = origin + extent
    clamped = torch.clamp(points, origin, upper)
    outside = torch.linalg.vector_norm(points - clamped, dim=-1)
    # grid_sample reads coordinates in [-1, 1] as (w, h, d): the grid is handed over as
    # (z, y, x) so that the points' (x, y, z) need no reordering (a copy per call of the
    # small grid instead of one of every point, in the forward and the backward pass)
    scale = 2.0 / extent
    grid = torch.addcmul(-1.0 - origin * scale, clamped, scale).reshape(1, 1, 1, -1, 3)
    inside = F.grid_sample(
        values.permute(2, 1, 0)[None, None], grid, mode="bilinear", padding_mode="border", align_corners=True
    )
    return inside.reshape(points.shape[:-1]) + outside
