"""The rig of the SYNTHETIC body models: kinematic trees, joint regressors, skinning
weights, shape directions, hand PCA and face landmarks.

Every field here is a function of the rest positions and part labels of the surface of
`body_mesh`, so the SMPL-H and SMPL-X samplings of that surface get the same joints and
the same shape displacements wherever their vertices coincide. Skinning weights are
averaged over each mesh's own vertices, so the two families differ slightly once posed.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

from pipeline.synth.body_mesh import FINGERS, BodySurface, body_landmarks, body_tubes, finger_chains

_BODY_JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
]
_HAND_JOINTS = [f"{side}_{finger}{k}" for side in ("left", "right") for finger in FINGERS
                for k in (1, 2, 3)]
SMPLH_JOINTS = tuple(_BODY_JOINTS + _HAND_JOINTS)
SMPLX_JOINTS = tuple(_BODY_JOINTS + ["jaw", "left_eye_smplhf", "right_eye_smplhf"] + _HAND_JOINTS)
# kintree_table[0] of the real models (the root's parent is -1)
SMPLH_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
                 20, 22, 23, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35,
                 21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50)
SMPLX_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
                 15, 15, 15,
                 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38,
                 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53)
N_SHAPE_FIELDS = 16


def joint_tree(family: str) -> tuple[tuple[str, ...], tuple[int, ...]]:
    """Joint names and parents (-1 for the root) of 'smplh' (52 joints) or 'smplx' (55)."""
    if family == "smplh":
        return SMPLH_JOINTS, SMPLH_PARENTS
    if family == "smplx":
        return SMPLX_JOINTS, SMPLX_PARENTS
    raise ValueError(f"family must be 'smplh' or 'smplx', got {family!r}")


def _sides(name: str) -> list[tuple[str, str]]:
    return [(name.replace("{s}", s), s) for s in ("left", "right")] if "{s}" in name else [(name, "")]


def _sided_entry(table: dict[str, list[str]], name: str, what: str) -> list[str]:
    """``table``'s list for ``name``, a ``{s}`` key's side filled in; else ValueError naming ``what``."""
    for key, values in table.items():
        for candidate, side in _sides(key):
            if candidate == name:
                return [v.replace("{s}", side) for v in values]
    raise ValueError(f"no {what} {name!r}")


# Which joints may move the vertices of each part ("{s}" is the part's own side).
_PART_JOINTS = {
    "torso": ["pelvis", "spine1", "spine2", "spine3", "neck", "left_collar", "right_collar",
              "left_shoulder", "right_shoulder", "left_hip", "right_hip"],
    "neck": ["spine3", "neck", "head", "left_collar", "right_collar"],
    "head": ["head", "neck", "jaw"],
    "jaw": ["head", "neck", "jaw"],
    "nose": ["head"],
    "{s}_ear": ["head"],
    "{s}_leg": ["pelvis", "{s}_hip", "{s}_knee", "{s}_ankle"],
    "{s}_foot": ["{s}_ankle", "{s}_foot"],
    "{s}_arm": ["spine3", "{s}_collar", "{s}_shoulder", "{s}_elbow", "{s}_wrist"],
    "{s}_palm": ["{s}_wrist", "{s}_index1", "{s}_middle1", "{s}_ring1", "{s}_pinky1",
                 "{s}_thumb1", "{s}_thumb2"],
    **{f"{{s}}_{f}": ["{s}_wrist", f"{{s}}_{f}1", f"{{s}}_{f}2", f"{{s}}_{f}3"] for f in FINGERS},
}


def allowed_joints(part: str) -> list[str]:
    """Joint names that may influence vertices of `part` (a tube part name)."""
    return _sided_entry(_PART_JOINTS, part, "joint list for body part")


# Without a jaw joint (SMPL-H) the jaw's bone is the head's.
_FALLBACK = {"jaw": "head"}
FACE_JOINTS = ("jaw", "left_eye_smplhf", "right_eye_smplhf")


def bone_segments(joints: dict[str, np.ndarray], names: tuple[str, ...]) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """The bones that carry each joint's influence: (joint index, start (3,), end (3,))."""
    lm = body_landmarks()
    index = {n: k for k, n in enumerate(names)}
    seg = []

    def add(joint: str, a: np.ndarray, b: np.ndarray) -> None:
        joint = joint if joint in index else _FALLBACK.get(joint, joint)
        if joint in index:
            seg.append((index[joint], np.asarray(a, float), np.asarray(b, float)))

    add("pelvis", joints["pelvis"] + (0, -0.12, -0.01), joints["pelvis"])
    for s in ("left", "right"):
        add("pelvis", joints["pelvis"], joints[f"{s}_hip"])
        add("spine3", joints["spine3"], joints[f"{s}_collar"])
        add(f"{s}_hip", joints[f"{s}_hip"], joints[f"{s}_knee"])
        add(f"{s}_knee", joints[f"{s}_knee"], joints[f"{s}_ankle"])
        add(f"{s}_ankle", joints[f"{s}_ankle"], joints[f"{s}_foot"])
        add(f"{s}_ankle", joints[f"{s}_ankle"], lm[f"{s}_heel_back"])
        add(f"{s}_foot", joints[f"{s}_foot"], lm[f"{s}_toe_tip"])
        add(f"{s}_collar", joints[f"{s}_collar"], joints[f"{s}_shoulder"])
        add(f"{s}_shoulder", joints[f"{s}_shoulder"], joints[f"{s}_elbow"])
        add(f"{s}_elbow", joints[f"{s}_elbow"], joints[f"{s}_wrist"])
        for f in FINGERS:
            add(f"{s}_wrist", joints[f"{s}_wrist"], joints[f"{s}_{f}1"])
            add(f"{s}_{f}1", joints[f"{s}_{f}1"], joints[f"{s}_{f}2"])
            add(f"{s}_{f}2", joints[f"{s}_{f}2"], joints[f"{s}_{f}3"])
            add(f"{s}_{f}3", joints[f"{s}_{f}3"], lm[f"{s}_{f}_tip"])
    add("pelvis", joints["pelvis"], joints["spine1"])
    add("spine1", joints["spine1"], joints["spine2"])
    add("spine2", joints["spine2"], joints["spine3"])
    add("spine3", joints["spine3"], joints["neck"])
    add("neck", joints["neck"], joints["head"])
    add("head", joints["head"], lm["head_top"])
    add("jaw", joints["jaw"], lm["chin"])
    return seg


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (N,) from points (N,3) to segment a-b and the closest points (N,3)."""
    ab = b - a
    t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.linalg.norm(points - closest, axis=1), closest


def raw_influence(surface: BodySurface, joints: dict[str, np.ndarray], names: tuple[str, ...],
                  power: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """Unsmoothed joint influence (V,J) from the distance to each allowed bone, and each
    vertex's offset from the closest point of each joint's bone (V,J,3).

    weight_j = (d_min / d_j)^power over the joints allowed for the vertex's part, normalised;
    a pure function of rest position and part label.
    """
    v = surface.vertices
    n_j = len(names)
    dist = np.full((len(v), n_j), np.inf)
    offset = np.zeros((len(v), n_j, 3))
    for j, a, b in bone_segments(joints, names):
        d, closest = _segment_distance(v, a, b)
        better = d < dist[:, j]
        dist[better, j] = d[better]
        offset[better, j] = (v - closest)[better]
    allowed = np.zeros((len(surface.part_names), n_j), dtype=bool)
    index = {n: k for k, n in enumerate(names)}
    for p, part in enumerate(surface.part_names):
        for name in allowed_joints(part):
            if name in index:
                allowed[p, index[name]] = True
    dist = np.where(allowed[surface.parts], dist, np.inf)
    d_min = np.maximum(dist.min(axis=1, keepdims=True), 1e-4)
    weights = (d_min / np.maximum(dist, 1e-4)) ** power
    weights /= weights.sum(axis=1, keepdims=True)
    return weights, offset


def vertex_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A third of the area of the triangles around each vertex (V,)."""
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return np.bincount(faces.ravel(), np.repeat(area / 3.0, 3), minlength=len(vertices))


