"""Write SYNTHETIC SMPL-H and SMPL-X body models in the real smplx file layout.

`write_body_models(root)` writes ``root/smplh/SMPLH_{NEUTRAL,MALE,FEMALE}.npz`` and
``root/smplx/SMPLX_{NEUTRAL,MALE,FEMALE}.npz`` with the keys ``smplx.create(root, ...,
ext='npz')`` reads, so the real loading code runs on them unchanged: the SMPL-H/SMPL-X
joint trees (52/55 joints) and vertex counts (6,890/10,475), 16 shape directions (SMPL-X:
300 shape + 100 expression slots), zero pose correctives, hand PCA bases and means, and
for SMPL-X the face landmark embedding. They are not SMPL: the surface, rig and shape
space are our own (see `body_mesh` and `body_rig`), and every file says so.

The 77 InterAct markers sit on these models at the anatomical places of the published
marker set; `marker_documents()` gives their vertex ids for each family, picked on the very
surfaces written, and `write_body_models` writes them beside the models
(``root/synthetic_{smplh,smplx}.json``, where `pipeline.body.marker_sets` looks for sets it
does not package). The surfaces come from floating-point mesh booleans whose last bits can
differ between machines, so the ids are never shipped: each run picks its own.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from smplx.vertex_ids import vertex_ids as SMPLX_VERTEX_IDS

from pipeline.synth.body_mesh import (
    FINGERS,
    GROUND_Y,
    BodySurface,
    body_landmarks,
    move_vertices_to_ids,
    rest_joints,
    smplh_surface,
    smplx_surface,
)
from pipeline.synth.body_rig import (
    FACE_JOINTS,
    N_SHAPE_FIELDS,
    SMPLH_JOINTS,
    expression_fields,
    face_landmarks,
    gender_offset,
    hand_pca,
    joint_regressor,
    joint_tree,
    kintree_table,
    shape_fields,
    skinning_weights,
)
from pipeline.synth.clip import SYNTHETIC_LABEL

FAMILIES = ("smplh", "smplx")
GENDERS = ("neutral", "male", "female")
SMPLX_SHAPE_SPACE = 300  # smplx reads expression directions from shapedirs[..., 300:]
SMPLX_EXPRESSION_SPACE = 100

# The 77-marker anatomical table, in the marker order of the published InterAct set.
# Each row: label, body parts the marker may sit on, anchor (point a, point b, t: the
# point a + t (b - a)), offset from the anchor to a point just outside the skin, and the
# joints expected to move it. "{s}"/"{S}" are the side (left/L, right/R); offsets are for
# the left side and mirror for the right. Labels follow MoSh++; the places of labels that
# MoSh++ does not share with the published ids are our reconstruction.
_C = ""  # central marker (no side)
_LEFT_TABLE = [
    ("{S}ANK", ["{s}_leg", "{s}_foot"], ("{s}_ankle", None, 0.0), (0.07, 0.0, 0.0), ["{s}_ankle", "{s}_knee"]),
    ("{S}FWT", ["torso"], ("pelvis", None, 0.0), (0.12, 0.03, 0.15), ["pelvis", "spine1", "{s}_hip"]),
    ("{S}BAK", ["torso"], ("spine3", None, 0.0), (0.08, 0.06, -0.18),
     ["spine3", "spine2", "{s}_collar", "{s}_shoulder"]),
    ("{S}BCEP", ["{s}_arm"], ("{s}_shoulder", "{s}_elbow", 0.45), (0.0, -0.01, 0.08),
     ["{s}_shoulder", "{s}_elbow"]),
    ("{S}BHD", ["head"], ("head_centre", None, 0.0), (0.05, 0.05, -0.12), ["head"]),
    ("{S}BTHI", ["{s}_leg"], ("{s}_hip", "{s}_knee", 0.5), (0.0, 0.0, -0.12), ["{s}_hip", "{s}_knee"]),
    ("{S}BUM", ["torso", "{s}_leg"], ("pelvis", None, 0.0), (0.075, -0.07, -0.16), ["pelvis", "{s}_hip"]),
    ("{S}EAR", ["{s}_ear"], ("{s}_ear", None, 0.0), (0.03, 0.0, 0.0), ["head"]),
    ("{S}ELB", ["{s}_arm"], ("{s}_elbow", None, 0.0), (0.0, 0.04, -0.07), ["{s}_elbow", "{s}_shoulder"]),
    ("{S}ELBIN", ["{s}_arm"], ("{s}_elbow", None, 0.0), (0.0, -0.07, 0.0), ["{s}_elbow", "{s}_shoulder"]),
    ("{S}FHD", ["head"], ("head_centre", None, 0.0), (0.045, 0.06, 0.12), ["head"]),
    ("{S}FIN", ["{s}_palm"], ("{s}_middle1", None, 0.0), (-0.012, 0.05, 0.0),
     ["{s}_wrist", "{s}_middle1", "{s}_index1", "{s}_ring1"]),
    ("{S}FRM", ["{s}_arm"], ("{s}_elbow", "{s}_wrist", 0.5), (0.0, 0.07, 0.0), ["{s}_elbow", "{s}_wrist"]),
    ("{S}FTHI", ["{s}_leg"], ("{s}_hip", "{s}_knee", 0.5), (0.0, 0.0, 0.12), ["{s}_hip", "{s}_knee"]),
    ("{S}HEE", ["{s}_foot"], ("{s}_heel_back", None, 0.0), (0.0, 0.0, -0.05), ["{s}_ankle"]),
    ("{S}IWR", ["{s}_arm", "{s}_palm"], ("{s}_wrist", None, 0.0), (0.0, 0.0, 0.06), ["{s}_wrist", "{s}_elbow"]),
    ("{S}KNE", ["{s}_leg"], ("{s}_knee", None, 0.0), (0.07, 0.0, 0.0), ["{s}_knee", "{s}_hip"]),
    ("{S}KNI", ["{s}_leg"], ("{s}_knee", None, 0.0), (-0.07, 0.0, 0.0), ["{s}_knee", "{s}_hip"]),
    ("{S}MT1", ["{s}_foot"], ("{s}_foot", None, 0.0), (-0.06, 0.0, 0.0), ["{s}_foot", "{s}_ankle"]),
    ("{S}MT5", ["{s}_foot"], ("{s}_foot", None, 0.0), (0.06, 0.0, -0.02), ["{s}_foot", "{s}_ankle"]),
    ("{S}SHNF", ["{s}_leg"], ("{s}_knee", "{s}_ankle", 0.7), (0.0, 0.0, 0.08), ["{s}_knee", "{s}_ankle"]),
    ("{S}OWR", ["{s}_arm", "{s}_palm"], ("{s}_wrist", None, 0.0), (0.0, 0.0, -0.06), ["{s}_wrist", "{s}_elbow"]),
    ("{S}BWT", ["torso"], ("pelvis", None, 0.0), (0.05, 0.06, -0.16), ["pelvis", "spine1", "{s}_hip"]),
    ("{S}FOOTL", ["{s}_foot"], ("{s}_ankle", None, 0.0), (0.06, -0.06, 0.05), ["{s}_ankle", "{s}_foot"]),
    ("{S}CALF", ["{s}_leg"], ("{s}_knee", "{s}_ankle", 0.3), (0.0, 0.0, -0.1), ["{s}_knee", "{s}_ankle"]),
    ("{S}SHN", ["{s}_leg"], ("{s}_knee", "{s}_ankle", 0.35), (0.0, 0.0, 0.09), ["{s}_knee", "{s}_ankle"]),
    ("{S}SHO", ["{s}_arm", "torso"], ("{s}_shoulder", None, 0.0), (0.0, 0.09, 0.0),
     ["{s}_shoulder", "{s}_collar"]),
    ("{S}THI", ["{s}_leg"], ("{s}_hip", "{s}_knee", 0.45), (0.1, 0.0, 0.0), ["{s}_hip", "{s}_knee"]),
    ("{S}THIIN", ["{s}_leg"], ("{s}_hip", "{s}_knee", 0.55), (-0.08, 0.0, 0.02), ["{s}_hip", "{s}_knee"]),
    ("{S}THMB", ["{s}_thumb"], ("{s}_thumb2", "{s}_thumb3", 0.5), (0.0, 0.04, 0.0),
     ["{s}_thumb2", "{s}_thumb3"]),
    ("{S}TOE", ["{s}_foot"], ("{s}_toe_tip", None, 0.0), (0.0, 0.01, 0.04), ["{s}_foot"]),
    ("{S}UPA", ["{s}_arm"], ("{s}_shoulder", "{s}_elbow", 0.55), (0.0, 0.07, -0.02),
     ["{s}_shoulder", "{s}_elbow"]),
    ("{S}BSH", ["torso", "{s}_arm"], ("{s}_shoulder", None, 0.0), (-0.02, 0.03, -0.09),
     ["{s}_shoulder", "{s}_collar", "spine3"]),
    ("{S}TIB", ["{s}_leg"], ("{s}_knee", "{s}_ankle", 0.5), (0.05, 0.0, 0.06), ["{s}_knee", "{s}_ankle"]),
]
_CENTRAL_TABLE = {
    "C7": (["neck", "torso"], ("neck", None, 0.0), (0.0, -0.01, -0.14), ["spine3", "neck"]),
    "CLAV": (["torso", "neck"], ("neck", None, 0.0), (0.0, -0.065, 0.14),
             ["spine3", "neck", "left_collar", "right_collar"]),
    "STRN": (["torso"], ("spine3", None, 0.0), (0.0, 0.0, 0.15), ["spine3", "spine2", "spine1"]),
    "T10": (["torso"], ("spine2", None, 0.0), (0.0, 0.0, -0.15), ["spine1", "spine2", "spine3"]),
}
MARKER_LABELS = (
    ["C7", "CLAV"]
    + [f"L{x}" for x in ("ANK", "FWT", "BAK", "BCEP", "BHD", "BTHI", "BUM", "EAR", "ELB", "ELBIN", "FHD",
                         "FIN", "FRM", "FTHI", "HEE", "IWR", "KNE", "KNI", "MT1", "MT5", "SHNF", "OWR",
                         "BWT", "FOOTL", "CALF", "SHN", "SHO", "THI", "THIIN", "THMB", "TOE", "UPA")]
    + [f"R{x}" for x in ("ANK", "FWT", "BAK", "BCEP", "BHD", "BSH", "BTHI", "BUM", "EAR", "ELB", "ELBIN",
                         "FHD", "FIN", "FRM", "THIIN", "FTHI", "HEE", "IWR", "KNE", "KNI", "MT1", "MT5",
                         "SHNF", "OWR", "BWT", "FOOTL", "SHO", "THI", "THMB", "TIB", "TOE")]
    + ["STRN", "T10"]
    + [f"R{f.upper()}TIP" for f in ("thumb", "index", "middle", "ring", "pinky")]
    + [f"L{f.upper()}TIP" for f in ("thumb", "index", "middle", "ring", "pinky")]
)
MARKER_ROLES = {
    "right_fingertips": [67, 68, 69, 70, 71],
    "left_fingertips": [72, 73, 74, 75, 76],
    "right_foot": [61, 52, 53, 40, 34, 49],
    "left_foot": [29, 30, 18, 19, 7, 2, 15],
    "foot_contact": [32, 25, 20, 21, 16, 54, 55, 59, 64, 50],
}


@dataclass(frozen=True)
class MarkerPlace:
    """One row of the anatomical table, resolved for a side: where marker `label` sits."""

    label: str
    parts: tuple[str, ...]
    target: np.ndarray  # (3,) a point just outside the skin over the place (neutral rest body)
    joints: tuple[str, ...]  # joints expected to move the marker
    fingertip: str | None = None  # "{side}_{finger}" for the ten fingertip markers


def marker_places() -> list[MarkerPlace]:
    """The 77 marker places on the neutral rest body, in marker order."""
    points = {**rest_joints(), **body_landmarks()}
    rows: dict[str, MarkerPlace] = {}

    def resolve(label: str, parts: list[str], anchor: tuple, offset: tuple, joints: list[str],
                side: str, sign: float) -> MarkerPlace:
        s, big = side, {"left": "L", "right": "R"}.get(side, "")
        a, b, t = anchor
        pa = points[a.replace("{s}", s)]
        base = pa if b is None else pa + t * (points[b.replace("{s}", s)] - pa)
        target = base + np.asarray(offset) * (sign, 1.0, 1.0)
        return MarkerPlace(label.replace("{S}", big), tuple(p.replace("{s}", s) for p in parts), target,
                           tuple(j.replace("{s}", s) for j in joints))

    for side, sign in (("left", 1.0), ("right", -1.0)):
        for label, parts, anchor, offset, joints in _LEFT_TABLE:
            place = resolve(label, parts, anchor, offset, joints, side, sign)
            rows[place.label] = place
        for finger in ("thumb", "index", "middle", "ring", "pinky"):
            label = f"{side[0].upper()}{finger.upper()}TIP"
            rows[label] = MarkerPlace(label, (f"{side}_{finger}",), points[f"{side}_{finger}_tip"],
                                      (f"{side}_{finger}3",), fingertip=f"{side}_{finger}")
    for label, (parts, anchor, offset, joints) in _CENTRAL_TABLE.items():
        rows[label] = resolve(label, parts, anchor, offset, joints, _C, 1.0)
    return [rows[label] for label in MARKER_LABELS]


def fingertip_vertex(surface: BodySurface, side: str, finger: str) -> int:
    """The vertex of a finger farthest from its wrist joint."""
    candidates = np.flatnonzero(surface.parts == surface.part_names.index(f"{side}_{finger}"))
    wrist = rest_joints()[f"{side}_wrist"]
    return int(candidates[np.argmax(np.linalg.norm(surface.vertices[candidates] - wrist, axis=1))])


def pick_marker_vertices(surface: BodySurface) -> np.ndarray:
    """Vertex ids (77,) of the marker places on a rest surface of the neutral body: the
    fingertip vertex for the fingertips, else the vertex of the marker's parts nearest to
    its target point."""
    ids = []
    for place in marker_places():
        if place.fingertip is not None:
            side, finger = place.fingertip.split("_")
            ids.append(fingertip_vertex(surface, side, finger))
            continue
        candidates = np.flatnonzero(np.isin(surface.parts, [surface.part_names.index(p) for p in place.parts]))
        d = np.linalg.norm(surface.vertices[candidates] - place.target, axis=1)
        ids.append(int(candidates[np.argmin(d)]))
    return np.asarray(ids, dtype=np.int64)


def _keypoint_vertices(surface: BodySurface) -> dict[str, int]:
    """Vertices for smplx's extra keypoints (nose, eyes, ears, toes, heels, fingertips), keyed
    as in `smplx.vertex_ids`."""
    v, joints, lm = surface.vertices, rest_joints(), body_landmarks()

    def in_part(part: str) -> np.ndarray:
        return np.flatnonzero(surface.parts == surface.part_names.index(part))

    def nearest(parts: list[str], point: np.ndarray) -> int:
        c = np.concatenate([in_part(p) for p in parts])
        return int(c[np.argmin(np.linalg.norm(v[c] - point, axis=1))])

    nose = in_part("nose")
    out = {"nose": int(nose[np.argmax(v[nose, 2])])}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        s = side[0]
        ear = in_part(f"{side}_ear")
        out[f"{s}eye"] = nearest(["head"], joints[f"{side}_eye_smplhf"] + (0.0, 0.0, 0.03))
        out[f"{s}ear"] = int(ear[np.argmax(sign * v[ear, 0])])
        tip = lm[f"{side}_toe_tip"]
        big = s.upper()
        out[f"{big}BigToe"] = nearest([f"{side}_foot"], tip + (-sign * 0.02, 0.005, 0.01))
        out[f"{big}SmallToe"] = nearest([f"{side}_foot"], tip + (sign * 0.03, 0.0, -0.04))
        out[f"{big}Heel"] = nearest([f"{side}_foot"], lm[f"{side}_heel_back"] + (0.0, -0.01, -0.02))
        for finger in FINGERS:
            out[f"{s}{finger}"] = fingertip_vertex(surface, side, finger)
    return out


@dataclass(frozen=True)
class SyntheticSurfaces:
    """Both rest surfaces of the neutral body; smplx_of_smplh (6890,) maps each SMPL-H
    vertex to the SMPL-X vertex at the same rest position."""

    smplh: BodySurface
    smplx: BodySurface
    smplx_of_smplh: np.ndarray


def synthetic_surfaces() -> SyntheticSurfaces:
    """Build both surfaces, numbered so that smplx's built-in keypoint vertex ids
    (`smplx.vertex_ids`) are the nose, eyes, ears, toes, heels and fingertips."""
    h = smplh_surface()
    keypoints = _keypoint_vertices(h)
    h, _ = move_vertices_to_ids(h, {SMPLX_VERTEX_IDS["smplh"][k]: v for k, v in keypoints.items()})
    x, copy = smplx_surface(h)
    placements = {SMPLX_VERTEX_IDS["smplx"][k]: int(copy[SMPLX_VERTEX_IDS["smplh"][k]]) for k in keypoints}
    x, order = move_vertices_to_ids(x, placements)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    return SyntheticSurfaces(h, x, inverse[copy])


def marker_documents(surfaces: SyntheticSurfaces | None = None) -> dict[str, dict]:
    """The synthetic marker-set files' contents ('synthetic_smplh', 'synthetic_smplx')."""
    s = synthetic_surfaces() if surfaces is None else surfaces
    ids_h = pick_marker_vertices(s.smplh)
    ids = {"smplh": ids_h, "smplx": s.smplx_of_smplh[ids_h]}
    counts = {"smplh": f"{len(s.smplh.vertices):,}", "smplx": f"{len(s.smplx.vertices):,}"}
    display = {"smplh": "SMPL-H", "smplx": "SMPL-X"}
    docs = {}
    for family in FAMILIES:
        docs[f"synthetic_{family}"] = {
            "family": f"synthetic_{family}",
            "description": (
                f"SYNTHETIC: the 77 InterAct markers on the toolkit's synthetic {display[family]} "
                f"model ({counts[family]} vertices) written in this folder, not on real "
                f"{display[family]}. Each id is the vertex at the anatomical place of the published "
                "marker with the same index, picked on these very models; the "
                "anatomical table (labels after MoSh++, places of the labels MoSh++ does not share "
                "with the published ids) is our reconstruction. The SMPL-X ids are the SMPL-X vertices "
                "at the rest positions of the SMPL-H ones."),
            "ids": [int(i) for i in ids[family]],
            "names": list(MARKER_LABELS),
            "roles": MARKER_ROLES,
        }
    return docs


