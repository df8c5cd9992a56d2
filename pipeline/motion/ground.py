"""Find the ground: its normal (for tilted camera frames) and its height.

Both work on the lowest point of the body (and object) per frame, which lies on the floor
whenever a foot is planted: a plane fitted through those points, with outliers (frames
with both feet in the air, a foot under the floor) trimmed, gives the ground.
"""

from __future__ import annotations

import numpy as np


def lowest_points(vertices: np.ndarray, up: np.ndarray = np.array([0.0, 1.0, 0.0])) -> np.ndarray:
    """The lowest vertex along ``up`` of each frame: (T,V,3) -> (T,3)."""
    heights = vertices @ up
    return vertices[np.arange(vertices.shape[0]), heights.argmin(axis=1)]


def fit_ground_normal(points: np.ndarray, up: np.ndarray = np.array([0.0, 1.0, 0.0]),
                      inlier: float = 0.01, iterations: int = 10, min_spread: float = 0.05) -> np.ndarray:
    """Unit normal (3,) of the plane through ``points`` (N,3), oriented towards ``up``.

    Iteratively re-fitted on the points no more than ``inlier`` m above the current plane
    (starting from all of them), so frames not touching the floor do not tilt it.
    Needs the points spread in two directions (std >= ``min_spread`` m along the second
    principal axis: the person moved about, or both feet touched); otherwise the plane's
    tilt is not determined by the data and ``up`` is returned unchanged.
    """
    pts = np.asarray(points, dtype=np.float64)
    keep = np.ones(len(pts), dtype=bool)
    normal = np.asarray(up, dtype=np.float64)
    for _ in range(iterations):
        sel = pts[keep]
        if sel.shape[0] < 3:
            break
        centred = sel - sel.mean(0)
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        if s[1] / np.sqrt(sel.shape[0]) < min_spread:  # points near a line: tilt undetermined
            return np.asarray(up, dtype=np.float64)
        normal = vt[2] * np.sign(vt[2] @ up)
        new_keep = (pts - sel.mean(0)) @ normal <= inlier
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    return normal


def ground_height(body_vertices: np.ndarray, object_vertices: np.ndarray | None,
                  frames: int) -> float:
    """Lowest y over the first ``frames`` frames (all when 0) of body and object vertices."""
    sl = slice(None) if frames <= 0 else slice(0, frames)
    low = body_vertices[sl, :, 1].min()
    if object_vertices is not None and object_vertices.size:
        low = min(low, object_vertices[sl, :, 1].min())
    return float(low)