def part_adjacency(surface: BodySurface) -> np.ndarray:
    """(P,P) bool: parts that share a mesh edge (and each part with itself)."""
    n = len(surface.part_names)
    adjacent = np.eye(n, dtype=bool)
    for k in range(3):
        a, b = surface.parts[surface.faces[:, k]], surface.parts[surface.faces[:, (k + 1) % 3]]
        adjacent[a, b] = adjacent[b, a] = True
    return adjacent


def skinning_weights(surface: BodySurface, joints: dict[str, np.ndarray], names: tuple[str, ...],
                     max_influences: int = 4) -> np.ndarray:
    """Smooth, sparse, normalised LBS weights (V,J).

    The raw bone influence of the body joints, averaged over the surface with a Gaussian of each part's own
    width (0.8 of its tube's edge length), area-weighted and only over parts that touch,
    so that fingers or the two thighs never mix; then cut to the `max_influences` largest
    (>= 0.01). Being an average over the surface rather than over mesh neighbours, it
    gives nearly the same weights on any fine sampling of the surface. The eyes move
    nothing (there are no eyeballs); the jaw moves the chin and lower face.
    """
    body_names = tuple(n for n in names if n not in FACE_JOINTS)
    raw, _ = raw_influence(surface, joints, body_names)
    edge = {t.part: t.edge for t in body_tubes()}
    sigma = (0.8 * np.array([edge[p] for p in surface.part_names]))[surface.parts]
    v = surface.vertices
    neighbours = cKDTree(v).query_ball_point(v, 3.0 * sigma)
    rows = np.repeat(np.arange(len(v)), [len(n) for n in neighbours])
    cols = np.concatenate([np.asarray(n, dtype=np.int64) for n in neighbours])
    touching = part_adjacency(surface)[surface.parts[rows], surface.parts[cols]]
    rows, cols = rows[touching], cols[touching]
    d2 = np.sum((v[rows] - v[cols]) ** 2, axis=1)
    kernel = np.exp(-0.5 * d2 / sigma[rows] ** 2) * vertex_areas(v, surface.faces)[cols]
    smooth = csr_matrix((kernel, (rows, cols)), shape=(len(v), len(v)))
    weights = smooth @ raw
    weights /= weights.sum(axis=1, keepdims=True)
    rank = np.argsort(np.argsort(-weights, axis=1, kind="stable"), axis=1)
    weights = np.where((rank < max_influences) & (weights >= 0.01), weights, 0.0)
    weights /= weights.sum(axis=1, keepdims=True)
    out = np.zeros((len(v), len(names)))
    out[:, [names.index(n) for n in body_names]] = weights
    if "jaw" in names:
        # the jaw takes over the head's share on the chin and lower face; with the jaw at
        # rest it moves exactly like the head, so SMPL-X then poses like SMPL-H
        x, y, z = v.T
        face = np.isin(surface.parts, [surface.part_names.index(p) for p in ("head", "jaw")])
        share = face * _smoothstep(z, 0.025, 0.06) * (1.0 - _smoothstep(y, 0.585, 0.615))
        head, jaw = names.index("head"), names.index("jaw")
        out[:, jaw] = share * out[:, head]
        out[:, head] -= out[:, jaw]
    return out