def marker_json(doc: dict) -> str:
    """A marker-set document as JSON text, one field per line and lists kept on one line."""
    lines = [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in doc.items() if k != "roles"]
    roles = ",\n".join(f"    {json.dumps(k)}: {json.dumps(v)}" for k, v in doc["roles"].items())
    return "{\n" + ",\n".join([*lines, f'  "roles": {{\n{roles}\n  }}']) + "\n}\n"


def write_marker_sets(folder: Path, surfaces: SyntheticSurfaces) -> dict[str, Path]:
    """Write ``synthetic_smplh.json`` and ``synthetic_smplx.json`` (the markers on
    `surfaces`) into `folder`; paths keyed by set name."""
    paths = {}
    for name, doc in marker_documents(surfaces).items():
        path = Path(folder) / f"{name}.json"
        path.write_text(marker_json(doc))
        paths[name] = path
    return paths


def _write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """np.savez_compressed, but byte-reproducible (fixed member timestamps) and with fast
    deflate (the big arrays are mostly zeros); written to a temporary name and renamed."""
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, value in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asanyarray(value), allow_pickle=False)
            member = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            zf.writestr(member, buffer.getvalue(), compress_type=zipfile.ZIP_DEFLATED, compresslevel=1)
    tmp.replace(path)


def _readme() -> str:
    return f"""# SYNTHETIC body models

{SYNTHETIC_LABEL}.

These files are NOT the SMPL-H or SMPL-X models and contain nothing derived from them.
They are stand-ins that the InterAct toolkit generates (`pipeline/synth/bodies.py`) so
the pipeline, its tests and the built-in fixture build run without the licensed models.
They follow the real smplx file layout (`smplx.create(root, model_type='smplh'|'smplx',
ext='npz')` loads them) with the real joint trees and vertex counts:

- `smplh/SMPLH_{{NEUTRAL,MALE,FEMALE}}.npz`: 6,890 vertices, 52 joints, 16 shape directions.
- `smplx/SMPLX_{{NEUTRAL,MALE,FEMALE}}.npz`: 10,475 vertices, 55 joints, shapedirs with 300
  shape slots (the first 16 used, equal to the SMPL-H ones) and 100 expression slots (the
  first 10 used).
- `synthetic_smplh.json`, `synthetic_smplx.json`: the 77 InterAct markers on these models
  (vertex ids picked on the surfaces written here; marker set names for `markers.sets`).

The surface is a closed union of tubes in the SMPL rest pose (T-pose, y up, facing +z,
pelvis joint at the origin, soles at y = {GROUND_Y} for the neutral template). The
SMPL-X mesh refines the SMPL-H one: every SMPL-H vertex has an SMPL-X vertex at the same
rest position, with the same shape displacements and joints; skinning weights differ
slightly. Pose correctives (posedirs) are zero. Shape: beta0 is height (+6.5 cm per unit),
beta1 girth. Hand PCA rows 1-20 span all finger flexions and knuckle spreads.
smplx 0.1.28 caps `num_betas` at 10 for SMPL-H files with fewer than 300 shape directions,
as it does for the real 16-beta SMPL-H.
"""


