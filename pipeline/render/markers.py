"""The 77 markers as a mesh to draw: a small sphere per marker and thin tubes for a few
bones between markers the marker set names, plus the body's facing from its waist markers.

Marker k is the same place in every marker set (`pipeline.body.marker_sets`), so the bones
are named once, in the packaged set's labels. They join only markers whose label is
certain there (not its ``reconstructed_names``).
"""

from __future__ import annotations

import numpy as np

from pipeline.body.marker_sets import load_marker_set

MARKER_RADIUS = 0.02  # m
BONE_RADIUS = 0.008   # m
# (marker, marker): head ring, neck and shoulders, arms and hands, torso and hips, legs and feet
BONES: tuple[tuple[str, str], ...] = (
    ("LFHD", "RFHD"), ("RFHD", "RBHD"), ("RBHD", "LBHD"), ("LBHD", "LFHD"), ("LFHD", "C7"), ("RFHD", "C7"),
    ("C7", "CLAV"), ("CLAV", "STRN"), ("LSHO", "CLAV"), ("RSHO", "CLAV"), ("LSHO", "C7"), ("RSHO", "C7"),
    ("LSHO", "LELB"), ("LELB", "LIWR"), ("LELB", "LOWR"), ("LIWR", "LOWR"), ("LIWR", "LTHUMBTIP"),
    ("LIWR", "LINDEXTIP"), ("LOWR", "LMIDDLETIP"), ("LOWR", "LPINKYTIP"),
    ("RSHO", "RELB"), ("RELB", "RIWR"), ("RELB", "ROWR"), ("RIWR", "ROWR"), ("RIWR", "RTHUMBTIP"),
    ("RIWR", "RINDEXTIP"), ("ROWR", "RMIDDLETIP"), ("ROWR", "RPINKYTIP"),
    ("STRN", "LFWT"), ("STRN", "RFWT"), ("C7", "LBWT"), ("C7", "RBWT"),
    ("LFWT", "RFWT"), ("LBWT", "RBWT"), ("LFWT", "LBWT"), ("RFWT", "RBWT"),
    ("LFWT", "LKNE"), ("LKNE", "LANK"), ("LANK", "LHEE"), ("LANK", "LTOE"), ("LHEE", "LTOE"),
    ("RFWT", "RKNE"), ("RKNE", "RANK"), ("RANK", "RHEE"), ("RANK", "RTOE"), ("RHEE", "RTOE"),
)
LEFT_WAIST, RIGHT_WAIST = ("LFWT", "LBWT"), ("RFWT", "RBWT")
UP = np.array([0.0, 1.0, 0.0])


def marker_names() -> tuple[str, ...]:
    """The 77 marker labels in InterAct order (the packaged smplh set's; every set shares the order)."""
    return load_marker_set("smplh").names


def bone_indices(names: tuple[str, ...], bones: tuple[tuple[str, str], ...] = BONES) -> np.ndarray:
    """Marker index pairs (K,2) int64 of ``bones`` in a marker set whose labels are ``names``."""
    where = {n: i for i, n in enumerate(names)}
    unknown = sorted({n for pair in bones for n in pair} - set(where))
    if unknown:
        raise ValueError(f"bones name markers {unknown} that the marker set does not label")
    return np.array([[where[a], where[b]] for a, b in bones], dtype=np.int64)


def unit_sphere(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """An octahedron split ``subdivisions`` times onto the unit sphere: (vertices (V,3), faces (F,3)).

    Outward winding; 1 subdivision gives 18 vertices and 32 faces.
    """
    verts = [np.array(v, float) for v in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))]
    faces = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    for _ in range(subdivisions):
        middle: dict[tuple[int, int], int] = {}
        split = []
        for a, b, c in faces:
            ab, bc, ca = (_midpoint(verts, middle, i, j) for i, j in ((a, b), (b, c), (c, a)))
            split += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
        faces = split
    return np.stack(verts), np.asarray(faces, dtype=np.int64)


