"""A deterministic sample of the body surface that stands in for the full mesh.

Distances between a body and an object only need the vertices that can touch it, and the
paper's figures are fractions and maxima over vertices, which a well spread sample keeps:
all hand vertices (where contact is decided), and farthest-point samples of the rest of
the body on the rest template. Each sampled vertex carries the number of full-mesh
vertices it stands for (its Voronoi cell on the template within its region), so weighted
sums and fractions over the sample estimate those over the full mesh
(tests/quality/test_surface.py measures the difference on whole clips).

Body regions come from each vertex's dominant skinning joint, which names the same places
on SMPL-H and SMPL-X (the 22 body joints are shared; the hands are the last 30 joints).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

WRISTS = (20, 21)  # left, right: the parents of each hand's finger chains in both families
FEET = (7, 8, 10, 11)  # ankles and feet (toes) in both families
TORSO = (0, 3, 6, 9)  # pelvis, spine1-3
FOREARMS = (18, 19)  # elbows: the joints that carry the forearms
QUALITY_BODY_VERTICES = 1000  # body samples off the hands of the quality figures' sample


def hand_joint_ids(n_joints: int) -> tuple[list[int], list[int]]:
    """The 15 joints of the left and of the right hand, for a 55-joint (SMPL-X) or 52-joint
    (SMPL-H) tree: the last 30 joints, left hand first."""
    return list(range(n_joints - 30, n_joints - 15)), list(range(n_joints - 15, n_joints))


@dataclass(frozen=True)
class SurfaceSample:
    """Vertex ids (K,) int64, weights (K,) full-mesh vertices per sample, region masks (K,) bool."""

    ids: np.ndarray
    weights: np.ndarray
    left_hand: np.ndarray
    right_hand: np.ndarray
    feet: np.ndarray
    torso: np.ndarray
    forearms: np.ndarray

    @property
    def hands(self) -> np.ndarray:
        return self.left_hand | self.right_hand

    def subset(self, keep: np.ndarray) -> SurfaceSample:
        """The sample restricted to ``keep`` (K,) bool."""
        return SurfaceSample(**{name: getattr(self, name)[keep] for name in self.__dataclass_fields__})

    @property
    def n_full(self) -> float:
        """Vertices of the full mesh (the sum of the weights)."""
        return float(self.weights.sum())


def farthest_points(points: np.ndarray, n: int) -> np.ndarray:
    """Indices (min(n, P),) of a farthest-point sample of points (P,3), starting from index 0."""
    n = min(n, points.shape[0])
    chosen = np.empty(n, dtype=np.int64)
    chosen[0] = 0
    distance = np.linalg.norm(points - points[0], axis=1)
    for i in range(1, n):
        chosen[i] = int(np.argmax(distance))
        distance = np.minimum(distance, np.linalg.norm(points - points[chosen[i]], axis=1))
    return np.sort(chosen)


def _sample_region(template: np.ndarray, members: np.ndarray, n: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Sampled vertex ids of one region (members (M,) ids) and the cell size of each."""
    if n is None or n >= members.shape[0]:
        return members, np.ones(members.shape[0])
    picked = members[farthest_points(template[members], n)]
    _, owner = cKDTree(template[picked]).query(template[members])
    return picked, np.bincount(owner, minlength=picked.shape[0]).astype(np.float64)


def sample_body_surface(template: np.ndarray, lbs_weights: np.ndarray, n_body: int = 1000,
                        n_hand: int | None = None) -> SurfaceSample:
    """Sample of a body mesh: rest template (V,3), skinning weights (V,J).

    ``n_body`` farthest-point samples off the hands; per hand all its vertices
    (``n_hand=None``) or ``n_hand`` farthest-point samples.
    """
    template = np.asarray(template, dtype=np.float64)
    dominant = np.asarray(lbs_weights).argmax(axis=1)
    n_joints = np.asarray(lbs_weights).shape[1]
    left, right = hand_joint_ids(n_joints)
    regions = {
        "left_hand": np.flatnonzero(np.isin(dominant, [WRISTS[0], *left])),
        "right_hand": np.flatnonzero(np.isin(dominant, [WRISTS[1], *right])),
    }
    regions["body"] = np.setdiff1d(np.arange(template.shape[0]), np.r_[regions["left_hand"], regions["right_hand"]])
    ids, weights, labels = [], [], []
    for name, members in regions.items():
        picked, cells = _sample_region(template, members, n_body if name == "body" else n_hand)
        ids.append(picked)
        weights.append(cells)
        labels += [name] * picked.shape[0]
    ids_all = np.concatenate(ids)
    labels = np.asarray(labels)
    order = np.argsort(ids_all, kind="stable")
    ids_all, labels = ids_all[order], labels[order]
    dom = dominant[ids_all]
    return SurfaceSample(
        ids=ids_all, weights=np.concatenate(weights)[order],
        left_hand=labels == "left_hand", right_hand=labels == "right_hand",
        feet=np.isin(dom, FEET), torso=np.isin(dom, TORSO), forearms=np.isin(dom, FOREARMS))


@lru_cache(maxsize=8)
def _cached(key: bytes, shape: tuple, wkey: bytes, wshape: tuple, n_body: int, n_hand: int | None) -> SurfaceSample:
    template = np.frombuffer(key, dtype=np.float64).reshape(shape)
    weights = np.frombuffer(wkey, dtype=np.float64).reshape(wshape)
    return sample_body_surface(template, weights, n_body, n_hand)


def layer_surface(layer, n_body: int = 1000, n_hand: int | None = None) -> SurfaceSample:
    """`sample_body_surface` of an smplx layer's template and weights (cached per model)."""
    template = np.ascontiguousarray(layer.v_template.detach().cpu().numpy(), dtype=np.float64)
    weights = np.ascontiguousarray(layer.lbs_weights.detach().cpu().numpy(), dtype=np.float64)
    return _cached(template.tobytes(), template.shape, weights.tobytes(), weights.shape, n_body, n_hand)


def quality_surface(layer) -> SurfaceSample:
    """The one sample every quality figure is taken on: every hand vertex and
    ``QUALITY_BODY_VERTICES`` farthest-point samples of the rest (not a knob: figures of
    different stages must be taken on the same vertices to compare)."""
    return layer_surface(layer, QUALITY_BODY_VERTICES)