def write_body_models(root: Path, seed: int = 0) -> dict[str, Path]:
    """Write the six synthetic model files, their marker sets and ``root/SYNTHETIC.md``.

    seed drives the hand PCA basis beyond its first 20 rows and the expression mixtures;
    the surface, joints, skinning, shape space and marker places do not depend on it.
    Returns paths keyed 'smplh/neutral', ..., 'smplx/female', 'synthetic_smplh',
    'synthetic_smplx' (the marker sets) and 'readme'.
    """
    root = Path(root)
    surfaces = synthetic_surfaces()
    joints = rest_joints()
    hands = {side: hand_pca(side, seed) for side in ("left", "right")}
    smplh_regressor = joint_regressor(surfaces.smplh, joints, SMPLH_JOINTS)
    written: dict[str, Path] = {}
    for family in FAMILIES:
        surface = surfaces.smplh if family == "smplh" else surfaces.smplx
        names, parents = joint_tree(family)
        fields = shape_fields(surface, joints)
        if family == "smplh":
            regressor = smplh_regressor
            shapedirs = fields
            extra = {}
        else:
            regressor = np.zeros((len(names), len(surface.vertices)))
            rows = [names.index(n) for n in SMPLH_JOINTS]
            regressor[np.ix_(rows, surfaces.smplx_of_smplh)] = smplh_regressor
            regressor[[names.index(n) for n in FACE_JOINTS]] = joint_regressor(surface, joints, FACE_JOINTS)
            shapedirs = np.zeros((len(surface.vertices), 3, SMPLX_SHAPE_SPACE + SMPLX_EXPRESSION_SPACE))
            shapedirs[:, :, :N_SHAPE_FIELDS] = fields
            shapedirs[:, :, SMPLX_SHAPE_SPACE:] = expression_fields(surface.vertices, SMPLX_EXPRESSION_SPACE, seed)
            extra = face_landmarks(surface.vertices, surface.faces)
        weights = skinning_weights(surface, joints, names)
        folder = root / family
        folder.mkdir(parents=True, exist_ok=True)
        for gender in GENDERS:
            v_template = surface.vertices + gender_offset(surface.vertices, fields, gender)
            arrays = {
                "v_template": v_template,
                "f": surface.faces.astype(np.int32),
                "J_regressor": regressor,
                "J": regressor @ v_template,
                "weights": weights,
                "kintree_table": kintree_table(parents),
                "shapedirs": shapedirs,
                "posedirs": np.zeros((len(v_template), 3, 9 * (len(names) - 1))),
                "hands_componentsl": hands["left"][0],
                "hands_componentsr": hands["right"][0],
                "hands_meanl": hands["left"][1],
                "hands_meanr": hands["right"][1],
                "bs_style": np.array("lbs"),
                "bs_type": np.array("lrotmin"),
                "gender": np.array(gender),
                "joint_names": np.array(names),
                "SYNTHETIC": np.array(SYNTHETIC_LABEL),
                **extra,
            }
            path = folder / f"{family.upper()}_{gender.upper()}.npz"
            _write_npz(path, arrays)
            written[f"{family}/{gender}"] = path
    written.update(write_marker_sets(root, surfaces))
    readme = root / "SYNTHETIC.md"
    readme.write_text(_readme())
    written["readme"] = readme
    return written