# Parts whose vertices may carry each joint's regressor ("{s}" is the joint's side).
_REGRESSOR_PARTS = {
    "pelvis": ["torso", "left_leg", "right_leg"],
    "spine1": ["torso"], "spine2": ["torso"], "spine3": ["torso"],
    "neck": ["neck", "torso"], "head": ["head", "neck", "jaw"], "jaw": ["head", "jaw"],
    "{s}_eye_smplhf": ["head", "nose"],
    "{s}_hip": ["torso", "{s}_leg"], "{s}_knee": ["{s}_leg"], "{s}_ankle": ["{s}_leg", "{s}_foot"],
    "{s}_foot": ["{s}_foot"], "{s}_collar": ["torso", "neck"], "{s}_shoulder": ["torso", "{s}_arm"],
    "{s}_elbow": ["{s}_arm"], "{s}_wrist": ["{s}_arm", "{s}_palm"],
    "{s}_thumb1": ["{s}_palm", "{s}_thumb"],
    **{f"{{s}}_{f}1": ["{s}_palm", f"{{s}}_{f}"] for f in FINGERS if f != "thumb"},
    **{f"{{s}}_{f}{k}": [f"{{s}}_{f}"] for f in FINGERS for k in (2, 3)},
}


def _regressor_parts(joint: str) -> list[str]:
    return _sided_entry(_REGRESSOR_PARTS, joint, "regressor parts for joint")


