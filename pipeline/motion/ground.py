"""Find the ground plane of a camera set-up from where bodies and objects touch it.

Contacts are taken per *group*: the vertices of one body (or one object) in one frame.
The lowest vertices of a group lie on the floor whenever it stands on it, so a plane
through the lowest points of many groups - all frames of all sequences filmed by one fixed
camera - is the floor, and the more the people moved about, the better it is fixed.
`contact_mask` picks, per group, the vertices within a band of the group's lowest one
along a normal; `fit_ground_plane` fits one plane through points robustly (seeded RANSAC
scored by points on the plane minus points under it, so the lowest well-supported plane
wins, then least squares on its inliers); `refine_ground` alternates the two from a rough
up direction with a narrowing band, so a camera tilted by tens of degrees is levelled.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

UP = np.array([0.0, 1.0, 0.0])
# Bands (m) of the first rounds of `refine_ground`: wide enough at first to hold both
# feet of a body seen from a camera tilted by ~30 degrees, then narrowing to the contacts.
ROUGH_BANDS = (0.3, 0.1, 0.03, 0.01, 0.003)


@dataclass(frozen=True)
class GroundPlane:
    """Points ``x`` on the ground satisfy ``x @ normal == height``."""

    normal: np.ndarray  # (3,) unit, towards the rough up direction
    height: float
    n_inliers: int  # points within the inlier distance of the plane
    n_points: int
    determined: bool  # False: the points do not fix a plane (too few, or along a line)

    def tilt_deg(self, up: np.ndarray = UP) -> float:
        """Angle between the plane's normal and ``up`` (3,), in degrees."""
        u = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
        return float(np.degrees(np.arccos(np.clip(self.normal @ u, -1.0, 1.0))))


def lowest_points(vertices: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """The lowest vertex along ``up`` of each frame: (T,V,3) -> (T,3)."""
    heights = vertices @ up
    return vertices[np.arange(vertices.shape[0]), heights.argmin(axis=1)]


def grouped(vertices: np.ndarray, first_group: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Posed vertices (T,V,3) -> points (T*V,3) and their group ids (T*V,): one group per
    frame, numbered from ``first_group``."""
    v = np.asarray(vertices)
    t, n = v.shape[0], v.shape[1] if v.ndim == 3 else 0
    return v.reshape(-1, 3), np.repeat(np.arange(first_group, first_group + t), n)


def contact_mask(points: np.ndarray, groups: np.ndarray, normal: np.ndarray, band: float) -> np.ndarray:
    """Which points (N,3) lie at most ``band`` m above the lowest point of their group along
    ``normal`` (3,); ``groups`` (N,) ids, each group's points contiguous. -> (N,) bool."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    h = np.asarray(points, dtype=np.float64) @ np.asarray(normal, dtype=np.float64)
    starts = np.r_[0, np.flatnonzero(np.diff(groups)) + 1]
    counts = np.diff(np.r_[starts, len(h)])
    return h <= np.repeat(np.minimum.reduceat(h, starts), counts) + band


def plane_fit(points: np.ndarray, up: np.ndarray = UP) -> tuple[np.ndarray, float, np.ndarray]:
    """Least-squares plane through ``points`` (N,3): (unit normal (3,) towards ``up``, height
    of the plane along it, singular values (3,) of the centred points)."""
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2] * (1.0 if vt[2] @ up >= 0 else -1.0)
    return normal, float(centre @ normal), s


def fit_ground_plane(points: np.ndarray, up: np.ndarray = UP, inlier: float = 0.005, trials: int = 256,
                     max_tilt_deg: float = 45.0, min_spread: float = 0.05, max_scored: int = 20000,
                     seed: int = 0) -> GroundPlane:
    """The ground plane through candidate contact points (N,3), ``up`` (3,) the rough up.

    RANSAC over ``trials`` seeded point triples whose plane is within ``max_tilt_deg`` of
    ``up``: score = points within ``inlier`` m of it minus points more than ``inlier`` m under
    it (scored on at most ``max_scored`` points), then least squares on the best plane's
    inliers, repeated until they no longer change. The plane counts as undetermined
    (``determined`` False, normal = ``up``) when its inliers do not spread at least
    ``min_spread`` m (standard deviation) along their second principal axis: the points lie
    near a line and the tilt about that line is free.
    """
    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = pts.shape[0]
    if n < 3:
        return GroundPlane(up.copy(), float((pts @ up).min()) if n else 0.0, n, n, False)
    rng = np.random.default_rng(seed)
    scored = pts if n <= max_scored else pts[np.sort(rng.choice(n, max_scored, replace=False))]
    triples = rng.integers(0, n, size=(trials, 3))
    a, b, c = pts[triples[:, 0]], pts[triples[:, 1]], pts[triples[:, 2]]
    normals = np.cross(b - a, c - a)
    length = np.linalg.norm(normals, axis=1)
    ok = length > 1e-9
    normals[ok] /= length[ok, None]
    normals *= np.where(normals @ up >= 0, 1.0, -1.0)[:, None]
    ok &= normals @ up >= np.cos(np.radians(max_tilt_deg))
    # the rough up through the lowest point is always a candidate
    normals = np.vstack([normals[ok], up])
    heights = np.r_[np.einsum("ij,ij->i", normals[:-1], a[ok]), (pts @ up).min()]
    best, best_score = len(normals) - 1, -np.inf
    for start in range(0, len(normals), 64):
        d = scored @ normals[start:start + 64].T - heights[start:start + 64]  # (M, k) signed distances
        score = (np.abs(d) <= inlier).sum(axis=0) - (d < -inlier).sum(axis=0)
        k = int(score.argmax())
        if score[k] > best_score:
            best, best_score = start + k, score[k]
    normal, height = normals[best], float(heights[best])
    keep = np.abs(pts @ normal - height) <= inlier
    spread = 0.0
    for _ in range(20):
        if keep.sum() < 3:
            break
        normal, height, s = plane_fit(pts[keep], up)
        spread = s[1] / np.sqrt(keep.sum())
        new_keep = np.abs(pts @ normal - height) <= inlier
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    if spread < min_spread:
        return GroundPlane(up.copy(), float((pts @ up).min()), int(keep.sum()), n, False)
    return GroundPlane(normal, height, int(keep.sum()), n, True)


def refine_ground(points: np.ndarray, groups: np.ndarray, up: np.ndarray = UP,
                  bands: Sequence[float] = ROUGH_BANDS, contact_band: float = 1e-4, inlier: float = 0.005,
                  rounds: int = 10, seed: int = 0) -> GroundPlane:
    """The ground plane of grouped points (N,3) / (N,) (see `contact_mask`), from ``up`` (3,).

    Each round fits `fit_ground_plane` to the `contact_mask` points along the current
    normal, with the next of ``bands`` and then ``contact_band``, until the normal stops
    moving (at most ``rounds`` rounds after ``bands``).
    """
    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    normal = up
    plane = GroundPlane(up.copy(), 0.0, 0, 0, False)
    for i, band in enumerate([*bands, *([contact_band] * rounds)]):
        plane = fit_ground_plane(points[contact_mask(points, groups, normal, band)], up, inlier=inlier, seed=seed)
        moved = float(np.arccos(np.clip(plane.normal @ normal, -1.0, 1.0)))
        normal = plane.normal
        if i >= len(bands) and moved < 1e-9:
            break
    return plane

