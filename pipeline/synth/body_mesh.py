"""The rest surface of the SYNTHETIC body models: a closed triangle mesh of a person.

The person stands in the SMPL rest pose (T-pose, arms straight out, palms down), y up,
facing +z, metres, with the pelvis joint at the origin; the person's left is +x. The
surface is the union of closed tubes (torso, neck, head, nose, ears, legs, feet, arms,
palms, five fingers per hand) built with ``manifold3d``, so it is closed and manifold by
construction. Longest-edge splits then bring it to an exact vertex count, and the denser
SMPL-X sampling is a further refinement of the SMPL-H one, so both lie on one surface.

Everything here depends on nothing random: the surface is the same for every seed.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import manifold3d
import numpy as np
from scipy.interpolate import PchipInterpolator

SMPLH_VERTEX_COUNT = 6890
SMPLX_VERTEX_COUNT = 10475

FINGERS = ("index", "middle", "pinky", "ring", "thumb")  # the smplx joint order of a hand

# Rest joint centres of the neutral body, left side (+x); the right side is the mirror.
_CENTRE_JOINTS = {
    "pelvis": (0.0, 0.0, 0.0),
    "spine1": (0.0, 0.105, -0.015),
    "spine2": (0.0, 0.235, -0.010),
    "spine3": (0.0, 0.295, 0.0),
    "neck": (0.0, 0.505, -0.020),
    "head": (0.0, 0.585, 0.0),
    "jaw": (0.0, 0.570, 0.020),
}
_LEFT_JOINTS = {
    "hip": (0.082, -0.085, -0.005),
    "knee": (0.098, -0.505, 0.005),
    "ankle": (0.090, -0.895, -0.035),
    "foot": (0.098, -0.943, 0.090),
    "collar": (0.075, 0.425, -0.010),
    "shoulder": (0.185, 0.440, -0.015),
    "elbow": (0.445, 0.440, -0.025),
    "wrist": (0.695, 0.440, -0.015),
    "eye_smplhf": (0.032, 0.655, 0.078),
}
GROUND_Y = -0.965  # sole height of the neutral rest body

# Fingers of the left hand: knuckle (joint 1), direction, phalanx lengths to joints 2, 3 and
# the tip, and tube radii at joints 1, 2, 3 and near the tip.
_LEFT_FINGERS = {
    "index": ((0.787, 0.440, 0.0135), (1.0, 0.0, 0.07), (0.042, 0.025, 0.022),
              (0.0088, 0.0080, 0.0072, 0.0064)),
    "middle": ((0.792, 0.440, -0.0080), (1.0, 0.0, 0.0), (0.046, 0.029, 0.023),
               (0.0090, 0.0082, 0.0074, 0.0066)),
    "ring": ((0.787, 0.440, -0.0285), (1.0, 0.0, -0.06), (0.043, 0.027, 0.022),
             (0.0085, 0.0078, 0.0070, 0.0062)),
    "pinky": ((0.777, 0.438, -0.0475), (1.0, 0.0, -0.14), (0.034, 0.020, 0.019),
              (0.0075, 0.0068, 0.0061, 0.0055)),
}
_LEFT_THUMB = {  # carpometacarpal (thumb1), metacarpophalangeal (thumb2), interphalangeal (thumb3), tip
    "points": ((0.712, 0.431, 0.018), (0.745, 0.425, 0.042), (0.772, 0.421, 0.059),
               (0.795, 0.418, 0.072)),
    "radii": (0.0120, 0.0105, 0.0092, 0.0080),
}


def mirror_x(points: np.ndarray) -> np.ndarray:
    """Mirror points (...,3) through the sagittal plane x = 0."""
    out = np.array(points, dtype=float)
    out[..., 0] *= -1.0
    return out


def rest_joints() -> dict[str, np.ndarray]:
    """Rest joint centres (3,) of the neutral body, keyed by smplx joint name (55 joints)."""
    joints = {name: np.array(p, dtype=float) for name, p in _CENTRE_JOINTS.items()}
    for name, p in _LEFT_JOINTS.items():
        joints[f"left_{name}"] = np.array(p, dtype=float)
        joints[f"right_{name}"] = mirror_x(np.array(p))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for finger, points in finger_chains().items():
            for k in range(3):
                joints[f"{side}_{finger}{k + 1}"] = points[k] * (sign, 1.0, 1.0)
    return joints


def finger_chains() -> dict[str, np.ndarray]:
    """Left-hand finger chains: name -> (4,3) joints 1, 2, 3 and the fingertip."""
    chains = {}
    for finger, (knuckle, direction, lengths, _) in _LEFT_FINGERS.items():
        d = np.asarray(direction, dtype=float)
        d /= np.linalg.norm(d)
        offsets = np.concatenate([[0.0], np.cumsum(lengths)])
        # a slight downward arc (flexion side is -y) so the rest finger is relaxed, not hyper-extended
        droop = np.array([0.0, 0.0015, 0.003, 0.0045])
        chains[finger] = np.asarray(knuckle) + offsets[:, None] * d - droop[:, None] * (0, 1, 0)
    chains["thumb"] = np.asarray(_LEFT_THUMB["points"], dtype=float)
    return chains


def body_landmarks() -> dict[str, np.ndarray]:
    """Extra rest points (3,) of the neutral body: ends of leaf bones and surface anchors."""
    chains = finger_chains()
    points = {
        "head_top": np.array([0.0, 0.745, 0.012]),
        "chin": np.array([0.0, 0.553, 0.092]),
        "nose_tip": np.array([0.0, 0.632, 0.127]),
        "head_centre": np.array([0.0, 0.645, 0.012]),
    }
    for side, sign in (("left", 1.0), ("right", -1.0)):
        s = np.array([sign, 1.0, 1.0])
        points[f"{side}_toe_tip"] = np.array([0.104, GROUND_Y + 0.012, 0.178]) * s
        points[f"{side}_heel_back"] = np.array([0.090, GROUND_Y + 0.03, -0.088]) * s
        points[f"{side}_ear"] = np.array([0.084, 0.645, -0.005]) * s
        for finger, chain in chains.items():
            points[f"{side}_{finger}_tip"] = chain[3] * s
    return points


@dataclass(frozen=True)
class Tube:
    """A closed tube around a polyline axis, with rounded (elliptic) end caps.

    axis (K,3) keyframe centres; half_widths (K,2) the cross-section half axes along u and
    v, where u is `up` made orthogonal to the axis and v = t x u; edge: the target edge
    length in metres; exponent: superellipse exponent of the cross-section (2 = ellipse);
    caps: cap lengths as multiples of the mean end half-width (1 = hemisphere).
    """

    part: str
    axis: np.ndarray
    half_widths: np.ndarray
    up: np.ndarray
    edge: float
    exponent: float = 2.0
    caps: tuple[float, float] = (1.0, 1.0)

    def mirrored(self, part: str) -> Tube:
        return Tube(part, mirror_x(self.axis), self.half_widths, mirror_x(self.up), self.edge,
                    self.exponent, self.caps)


def tube_mesh(tube: Tube) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate a tube: vertices (N,3), faces (M,3) of a closed, outward-facing surface."""
    axis = np.asarray(tube.axis, dtype=float)
    half = np.asarray(tube.half_widths, dtype=float)
    seg_len = np.linalg.norm(np.diff(axis, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg_len)])
    length = arc[-1]
    n_body = max(2, int(np.ceil(length / tube.edge)) + 1)
    s_body = np.linspace(0.0, length, n_body)
    centres = np.stack([np.interp(s_body, arc, axis[:, k]) for k in range(3)], axis=1)
    if len(arc) > 2:
        widths = np.stack([PchipInterpolator(arc, half[:, k])(s_body) for k in range(2)], axis=1)
    else:
        widths = np.stack([np.interp(s_body, arc, half[:, k]) for k in range(2)], axis=1)
    tangents = np.gradient(centres, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)

    def cap(end: int, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rings of one end cap from the apex towards the body: centres, widths, tangents."""
        t = tangents[end] * (1.0 if end == -1 else -1.0)  # outward along the axis
        cap_len = scale * widths[end].mean()
        n = max(2, int(np.ceil(0.5 * np.pi * cap_len / tube.edge)))
        phi = np.linspace(0.0, 0.5 * np.pi, n + 1)[:-1]  # phi = 0 is the apex
        c = centres[end] + np.outer(cap_len * np.cos(phi), t)
        w = np.outer(np.sin(phi), widths[end])
        return c, w, np.repeat(tangents[end][None], len(phi), axis=0)

    c0, w0, t0 = cap(0, tube.caps[0])
    c1, w1, t1 = cap(-1, tube.caps[1])
    ring_c = np.concatenate([c0, centres, c1[::-1]])
    ring_w = np.concatenate([w0, widths, w1[::-1]])
    ring_t = np.concatenate([t0, tangents, t1[::-1]])

    perimeter = np.pi * np.sqrt(2.0 * (widths[:, 0] ** 2 + widths[:, 1] ** 2)).max()
    m = max(6, int(round(perimeter / tube.edge)))
    theta = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    e = 2.0 / tube.exponent
    cos_t = np.sign(np.cos(theta)) * np.abs(np.cos(theta)) ** e
    sin_t = np.sign(np.sin(theta)) * np.abs(np.sin(theta)) ** e
    up = np.asarray(tube.up, dtype=float)
    u = up - (ring_t @ up)[:, None] * ring_t
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(ring_t, u)

    # ring 0 and the last ring are the apexes (zero width): one vertex each
    rings = len(ring_c)
    inner = (ring_c[1:-1, None, :] + ring_w[1:-1, 0, None, None] * cos_t[None, :, None] * u[1:-1, None]
             + ring_w[1:-1, 1, None, None] * sin_t[None, :, None] * v[1:-1, None])
    vertices = np.concatenate([ring_c[:1], inner.reshape(-1, 3), ring_c[-1:]])
    n_inner = rings - 2
    idx = 1 + np.arange(n_inner * m).reshape(n_inner, m)
    faces = []
    j = np.arange(m)
    jn = (j + 1) % m
    faces.append(np.stack([np.zeros(m, int), idx[0, jn], idx[0, j]], axis=1))
    for r in range(n_inner - 1):
        a, b = idx[r], idx[r + 1]
        faces.append(np.stack([a[j], a[jn], b[jn]], axis=1))
        faces.append(np.stack([a[j], b[jn], b[j]], axis=1))
    last = len(vertices) - 1
    faces.append(np.stack([np.full(m, last), idx[-1, j], idx[-1, jn]], axis=1))
    faces = np.concatenate(faces)
    if _signed_volume(vertices, faces) < 0:
        faces = faces[:, ::-1]
    return vertices, faces


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def body_tubes() -> list[Tube]:
    """The primitives of the neutral body, left and right sides both."""
    j = rest_joints()
    y_axis, z_axis, x_axis = np.eye(3)[1], np.eye(3)[2], np.eye(3)[0]
    tubes = [
        Tube("torso",
             axis=np.array([[0, -0.10, 0.0], [0, -0.05, -0.005], [0, 0.05, 0.005], [0, 0.15, 0.01],
                            [0, 0.25, 0.012], [0, 0.33, 0.015], [0, 0.40, 0.005], [0, 0.45, -0.012]]),
             half_widths=np.array([[0.150, 0.098], [0.166, 0.106], [0.158, 0.100], [0.140, 0.093],
                                   [0.147, 0.099], [0.160, 0.106], [0.168, 0.096], [0.148, 0.076]]),
             up=x_axis, edge=0.030, exponent=2.4, caps=(0.45, 0.55)),
        Tube("neck", axis=np.array([[0, 0.44, -0.018], [0, 0.53, -0.014], [0, 0.61, -0.004]]),
             half_widths=np.array([[0.060, 0.057], [0.054, 0.052], [0.052, 0.050]]),
             up=x_axis, edge=0.018, caps=(0.6, 0.6)),
        Tube("head", axis=np.array([[0, 0.640, 0.012], [0, 0.650, 0.012]]),
             half_widths=np.array([[0.077, 0.095], [0.077, 0.095]]),
             up=x_axis, edge=0.016, caps=(1.0 * 0.100 / 0.086, 1.0 * 0.095 / 0.086)),
        Tube("jaw", axis=np.array([[0, 0.585, 0.005], [0, 0.575, 0.060]]),
             half_widths=np.array([[0.058, 0.040], [0.040, 0.026]]),
             up=x_axis, edge=0.016, caps=(0.6, 0.8)),
        Tube("nose", axis=np.array([[0, 0.650, 0.085], [0, 0.634, 0.117]]),
             half_widths=np.array([[0.011, 0.014], [0.012, 0.010]]),
             up=x_axis, edge=0.0065, caps=(0.6, 0.9)),
    ]
    left = [
        Tube("left_ear", axis=np.array([[0.062, 0.645, -0.005], [0.081, 0.645, -0.006]]),
             half_widths=np.array([[0.028, 0.017], [0.026, 0.015]]),
             up=y_axis, edge=0.007, caps=(0.4, 0.35)),
        Tube("left_leg",
             axis=np.array([[0.084, -0.02, -0.005], j["left_hip"], [0.090, -0.28, 0.0],
                            [0.097, -0.45, 0.004], j["left_knee"], [0.096, -0.62, -0.008],
                            [0.092, -0.80, -0.025], j["left_ankle"] + (0, -0.02, 0)]),
             half_widths=np.array([[0.080, 0.082], [0.080, 0.080], [0.070, 0.070], [0.054, 0.054],
                                   [0.050, 0.051], [0.050, 0.055], [0.036, 0.036], [0.032, 0.031]]),
             up=z_axis, edge=0.023, caps=(0.6, 0.6)),
        Tube("left_foot",
             axis=np.array([[0.090, GROUND_Y + 0.040, -0.060], [0.091, GROUND_Y + 0.046, -0.020],
                            [0.094, GROUND_Y + 0.033, 0.040], [0.098, GROUND_Y + 0.023, 0.090],
                            [0.101, GROUND_Y + 0.017, 0.140]]),
             half_widths=np.array([[0.031, 0.040], [0.034, 0.046], [0.041, 0.033], [0.047, 0.023],
                                   [0.045, 0.017]]),
             up=x_axis, edge=0.014, exponent=2.6, caps=(0.8, 1.0)),
        Tube("left_arm",
             axis=np.array([[0.12, 0.445, -0.012], j["left_shoulder"] + (0, 0.008, 0),
                            [0.32, 0.441, -0.02], j["left_elbow"], [0.56, 0.440, -0.021],
                            j["left_wrist"], [0.712, 0.440, -0.015]]),
             half_widths=np.array([[0.052, 0.056], [0.053, 0.056], [0.045, 0.043], [0.037, 0.035],
                                   [0.039, 0.035], [0.029, 0.020], [0.029, 0.019]]),
             up=z_axis, edge=0.021, caps=(0.6, 0.5)),
        Tube("left_palm",
             axis=np.array([[0.695, 0.440, -0.015], [0.745, 0.440, -0.016], [0.787, 0.440, -0.017]]),
             half_widths=np.array([[0.030, 0.014], [0.040, 0.0135], [0.043, 0.012]]),
             up=z_axis, edge=0.0095, exponent=3.0, caps=(0.5, 0.55)),
    ]
    chains = finger_chains()
    for finger, (_, _, _, radii) in _LEFT_FINGERS.items():
        chain = chains[finger]
        d = (chain[1] - chain[0]) / np.linalg.norm(chain[1] - chain[0])
        start = chain[0] - 0.010 * d
        tip_r = radii[3]
        end = chain[3] - tip_r * d  # the cap reaches the tip
        axis = np.array([start, chain[0], chain[1], chain[2], end])
        r = np.array([radii[0], radii[0], radii[1], radii[2], radii[3]])
        left.append(Tube(f"left_{finger}", axis=axis, half_widths=np.stack([r, 0.9 * r], 1),
                         up=z_axis, edge=0.0062, caps=(0.8, 1.0 / 0.95)))
    thumb = chains["thumb"]
    tr = np.asarray(_LEFT_THUMB["radii"])
    d_tip = (thumb[3] - thumb[2]) / np.linalg.norm(thumb[3] - thumb[2])
    left.append(Tube("left_thumb",
                     axis=np.array([thumb[0] - (0.012, -0.002, 0.006), thumb[0], thumb[1], thumb[2],
                                    thumb[3] - tr[3] * d_tip]),
                     half_widths=np.stack([tr[[0, 0, 1, 2, 3]], 0.88 * tr[[0, 0, 1, 2, 3]]], 1),
                     up=np.array([0.0, 0.35, -1.0]), edge=0.0064, caps=(0.8, 1.0 / 0.94)))
    tubes += left + [t.mirrored(t.part.replace("left_", "right_")) for t in left]
    return tubes


@dataclass(frozen=True)
class BodySurface:
    """A closed triangle mesh with a part label per vertex.

    vertices (V,3) float64, faces (F,3) int64, parts (V,) int64 indices into `part_names`.
    """

    vertices: np.ndarray
    faces: np.ndarray
    parts: np.ndarray
    part_names: tuple[str, ...]


def union_surface(tubes: list[Tube]) -> BodySurface:
    """Union of the tubes as one closed manifold, vertices labelled by the tube they lie on."""
    solids, ids = [], []
    for tube in tubes:
        v, f = tube_mesh(tube)
        solid = manifold3d.Manifold(manifold3d.Mesh(
            vert_properties=np.ascontiguousarray(v, dtype=np.float32),
            tri_verts=np.ascontiguousarray(f, dtype=np.uint32))).as_original()
        if solid.status() != manifold3d.Error.NoError:
            raise ValueError(f"tube {tube.part!r} is not a manifold solid: {solid.status()}")
        solids.append(solid)
        ids.append(solid.original_id())
    body = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add)
    if body.genus() != 0:
        raise ValueError(f"body surface has genus {body.genus()}, expected 0 (tubes touch)")
    mesh = body.to_mesh()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    run_index = np.asarray(mesh.run_index, dtype=np.int64)
    run_ids = np.asarray(mesh.run_original_id, dtype=np.int64)
    tri_part = np.empty(len(faces), dtype=np.int64)
    id_to_part = {oid: k for k, oid in enumerate(ids)}
    for r, oid in enumerate(run_ids):
        tri_part[run_index[r] // 3: run_index[r + 1] // 3] = id_to_part[int(oid)]
    # a vertex on a seam between parts takes the lowest part index among its triangles
    parts = np.full(len(vertices), len(tubes), dtype=np.int64)
    np.minimum.at(parts, faces.ravel(), np.repeat(tri_part, 3))
    surface = BodySurface(vertices, faces, parts, tuple(t.part for t in tubes))
    return canonical_order(surface, key=("part", "y", "x", "z"))


def canonical_order(surface: BodySurface, key: tuple[str, ...]) -> BodySurface:
    """Renumber vertices by a sort key and faces into sorted order; positions are unchanged.

    The union's own numbering depends on its implementation; a canonical one makes the
    written models identical across runs and library versions with equal geometry.
    """
    columns = {"part": surface.parts.astype(float),
               "x": np.round(surface.vertices[:, 0], 6),
               "y": np.round(surface.vertices[:, 1], 6),
               "z": np.round(surface.vertices[:, 2], 6)}
    order = np.lexsort([columns[k] for k in key[::-1]])
    return permute_vertices(surface, order)


def permute_vertices(surface: BodySurface, order: np.ndarray) -> BodySurface:
    """New vertex k is old vertex order[k]; faces are rotated to start at their smallest
    index (orientation kept) and sorted."""
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    faces = inverse[surface.faces]
    roll = np.argmin(faces, axis=1)
    faces = np.stack([faces[np.arange(len(faces)), (roll + k) % 3] for k in range(3)], axis=1)
    faces = faces[np.lexsort(faces.T[::-1])]
    return BodySurface(surface.vertices[order], faces, surface.parts[order], surface.part_names)


def split_longest_edges(surface: BodySurface, n_vertices: int,
                        weight: np.ndarray | None = None) -> BodySurface:
    """Split edges at their midpoints, longest first, until the mesh has `n_vertices`.

    weight (V,) optional per-vertex factor on the edge length used for the order (an edge
    is ranked by length times the mean weight of its ends), so some regions get denser.
    Each split replaces the two triangles on an edge by four, so a closed manifold stays
    closed. The old vertices keep their indices; new ones follow.
    """
    vertices = [tuple(p) for p in surface.vertices]
    n_old = len(vertices)
    if n_vertices < n_old:
        raise ValueError(f"cannot split a mesh of {n_old} vertices down to {n_vertices}")
    w = list(np.ones(n_old) if weight is None else np.asarray(weight, dtype=float))
    parts = list(surface.parts)
    faces = [list(f) for f in surface.faces]
    edge_faces: dict[tuple[int, int], list[int]] = {}
    for fi, f in enumerate(faces):
        for k in range(3):
            a, b = f[k], f[(k + 1) % 3]
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(fi)
    if any(len(fs) != 2 for fs in edge_faces.values()):
        raise ValueError("split_longest_edges needs a closed manifold mesh (2 faces per edge)")

    def rank(a: int, b: int) -> float:
        pa, pb = vertices[a], vertices[b]
        length = ((pa[0] - pb[0]) ** 2 + (pa[1] - pb[1]) ** 2 + (pa[2] - pb[2]) ** 2) ** 0.5
        # ties broken by the edge's vertex ids so the order is deterministic
        return -length * 0.5 * (w[a] + w[b])

    heap = [(rank(a, b), a, b) for (a, b) in edge_faces]
    heapq.heapify(heap)
    while len(vertices) < n_vertices:
        _, a, b = heapq.heappop(heap)
        if (a, b) not in edge_faces:
            continue
        f1, f2 = edge_faces.pop((a, b))
        m = len(vertices)
        pa, pb = vertices[a], vertices[b]
        vertices.append(((pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2))
        w.append(0.5 * (w[a] + w[b]))
        parts.append(min(parts[a], parts[b]))
        new_faces = []
        for fi in (f1, f2):
            f = faces[fi]
            k = next(k for k in range(3) if {f[k], f[(k + 1) % 3]} == {a, b})
            p, q, r = f[k], f[(k + 1) % 3], f[(k + 2) % 3]  # directed edge p->q is (a,b)
            faces[fi] = [p, m, r]
            faces.append([m, q, r])
            g = len(faces) - 1
            new_faces.append((fi, g, p, q, r))
            key = (min(q, r), max(q, r))
            edge_faces[key] = [g if x == fi else x for x in edge_faces[key]]
            edge_faces.setdefault((min(m, r), max(m, r)), []).extend([fi, g])
        # halves of the split edge: (p,m) lies in faces[fi] of its face and the new face of the other
        (fa, ga, pa_, qa_, _), (fb, gb, pb_, qb_, _) = new_faces
        edge_faces[(min(pa_, m), max(pa_, m))] = [fa, gb]
        edge_faces[(min(qa_, m), max(qa_, m))] = [ga, fb]
        for x, y in ((pa_, m), (qa_, m), (new_faces[0][4], m), (new_faces[1][4], m)):
            heapq.heappush(heap, (rank(x, y), min(x, y), max(x, y)))
    return BodySurface(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64),
                       np.asarray(parts, dtype=np.int64), surface.part_names)


def collapse_short_edges(surface: BodySurface, min_length: np.ndarray) -> BodySurface:
    """Collapse edges shorter than the mean `min_length` (V,) of their ends, shortest first.

    Removes the slivers a boolean union leaves where surfaces cross. A collapse is done
    only when it keeps the mesh a closed manifold (the link condition: the ends share
    exactly the two opposite vertices) and flips no triangle. The merged vertex sits on
    the end that lies on a seam between parts when only one does, else at the midpoint.
    """
    vertices = surface.vertices.copy()
    parts = surface.parts.copy()
    limit = np.asarray(min_length, dtype=float).copy()
    faces = surface.faces.copy()
    alive = np.ones(len(faces), dtype=bool)
    vert_faces: list[set[int]] = [set() for _ in range(len(vertices))]
    for fi, f in enumerate(faces):
        for v in f:
            vert_faces[v].add(fi)
    face_parts = np.min(parts[faces], axis=1)
    seam = np.zeros(len(vertices), dtype=bool)
    spread_max = np.full(len(vertices), -1)
    spread_min = np.full(len(vertices), np.iinfo(np.int64).max)
    np.maximum.at(spread_max, faces.ravel(), np.repeat(face_parts, 3))
    np.minimum.at(spread_min, faces.ravel(), np.repeat(face_parts, 3))
    seam = spread_max != spread_min

    def neighbours(v: int) -> set[int]:
        return {u for fi in vert_faces[v] for u in faces[fi]} - {v}

    def normal(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> tuple[float, float, float]:
        ux, uy, uz = q[0] - p[0], q[1] - p[1], q[2] - p[2]
        vx, vy, vz = r[0] - p[0], r[1] - p[1], r[2] - p[2]
        return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx

    edges = {tuple(sorted((int(f[k]), int(f[(k + 1) % 3])))) for f in faces for k in range(3)}
    heap = []
    for a, b in edges:
        length = float(np.linalg.norm(vertices[a] - vertices[b]))
        if length < 0.5 * (limit[a] + limit[b]):
            heap.append((length, a, b))
    heapq.heapify(heap)
    while heap:
        length, a, b = heapq.heappop(heap)
        if not vert_faces[a] or not vert_faces[b] or b not in neighbours(a):
            continue
        if abs(float(np.linalg.norm(vertices[a] - vertices[b])) - length) > 1e-12:
            continue
        shared = vert_faces[a] & vert_faces[b]
        opposite = {u for fi in shared for u in faces[fi]} - {a, b}
        if len(shared) != 2 or neighbours(a) & neighbours(b) != opposite:
            continue
        if seam[a] and not seam[b]:
            target = vertices[a]
        elif seam[b] and not seam[a]:
            target = vertices[b]
        else:
            target = 0.5 * (vertices[a] + vertices[b])
        ok = True
        for v in (a, b):
            for fi in vert_faces[v] - shared:
                f = faces[fi]
                p = [vertices[u] for u in f]
                n_old = normal(*p)
                p = [target if u in (a, b) else vertices[u] for u in f]
                n_new = normal(*p)
                dot = n_old[0] * n_new[0] + n_old[1] * n_new[1] + n_old[2] * n_new[2]
                len_old = (n_old[0] ** 2 + n_old[1] ** 2 + n_old[2] ** 2) ** 0.5
                len_new = (n_new[0] ** 2 + n_new[1] ** 2 + n_new[2] ** 2) ** 0.5
                if dot <= 0.1 * len_old * len_new or len_new < 1e-14:
                    ok = False
                    break
            if not ok:
                break
        if not ok:
            continue
        for fi in shared:
            alive[fi] = False
            for u in faces[fi]:
                vert_faces[u].discard(fi)
        for fi in list(vert_faces[b]):
            faces[fi][faces[fi] == b] = a
            vert_faces[a].add(fi)
        vert_faces[b] = set()
        vertices[a] = target
        seam[a] = seam[a] or seam[b]
        parts[a] = min(parts[a], parts[b])
        limit[a] = min(limit[a], limit[b])
        for u in neighbours(a):
            d = float(np.linalg.norm(vertices[a] - vertices[u]))
            if d < 0.5 * (limit[a] + limit[u]):
                heapq.heappush(heap, (d, min(a, u), max(a, u)))
    used = np.array([bool(s) for s in vert_faces])
    new_index = np.cumsum(used) - 1
    return BodySurface(vertices[used], new_index[faces[alive]], parts[used], surface.part_names)


def flip_thin_triangles(surface: BodySurface, min_angle_deg: float = 12.0,
                        max_dihedral_deg: float = 15.0) -> BodySurface:
    """Flip the longest edge of triangles with an angle below `min_angle_deg` when the two
    triangles on it are nearly coplanar and the flip raises their smallest angle."""
    vertices = surface.vertices
    faces = surface.faces.copy()
    edge_faces: dict[tuple[int, int], list[int]] = {}
    for fi, f in enumerate(faces):
        for k in range(3):
            a, b = int(f[k]), int(f[(k + 1) % 3])
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(fi)

    def min_angle(tri: np.ndarray) -> float:
        p = vertices[tri]
        worst = np.pi
        for k in range(3):
            u, v = p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]
            cos = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))
            worst = min(worst, float(np.arccos(np.clip(cos, -1.0, 1.0))))
        return worst

    def unit_normal(tri: np.ndarray) -> np.ndarray:
        p = vertices[tri]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        return n / np.linalg.norm(n)

    limit = np.radians(min_angle_deg)
    cos_dihedral = np.cos(np.radians(max_dihedral_deg))
    p = vertices[faces]
    cos = np.stack([np.einsum("ij,ij->i", *(_unit(p[:, (k + 1) % 3] - p[:, k]), _unit(p[:, (k + 2) % 3] - p[:, k])))
                    for k in range(3)], axis=1)
    thin = np.flatnonzero(np.arccos(np.clip(cos, -1.0, 1.0)).min(axis=1) < limit)
    for fi in thin:
        f = faces[fi]
        if min_angle(f) >= limit:
            continue
        lengths = [np.linalg.norm(vertices[f[(k + 1) % 3]] - vertices[f[k]]) for k in range(3)]
        k = int(np.argmax(lengths))
        p, q, r = int(f[k]), int(f[(k + 1) % 3]), int(f[(k + 2) % 3])  # p->q is the longest edge
        g = next(x for x in edge_faces[(min(p, q), max(p, q))] if x != fi)
        s = next(int(v) for v in faces[g] if v not in (p, q))
        if (min(r, s), max(r, s)) in edge_faces:
            continue
        new1, new2 = np.array([r, s, q]), np.array([s, r, p])
        if np.dot(unit_normal(faces[fi]), unit_normal(faces[g])) < cos_dihedral:
            continue
        n_old = unit_normal(faces[fi]) + unit_normal(faces[g])
        if min(np.dot(unit_normal(new1), n_old), np.dot(unit_normal(new2), n_old)) <= 0:
            continue
        if min(min_angle(new1), min_angle(new2)) <= min(min_angle(faces[fi]), min_angle(faces[g])):
            continue
        del edge_faces[(min(p, q), max(p, q))]
        edge_faces[(min(r, s), max(r, s))] = [fi, g]
        # q-r moves from fi to fi (kept), p-s from g to g; r-p moves from fi to g, s-q from g to fi
        edge_faces[(min(r, p), max(r, p))] = [g if x == fi else x for x in edge_faces[(min(r, p), max(r, p))]]
        edge_faces[(min(s, q), max(s, q))] = [fi if x == g else x for x in edge_faces[(min(s, q), max(s, q))]]
        faces[fi], faces[g] = new1, new2
    return BodySurface(vertices, faces, surface.parts, surface.part_names)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def smplh_surface() -> BodySurface:
    """The SMPL-H-count (6,890 vertices) rest surface of the neutral body."""
    tubes = body_tubes()
    surface = union_surface(tubes)
    edge = np.array([t.edge for t in tubes])[surface.parts]
    surface = collapse_short_edges(surface, 0.35 * edge)
    surface = flip_thin_triangles(surface)
    surface = canonical_order(surface, key=("part", "y", "x", "z"))
    return split_longest_edges(surface, SMPLH_VERTEX_COUNT)


def smplx_surface(smplh: BodySurface) -> tuple[BodySurface, np.ndarray]:
    """Refine the SMPL-H surface to the SMPL-X count (10,475 vertices) on the same surface.

    The head gets a denser share of the new vertices, as in SMPL-X. Returns the surface in
    its own vertex order and, for each SMPL-H vertex, the index of the SMPL-X vertex at
    the same rest position (6890,).
    """
    head_parts = [k for k, n in enumerate(smplh.part_names) if n in ("head", "jaw", "nose")]
    weight = np.where(np.isin(smplh.parts, head_parts), 2.2, 1.0)
    refined = split_longest_edges(smplh, SMPLX_VERTEX_COUNT, weight=weight)
    columns = np.round(refined.vertices, 6)
    # SMPL-X numbers its vertices its own way: here by part name, then height
    part_rank = np.argsort(np.argsort(np.array(refined.part_names)))[refined.parts]
    order = np.lexsort([columns[:, 0], columns[:, 2], -columns[:, 1], part_rank])
    refined = permute_vertices(refined, order)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    return refined, inverse[: len(smplh.vertices)]


def move_vertices_to_ids(surface: BodySurface, placements: dict[int, int]) -> tuple[BodySurface, np.ndarray]:
    """Renumber so that vertex `v` gets index `i` for each `i: v` in placements (others swap
    out of the way). Returns the surface and `order` (new index k is old vertex order[k])."""
    order = np.arange(len(surface.vertices))
    position = np.arange(len(surface.vertices))  # position[old] = new index
    for new_id, old in sorted(placements.items()):
        current = position[old]
        displaced = order[new_id]
        order[new_id], order[current] = old, displaced
        position[old], position[displaced] = new_id, current
    return permute_vertices(surface, order), order