def joint_regressor(surface: BodySurface, joints: dict[str, np.ndarray], names: tuple[str, ...],
                    tol: float = 1e-6) -> np.ndarray:
    """A sparse, non-negative regressor (J,V) whose rows sum to 1 and map the rest vertices
    to the rest joint centres (within `tol` metres).

    Each row is a convex combination of the nearest vertices of the joint's body parts,
    as close to uniform over them as the constraint allows; the neighbourhood grows until
    the centre is reproduced.
    """
    v = surface.vertices
    regressor = np.zeros((len(names), len(v)))
    part_index = {n: k for k, n in enumerate(surface.part_names)}
    for j, name in enumerate(names):
        candidates = np.flatnonzero(np.isin(surface.parts, [part_index[p] for p in _regressor_parts(name)]))
        centre = joints[name]
        order = candidates[np.argsort(np.linalg.norm(v[candidates] - centre, axis=1), kind="stable")]
        for k in (12, 24, 48, 96, 192, 384, len(order)):
            near = order[:k]
            # rows: exact centre and sum-to-one (heavily weighted), then a pull towards uniform
            big = 1e4
            a = np.vstack([big * v[near].T, big * np.ones((1, len(near))), np.eye(len(near))])
            b = np.concatenate([big * centre, [big], np.full(len(near), 1.0 / len(near))])
            w, _ = nnls(a, b, maxiter=50 * len(near))
            w /= w.sum()
            if np.linalg.norm(w @ v[near] - centre) < tol:
                break
        else:
            raise ValueError(f"joint {name!r}: no convex combination of its part vertices "
                             f"reaches the centre {centre} (residual {np.linalg.norm(w @ v[near] - centre):.2e} m)")
        w[w < 1e-4] = 0.0
        w /= w.sum()
        regressor[j, near] = w
    return regressor


