"""How a hand holds an object in the SYNTHETIC motions: where the palm goes on the surface,
how the fingers close, and how far the closed hand must back off so that it does not sink in.

Grips are placed in the object's template frame: a point for the hand's palm (or hook)
point and the hand's rotation from its rest (T-pose) orientation.
"""

from __future__ import annotations

from functools import lru_cache

import igl
import numpy as np
import trimesh

from pipeline.synth.motion_rig import (
    PALM_NORMAL_REST,
    J,
    Rig,
    finger_curl,
    hand_rotation,
    posed_vertices,
)
from pipeline.synth.objects import ObjectSpec

CURLS = np.linspace(-0.6, 1.3, 20)  # finger / thumb flexions tried when closing a hand
MAX_CURL_PENETRATION = 0.003  # fingers close until they would sink deeper than this (m)
BACK_OFF = 0.015  # the most a closed hand may back off the surface to sink no deeper (m)


@lru_cache(maxsize=32)
def _curled_hands(rig: Rig, side: str) -> np.ndarray:
    """Hand vertices (C,H,3) with fingers and thumb flexed by each of CURLS, the arm at rest."""
    pose = np.zeros((CURLS.shape[0], rig.n_joints, 3))
    pose[:, rig.hand_joints[side]] = finger_curl(rig, side, CURLS)
    return posed_vertices(rig, pose, np.zeros((CURLS.shape[0], 3)))[:, rig.hand_vertices[side]]


def _hand_vertices(rig: Rig, side: str, ref: str) -> np.ndarray:
    """`_curled_hands` relative to the rest ``ref`` point (palm | hook)."""
    return _curled_hands(rig, side) - (rig.joints[J[f"{side}_wrist"]] + rig.grip_point(side, ref))


def fit_grip(rig: Rig, side: str, point: np.ndarray, rot: np.ndarray, mesh: trimesh.Trimesh,
             ref: str = "palm") -> tuple[np.ndarray, tuple[float, float]]:
    """Close the hand on ``mesh``, its ``ref`` point at ``point`` with rotation ``rot`` (object
    frame). Fingers and thumb each flex as far as they can without sinking deeper than
    MAX_CURL_PENETRATION; where the closed hand still sinks (a wrap round a thin handle),
    the fingers open step by step and the hand may back off along its palm normal (up to
    BACK_OFF) until it does not, or else the least sinking of these grips is taken.
    Returns (the hand's point (3,), (finger, thumb) flexion)."""
    owner = rig.model.lbs_weights.numpy().argmax(axis=1)[rig.hand_vertices[side]]
    thumb_ids = np.isin(owner, rig.hand_joints[side][12:])
    v, f = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    verts = _hand_vertices(rig, side, ref) @ rot.T + point
    sd = np.stack([igl.signed_distance(pts, v, f)[0] for pts in verts])  # (C,H)
    best = []
    for ids in (~thumb_ids, thumb_ids):
        depth = -sd[:, ids].min(axis=1)
        ok = np.flatnonzero(depth <= MAX_CURL_PENETRATION)
        best.append(int(ok.max() if ok.size else np.argmin(depth)))
    normal = rot @ PALM_NORMAL_REST
    shifts = np.linspace(0.0, BACK_OFF, 21)
    least = (np.inf, point, best[0])
    for k in range(best[0], -1, -1):
        hand = np.where(thumb_ids[:, None], verts[best[1]], verts[k])
        moved = (hand[None] - shifts[:, None, None] * normal).reshape(-1, 3)
        depth = -igl.signed_distance(moved, v, f)[0].reshape(len(shifts), -1).min(axis=1)
        ok = np.flatnonzero(depth <= MAX_CURL_PENETRATION)
        if ok.size:
            return point - normal * shifts[ok[0]], (float(CURLS[k]), float(CURLS[best[1]]))
        if depth.min() < least[0]:
            least = (depth.min(), point - normal * shifts[np.argmin(depth)], k)
    # nothing sinks less than the limit: the least sinking grip
    return least[1], (float(CURLS[least[2]]), float(CURLS[best[1]]))


def side_point(mesh: trimesh.Trimesh, side_sign: float, y: float, z: float = 0.0) -> np.ndarray:
    """The surface point of ``mesh`` farthest along x*side_sign at height ``y`` and depth ``z``."""
    v = mesh.vertices
    x = side_sign * (v[:, 0] * side_sign).max()
    origin = np.array([[x + side_sign * 0.5, y, z]])
    locs, _, _ = mesh.ray.intersects_location(origin, np.array([[-side_sign, 0.0, 0.0]]))
    if len(locs) == 0:
        raise RuntimeError(f"object has no surface at height {y:.3f} on the {side_sign:+.0f}x side")
    return locs[np.argmax(locs[:, 0] * side_sign)]


def back_point(mesh: trimesh.Trimesh, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    """The surface point of ``mesh`` hit from behind (-z) at (x, y) and the outward normal there."""
    locs, _, tri = mesh.ray.intersects_location(np.array([[x, y, -2.0]]), np.array([[0.0, 0.0, 1.0]]))
    if len(locs) == 0:
        raise RuntimeError(f"object has no back surface at x={x:.3f}, y={y:.3f}")
    k = np.argmin(locs[:, 2])
    return locs[k], mesh.face_normals[tri[k]]


def handle_grip(side: str, obj: ObjectSpec, normal_obj: np.ndarray, thumb_obj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Palm point and hand rotation (object frame) closing around ``obj.handle`` with the palm
    facing ``normal_obj`` and the thumb along ``thumb_obj``."""
    h = obj.handle
    if h is None:
        raise ValueError(f"object {obj.source}/{obj.name} has no handle to grip")
    n = normal_obj - (normal_obj @ h.axis) * h.axis
    n = n / np.linalg.norm(n)
    t = np.sign(thumb_obj @ h.axis) * h.axis
    fingers = np.cross(n, t) if side == "right" else np.cross(t, n)
    return h.point - n * h.radius, hand_rotation(side, fingers, n)


def side_grip(obj: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """Right palm on the object's -x side at mid height, fingers forward."""
    v = obj.mesh.vertices
    frac = 0.5 if obj.kind == "sphere" else 0.55
    point = side_point(obj.mesh, -1.0, v[:, 1].min() + frac * (v[:, 1].max() - v[:, 1].min()))
    return point, hand_rotation("right", np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