def _midpoint(verts: list[np.ndarray], middle: dict[tuple[int, int], int], i: int, j: int) -> int:
    """Index of the unit vector halfway between vertices i and j, appended to ``verts`` once."""
    key = (min(i, j), max(i, j))
    if key not in middle:
        v = verts[i] + verts[j]
        verts.append(v / np.linalg.norm(v))
        middle[key] = len(verts) - 1
    return middle[key]


def spheres(centres: np.ndarray, radius: float, subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A sphere of ``radius`` about each of ``centres`` (T,K,3): (vertices (T, K*V, 3), faces (K*F, 3))."""
    unit, faces = unit_sphere(subdivisions)
    centres = np.asarray(centres, float)
    t, k = centres.shape[:2]
    verts = centres[:, :, None] + radius * unit  # (T,K,V,3)
    offsets = len(unit) * np.arange(k)[:, None, None]
    return verts.reshape(t, k * len(unit), 3), (faces[None] + offsets).reshape(-1, 3)


def tubes(starts: np.ndarray, ends: np.ndarray, radius: float, sides: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Open prisms of ``sides`` around segments ``starts`` -> ``ends`` (T,K,3) each:
    (vertices (T, K*2*sides, 3), faces (K*2*sides, 3)). A segment of zero length gives a
    degenerate tube (no pixels)."""
    starts, ends = np.asarray(starts, float), np.asarray(ends, float)
    t, k = starts.shape[:2]
    axis = ends - starts
    axis = axis / (np.linalg.norm(axis, axis=-1, keepdims=True) + 1e-12)
    # any direction not along the axis gives the ring's plane; +y unless the bone is nearly vertical
    helper = np.where(np.abs(axis[..., 1:2]) > 0.9, [1.0, 0.0, 0.0], UP)
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u, axis=-1, keepdims=True) + 1e-12
    w = np.cross(axis, u)
    angle = 2 * np.pi * np.arange(sides) / sides
    ring = radius * (np.cos(angle)[:, None] * u[:, :, None] + np.sin(angle)[:, None] * w[:, :, None])  # (T,K,S,3)
    verts = np.concatenate([starts[:, :, None] + ring, ends[:, :, None] + ring], axis=2)  # (T,K,2S,3)
    i = np.arange(sides)
    j = (i + 1) % sides
    quad = np.concatenate([np.stack([i, j, sides + j], 1), np.stack([i, sides + j, sides + i], 1)])  # (2S,3)
    faces = quad[None] + 2 * sides * np.arange(k)[:, None, None]
    return verts.reshape(t, k * 2 * sides, 3), faces.reshape(-1, 3)


def marker_mesh(markers: np.ndarray, bones: np.ndarray, marker_radius: float = MARKER_RADIUS,
                bone_radius: float = BONE_RADIUS) -> tuple[np.ndarray, np.ndarray]:
    """Spheres at ``markers`` (T,77,3) and tubes along ``bones`` (K,2) marker index pairs:
    (vertices (T,V,3), faces (F,3)) of one mesh."""
    markers = np.asarray(markers, float)
    sphere_v, sphere_f = spheres(markers, marker_radius)
    bones = np.asarray(bones, dtype=np.int64).reshape(-1, 2)
    if not len(bones):
        return sphere_v, sphere_f
    tube_v, tube_f = tubes(markers[:, bones[:, 0]], markers[:, bones[:, 1]], bone_radius)
    return np.concatenate([sphere_v, tube_v], axis=1), np.concatenate([sphere_f, tube_f + sphere_v.shape[1]])


def facing(markers: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Body facing angles (T,) about +y (0: facing +z, as `pipeline.render.camera.heading`) of
    markers (T,77,3): forward is the right-to-left waist vector crossed with +y, since a
    body facing +z has its left side at +x."""
    left = np.asarray(markers, float)[:, [names.index(n) for n in LEFT_WAIST]].mean(axis=1)
    right = np.asarray(markers, float)[:, [names.index(n) for n in RIGHT_WAIST]].mean(axis=1)
    forward = np.cross(left - right, UP)
    return np.arctan2(forward[:, 0], forward[:, 2])