def _smoothstep(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _softplus(x: np.ndarray, width: float) -> np.ndarray:
    return width * np.logaddexp(0.0, x / width)


def _gauss(x: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * x * x)


def shape_fields(surface: BodySurface, joints: dict[str, np.ndarray]) -> np.ndarray:
    """The 16 synthetic shape directions at the rest vertices (V,3,16), metres per unit beta.

    0 height (scaling about the pelvis, +6.5 cm standing height per unit), 1 girth (radial
    growth about the bones), 2 shoulder width, 3 hip width, 4 leg length, 5 arm length,
    6 torso length, 7 chest depth, 8 belly, 9 head size, 10 neck length, 11 hand size,
    12 foot length, 13 buttocks, 14 thigh girth, 15 upper-arm girth. Each is a smooth
    function of rest position and part label, so coinciding vertices of two samplings of
    the surface get equal displacements.
    """
    names = SMPLH_JOINTS
    index = {n: k for k, n in enumerate(names)}
    influence, offset = raw_influence(surface, joints, names)
    p = surface.vertices
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    side = np.where(x >= 0, 1.0, -1.0)
    ax = np.abs(x)
    fields = np.zeros((len(p), 3, N_SHAPE_FIELDS))

    def weight_of(*joint_names: str) -> np.ndarray:
        return influence[:, [index[n] for n in joint_names]].sum(axis=1)

    def radial(gains: dict[str, float]) -> np.ndarray:
        out = np.zeros_like(p)
        for n, g in gains.items():
            out += g * influence[:, index[n], None] * offset[:, index[n]]
        return out

    both = ("left", "right")
    fields[:, :, 0] = 0.038 * p * (1.0, 1.0, 0.5)
    girth = {"pelvis": 0.10, "spine1": 0.11, "spine2": 0.10, "spine3": 0.08, "neck": 0.05,
             "head": 0.015}
    for s in both:
        girth.update({f"{s}_hip": 0.08, f"{s}_knee": 0.05, f"{s}_ankle": 0.02, f"{s}_foot": 0.01,
                      f"{s}_collar": 0.07, f"{s}_shoulder": 0.07, f"{s}_elbow": 0.05,
                      f"{s}_wrist": 0.02})
    fields[:, :, 1] = radial(girth)
    fields[:, 0, 2] = 0.012 * side * _smoothstep(ax, 0.04, 0.19) * _smoothstep(y, 0.28, 0.38)
    fields[:, 0, 3] = 0.010 * side * _smoothstep(ax, 0.0, 0.12) * (1.0 - _smoothstep(y, 0.0, 0.15))
    fields[:, 1, 4] = -0.025 * _softplus(-(y + 0.085), 0.02) / 0.88
    fields[:, 0, 5] = 0.020 * side * _softplus(ax - 0.185, 0.02) / 0.70
    fields[:, 1, 6] = 0.020 * _softplus(y, 0.02) / 0.745
    front = _smoothstep(z, 0.0, 0.06)
    fields[:, 2, 7] = 0.012 * _gauss((y - 0.33) / 0.07) * front * (1.0 - _smoothstep(ax, 0.12, 0.2))
    fields[:, 2, 8] = 0.018 * _gauss((y - 0.12) / 0.08) * _gauss(x / 0.12) * front
    head_centre = body_landmarks()["head_centre"]
    fields[:, :, 9] = 0.06 * weight_of("head")[:, None] * (p - head_centre)
    fields[:, 1, 10] = 0.012 * _smoothstep(y, 0.50, 0.58)
    for s, sign in (("left", 1.0), ("right", -1.0)):
        wrist, ankle = joints[f"{s}_wrist"], joints[f"{s}_ankle"]
        hand = weight_of(f"{s}_wrist", *[f"{s}_{f}{k}" for f in FINGERS for k in (1, 2, 3)])
        hand = hand * _smoothstep(sign * (x - wrist[0]), -0.04, 0.0)
        fields[:, :, 11] += 0.06 * hand[:, None] * (p - wrist)
        below = (1.0 - _smoothstep(y, ankle[1] - 0.03, ankle[1] + 0.02)) * (side == sign)
        fields[:, 2, 12] += 0.012 * below * _softplus(z - ankle[2], 0.02) / 0.2
    fields[:, 2, 13] = -0.012 * _gauss((y + 0.06) / 0.07) * (1.0 - _smoothstep(z, -0.06, 0.0)) * _gauss(
        (ax - 0.07) / 0.07)
    fields[:, :, 14] = radial({f"{s}_hip": 0.06 for s in both})
    fields[:, :, 15] = radial({f"{s}_shoulder": 0.06 for s in both})
    return fields


def bust_field(vertices: np.ndarray) -> np.ndarray:
    """A forward displacement (V,3) of the chest, used by the female template only."""
    x, y, z = vertices.T
    out = np.zeros_like(vertices)
    for cx in (0.085, -0.085):
        out[:, 2] += 0.022 * _gauss(np.hypot(x - cx, y - 0.33) / 0.05) * _smoothstep(z, 0.03, 0.08)
    return out


GENDER_BETAS = {
    # coefficients of the shape fields (and the bust) that turn the neutral template into
    # the male and female ones: taller and broader-shouldered vs shorter and wider-hipped
    "neutral": {},
    "male": {0: 0.9, 1: 0.3, 2: 0.8, 3: -0.5, 11: 0.5, 12: 0.5, 13: -0.3, 15: 0.3},
    "female": {0: -0.9, 2: -0.9, 3: 1.0, 11: -0.8, 12: -0.8, 13: 0.8, 15: -0.3, "bust": 1.0},
}


def gender_offset(vertices: np.ndarray, fields: np.ndarray, gender: str) -> np.ndarray:
    """Displacement (V,3) from the neutral template to the `gender` one."""
    if gender not in GENDER_BETAS:
        raise ValueError(f"gender must be one of {sorted(GENDER_BETAS)}, got {gender!r}")
    out = np.zeros_like(vertices)
    for k, c in GENDER_BETAS[gender].items():
        out += c * (bust_field(vertices) if k == "bust" else fields[:, :, k])
    return out


def expression_fields(vertices: np.ndarray, n_total: int, seed: int) -> np.ndarray:
    """Expression directions (V,3,n_total): ten small face deformations (mouth open, smile,
    brows, pucker, cheeks, then seeded mixtures of them), zero after the tenth."""
    x, y, z = vertices.T
    face = _smoothstep(z, 0.04, 0.08) * (1.0 - _smoothstep(y, 0.70, 0.72)) * _smoothstep(y, 0.53, 0.55)
    base = np.zeros((len(vertices), 3, 5))
    base[:, 1, 0] = -0.006 * (1.0 - _smoothstep(y, 0.585, 0.60)) * face
    for cx in (0.025, -0.025):
        bump = _gauss(np.hypot(x - cx, y - 0.597) / 0.012) * face
        base[:, 0, 1] += 0.002 * np.sign(cx) * bump
        base[:, 1, 1] += 0.003 * bump
        brow = _gauss(np.hypot(x - 1.2 * cx, y - 0.675) / 0.012) * face
        base[:, 1, 2] += 0.003 * brow
        cheek = _gauss(np.hypot(x - 1.8 * cx, y - 0.61) / 0.015) * face
        base[:, 0, 4] += 0.003 * np.sign(cx) * cheek
        base[:, 2, 4] += 0.002 * cheek
    base[:, 2, 3] = 0.004 * _gauss(np.hypot(x, y - 0.597) / 0.012) * face
    mix = np.random.default_rng(seed).normal(size=(5, 5)) / np.sqrt(5)
    out = np.zeros((len(vertices), 3, n_total))
    out[:, :, :5] = base
    out[:, :, 5:10] = base @ mix
    return out


def hand_axes(side: str) -> dict[str, np.ndarray]:
    """Per hand joint (15, smplx order) flexion, abduction and twist unit axes (15,3) in the
    rest frame; flexion by a positive angle curls the finger towards the palm."""
    chains = finger_chains()
    palm_normal = np.array([0.0, -1.0, 0.0])
    flex, abduct, twist = [], [], []
    for finger in FINGERS:
        chain = chains[finger]
        for k in range(3):
            d = chain[k + 1] - chain[k]
            d /= np.linalg.norm(d)
            n = palm_normal if finger != "thumb" else np.array([0.0, -1.0, -0.7])
            n = n - (n @ d) * d
            n /= np.linalg.norm(n)
            f = np.cross(d, n)
            flex.append(f)
            abduct.append(np.cross(f, d))
            twist.append(d)
    axes = {"flex": np.array(flex), "abduct": np.array(abduct), "twist": np.array(twist)}
    if side == "left":
        return axes
    if side != "right":
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")
    # the right hand is the mirror image: axial vectors map as (x, y, z) -> (x, -y, -z)
    return {k: a * (1.0, -1.0, -1.0) for k, a in axes.items()}


def hand_pca(side: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Hand pose basis (45,45) with orthonormal rows and the relaxed mean pose (45,).

    The right hand's basis and mean are the mirror images of the left's. Row order:
    whole-hand curl, thumb curl, spread, index-to-pinky curl gradient, knuckle
    vs tip curl, thumb opposition, then the remaining per-joint flexions and knuckle
    spreads (so the first 20 rows span every flexion/abduction hand pose), then a seeded
    basis of the twists and the anatomically unused abductions.
    """
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")
    axes = hand_axes("left")
    n = len(FINGERS) * 3

    def place(weights: np.ndarray, kind: str) -> np.ndarray:
        return (np.asarray(weights, dtype=float)[:, None] * axes[kind]).ravel()

    finger_of = np.repeat(np.arange(len(FINGERS)), 3)
    level = np.tile(np.arange(3), len(FINGERS))
    thumb = finger_of == FINGERS.index("thumb")
    rank = {"index": 0.0, "middle": 1.0, "ring": 2.0, "pinky": 3.0, "thumb": 0.0}
    gradient = np.array([rank[FINGERS[f]] - 1.5 for f in finger_of]) * ~thumb
    spread_sign = {"index": 1.0, "middle": 0.2, "ring": -0.6, "pinky": -1.0, "thumb": 1.0}
    spread = np.array([spread_sign[FINGERS[f]] for f in finger_of]) * (level == 0)
    candidates = [
        place(np.where(thumb, 0.5, 1.0), "flex"),
        place(thumb.astype(float), "flex"),
        place(spread, "abduct"),
        place(gradient, "flex"),
        place(np.where(level == 0, 1.0, -0.5) * ~thumb, "flex"),
        place((thumb & (level == 0)).astype(float), "abduct"),
    ]
    candidates += [place(np.eye(n)[j], "flex") for j in range(n)]
    candidates += [place(np.eye(n)[j], "abduct") for j in range(n) if level[j] == 0]
    rest = np.array([place(np.eye(n)[j], "abduct") for j in range(n) if level[j] != 0]
                    + [place(np.eye(n)[j], "twist") for j in range(n)])
    mixing, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(len(rest), len(rest))))
    rest = mixing @ rest
    basis: list[np.ndarray] = []
    for c in [*candidates, *rest]:  # Gram-Schmidt in the order of importance
        for b in basis:
            c = c - (c @ b) * b
        if np.linalg.norm(c) > 1e-8:
            c = c / np.linalg.norm(c)
            basis.append(c if c.sum() >= 0 else -c)
    components = np.array(basis)
    if components.shape != (45, 45):
        raise ValueError(f"hand PCA basis has shape {components.shape}, expected (45, 45)")
    curl = {"index": (0.25, 0.30, 0.18), "middle": (0.30, 0.38, 0.20), "ring": (0.34, 0.42, 0.22),
            "pinky": (0.40, 0.48, 0.25), "thumb": (0.10, 0.22, 0.15)}
    mean = place(np.array([curl[FINGERS[f]][k] for f, k in zip(finger_of, level, strict=True)]), "flex")
    mean += 0.20 * place((thumb & (level == 0)).astype(float), "abduct")
    if side == "right":  # the mirror image: axial vectors map as (x, y, z) -> (x, -y, -z)
        mirror = np.tile([1.0, -1.0, -1.0], n)
        return components * mirror, mean * mirror
    return components, mean


def _closest_faces(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest triangle (P,) to each point (P,3) and the barycentric coordinates (P,3) of the
    closest surface point in it."""
    import igl

    _, face_idx, closest = igl.point_mesh_squared_distance(points, vertices, faces)
    tri = vertices[faces[face_idx]]
    bary = igl.barycentric_coordinates(np.ascontiguousarray(closest), np.ascontiguousarray(tri[:, 0]),
                                       np.ascontiguousarray(tri[:, 1]), np.ascontiguousarray(tri[:, 2]))
    bary = np.clip(np.asarray(bary), 0.0, 1.0)
    return face_idx.astype(np.int64), bary / bary.sum(axis=1, keepdims=True)


def face_landmarks(vertices: np.ndarray, faces: np.ndarray) -> dict[str, np.ndarray]:
    """SMPL-X landmark embedding: 51 static face landmarks (brows, nose, eyes, mouth) and
    the 17-point jaw contour for each of the 79 head-yaw bins, as (face index, barycentric
    coordinates) pairs."""
    c = body_landmarks()["head_centre"]
    pts = []
    for s in (-1.0, 1.0):  # brows, 5 each, right then left
        pts += [(s * xx, 0.676 + 0.004 * np.sin(np.pi * (xx - 0.012) / 0.04), 0.2) for xx in
                np.linspace(0.052, 0.012, 5)[:: int(s)]]
    pts += [(0.0, yy, 0.2) for yy in np.linspace(0.660, 0.635, 4)]  # nose bridge
    pts += [(xx, 0.623, 0.2) for xx in np.linspace(-0.016, 0.016, 5)]  # nostrils
    for s in (-1.0, 1.0):  # eyes, 6 each
        t = np.linspace(0.0, 2 * np.pi, 6, endpoint=False)
        pts += [(s * 0.032 + 0.012 * np.cos(a), 0.655 + 0.005 * np.sin(a), 0.2) for a in t]
    t = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)  # outer lips
    pts += [(0.025 * np.cos(a), 0.597 + 0.009 * np.sin(a), 0.2) for a in t]
    t = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)  # inner lips
    pts += [(0.015 * np.cos(a), 0.597 + 0.003 * np.sin(a), 0.2) for a in t]
    static = np.array(pts, dtype=float)
    # jaw contour: ear to ear around the lower head; bin b shows the head turned by b degrees
    psi = np.radians(np.linspace(-75.0, 75.0, 17))
    contour_y = 0.605 - 0.05 * np.cos(psi) ** 2
    bins = np.concatenate([np.arange(0, 40), -np.arange(1, 40)])  # smplx's bin order
    a = psi[None, :] + 0.5 * np.radians(bins)[:, None]
    contour = np.stack([c[0] + 0.2 * np.sin(a), np.broadcast_to(contour_y, a.shape),
                        c[2] + 0.2 * np.cos(a)], axis=-1)
    face_idx, bary = _closest_faces(np.concatenate([static, contour.reshape(-1, 3)]), vertices, faces)
    n = len(static)
    return {"lmk_faces_idx": face_idx[:n], "lmk_bary_coords": bary[:n],
            "dynamic_lmk_faces_idx": face_idx[n:].reshape(len(bins), len(psi)),
            "dynamic_lmk_bary_coords": bary[n:].reshape(len(bins), len(psi), 3)}


def kintree_table(parents: tuple[int, ...]) -> np.ndarray:
    """(2,J) table as in the real files: parents (the root's as 4294967295) over joint ids."""
    top = np.array([4294967295 if p < 0 else p for p in parents], dtype=np.int64)
    return np.stack([top, np.arange(len(parents), dtype=np.int64)])
