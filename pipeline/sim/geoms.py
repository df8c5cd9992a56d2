"""Collision shapes sized from the skinned rest vertices (the SMPL-humanoid recipe of PHC /
SMPLSim): capsules along the limbs, boxes for feet and toes, spheres for pelvis, head and hands.
Pure functions of the rest skeleton; lengths in metres in the body's own frame (origin at its
joint, axes the world's: the rest pose has no rotation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from pipeline.sim.skeleton import BODY_JOINTS, RestSkeleton

# the segment each body's capsule runs along: body -> the child joint its vertices reach
BONE_CHILD = {1: 4, 2: 5, 3: 6, 4: 7, 5: 8, 6: 9, 9: 12, 12: 15, 13: 16, 14: 17, 16: 18, 17: 19,
              18: 20, 19: 21}
BOXES = (7, 8, 10, 11)  # ankles and feet: the soles stand flat
SPHERES = (0, 15, 20, 21)  # pelvis, head, hands
# the torso's and knees' vertex groups bulge past their bones; their capsules are thinned so
# that neighbours do not overlap at rest (PHC shrinks the same parts)
SHRINK = {"spine": 0.8, "knee": 0.85}
MIN_SIZE = 0.01


@dataclass(frozen=True)
class Geom:
    """One collision shape: kind capsule | box | sphere; for a capsule ``start``/``end`` (3,)
    and ``size`` (radius,); for a box ``centre`` (3,) and ``size`` half-extents (3,); for a
    sphere ``centre`` and ``size`` (radius,)."""

    kind: str
    size: tuple[float, ...]
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    end: tuple[float, float, float] = (0.0, 0.0, 0.0)


def hull_volume(points: np.ndarray) -> float:
    """Volume (m^3) of the convex hull of ``points`` (P,3); 0 when they span no volume."""
    if len(points) < 4:
        return 0.0
    try:
        return float(ConvexHull(points).volume)
    except QhullError:
        return 0.0


def capsule_radius(volume: float, length: float) -> float:
    """The radius r of a capsule of cylinder length L with volume V: pi r^2 L + 4/3 pi r^3 = V."""
    if volume <= 0:
        return MIN_SIZE
    roots = np.roots([4 / 3 * np.pi, np.pi * length, 0.0, -volume])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return float(max(real[real > 0].max(initial=MIN_SIZE), MIN_SIZE))


def sphere_radius(volume: float) -> float:
    return max(float(np.cbrt(3 * volume / (4 * np.pi))), MIN_SIZE)


def body_geoms(skeleton: RestSkeleton) -> list[Geom]:
    """(22) the one collision shape of each body joint, in that joint's frame."""
    out = []
    for j, name in enumerate(BODY_JOINTS):
        local = skeleton.vertices[skeleton.part == j] - skeleton.joints[j]
        volume = hull_volume(local)
        if j in BONE_CHILD:
            bone = skeleton.joints[BONE_CHILD[j]] - skeleton.joints[j]
            length = 0.6 * float(np.linalg.norm(bone))
            radius = capsule_radius(volume, length)
            radius *= next((s for key, s in SHRINK.items() if key in name), 1.0)
            out.append(Geom("capsule", (radius,), start=tuple(0.2 * bone), end=tuple(0.8 * bone)))
        elif j in BOXES:
            if len(local) == 0:
                out.append(Geom("box", (MIN_SIZE,) * 3))
                continue
            lo, hi = local.min(0), local.max(0)
            out.append(Geom("box", tuple(np.maximum((hi - lo) / 2, MIN_SIZE / 2)), centre=tuple((hi + lo) / 2)))
        else:
            centre = local.mean(0) if len(local) else np.zeros(3)
            out.append(Geom("sphere", (sphere_radius(volume),), centre=tuple(centre)))
    return out
