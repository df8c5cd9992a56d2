"""GRAB layout: ``grab/s<k>/<object>_<intent>[_<n>].npz`` plus ``tools/`` meshes.

Every npz key is a 0-d object array. 120 fps, z-up world, SMPL-X with a per-subject
``v_template`` (``tools/subject_meshes/<gender>/s<k>.ply``, no betas) and 24 PCA hand
coefficients for a ``flat_hand_mean=False`` layer. Objects are raw (uncentred)
``tools/object_meshes/contact_meshes/<object>.ply`` posed as
``verts = v_template @ rodrigues(global_orient) + transl``: row vectors, so the rotation
stored is the transpose of the one applied to column vectors.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from pipeline.synth.clip import SynthClip
from pipeline.synth.native import body_model as bm
from pipeline.synth.native.frames import Y_UP_TO_Z_UP, axis_angles, rotation_matrices
from pipeline.synth.native.layout import (
    WrittenClip,
    assign_ids,
    check_clip,
    export_mesh,
    object_scalar,
    raw_offset,
    raw_templates,
    save_npz,
    unique_name,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose

SOURCE = "GRAB"
FPS = 120.0
N_COMPS = 24
INTENTS = ("lift", "pass", "offhand", "use")
SUBJECT_POOLS = {"male": ("s1", "s2", "s8", "s9", "s10"), "female": ("s3", "s4", "s5", "s6", "s7")}
WORLD_ROTATION = Y_UP_TO_Z_UP
WORLD_OFFSET = np.zeros(3)
# A body vertex this close to the object surface is in contact.
CONTACT_DISTANCE = 0.01
SURFACE_SAMPLES = 20000
TABLE_SIZE = (1.2, 0.8)  # x, depth (m)
SMPLX_WRISTS = {"lhand": 20, "rhand": 21}

NOTES = """\
GRAB (SYNTHETIC): `grab/s<k>/<object>_<intent>[_<n>].npz`, every key a 0-d object array;
120 fps; z-up world (the toolkit's y-up world turned by +90 deg about x); SMPL-X with the
per-subject rest mesh `tools/subject_meshes/<gender>/s<k>.ply` as v_template (no betas);
24 PCA hand coefficients for smplx with flat_hand_mean=False; objects posed as
`v_template @ rodrigues(global_orient) + transl` on the raw (uncentred) ply. `lhand` /
`rhand` carry the wrist rotation and position (no MANO model is synthesised; their
`transl` is the wrist joint, an approximation). `contact` labels are 1 + the index of the
body joint that dominates a vertex, 0 for no contact, within 1 cm of the object surface.
"""


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-X, male/female, 120 fps) in the GRAB layout under ``out_root``."""
    for clip in clips:
        # `table` is GRAB's own second object, written from objects['table'].
        check_clip(clip, SOURCE, "smplx", ("male", "female"), FPS, object_pattern=r"(?!table$)[a-z0-9]+")
    subjects = assign_ids(clips, SUBJECT_POOLS)
    meshes = _write_subject_meshes(clips, subjects, body_models_root, out_root)
    for name, raw in raw_templates(clips, objects).items():
        export_mesh(raw, out_root / _object_path(name))
    export_mesh(_table_mesh(objects), out_root / _object_path("table"))

    written, taken = [], set()
    for clip in clips:
        sbj = subjects[clip.subject]
        # A clip already named `<object>_<intent>[_<n>]` keeps its name and intent.
        named = re.fullmatch(rf"{re.escape(clip.object_name)}_([a-z]+)(?:_\d+)?", clip.name)
        intent = named.group(1) if named else _intent(clip.action)
        base = f"{sbj}/{clip.object_name}_{intent}"
        native = unique_name(f"{sbj}/{clip.name}" if named else None,
                             lambda n, base=base: base if n == 0 else f"{base}_{n}", taken)
        rel = Path("grab") / f"{native}.npz"
        notes = _write_sequence(clip, sbj, intent, objects[clip.object_name], meshes[sbj], body_models_root, out_root / rel)
        written.append(written_clip(clip, native, (str(rel),), WORLD_ROTATION, WORLD_OFFSET, notes=notes))
    return written


def _intent(action: str) -> str:
    action = action.lower()
    return action if action in INTENTS else "use"


def _object_path(name: str) -> Path:
    return Path("tools") / "object_meshes" / "contact_meshes" / f"{name}.ply"


def _subject_path(gender: str, sbj: str, suffix: str = "") -> Path:
    return Path("tools") / "subject_meshes" / gender / f"{sbj}{suffix}.ply"


def _write_subject_meshes(clips, subjects, root, out_root) -> dict[str, str]:
    """Write each subject's shaped rest mesh (and hand parts); return subject -> ply path."""
    paths: dict[str, str] = {}
    betas_of: dict[str, np.ndarray] = {}
    for clip in clips:
        sbj = subjects[clip.subject]
        if sbj in betas_of:
            if not np.allclose(betas_of[sbj], clip.betas):
                raise ValueError(
                    f"GRAB clip {clip.name!r}: subject {clip.subject!r} has other betas in "
                    "another clip; GRAB stores one v_template per subject"
                )
            continue
        betas_of[sbj] = clip.betas
        model = bm.body_model(root, "smplx", clip.gender, clip.betas.shape[0])
        verts = bm.shaped_rest_vertices(model, clip.betas)
        faces = np.asarray(model.faces, dtype=np.int64)
        mesh = trimesh.Trimesh(verts, faces, process=False)
        export_mesh(mesh, out_root / _subject_path(clip.gender, sbj))
        owner = bm.dominant_joint(model)
        for hand in SMPLX_WRISTS:
            keep = np.isin(owner, _hand_joint_ids(model, hand))
            export_mesh(_submesh(mesh, keep), out_root / _subject_path(clip.gender, sbj, f"_{hand}"))
        paths[sbj] = str(_subject_path(clip.gender, sbj))
    return paths


def _hand_joint_ids(model, hand: str) -> np.ndarray:
    """The wrist and every joint below it in the kinematic tree."""
    parents = model.parents.numpy()
    members = {SMPLX_WRISTS[hand]}
    for joint in range(len(parents)):
        if parents[joint] in members:
            members.add(joint)
    return np.array(sorted(members))


def _submesh(mesh: trimesh.Trimesh, keep: np.ndarray) -> trimesh.Trimesh:
    faces = mesh.faces[keep[mesh.faces].all(axis=1)]
    index = np.full(len(mesh.vertices), -1)
    index[keep] = np.arange(int(keep.sum()))
    return trimesh.Trimesh(mesh.vertices[keep], index[faces], process=False)


def _table_mesh(objects: Mapping[str, trimesh.Trimesh]) -> trimesh.Trimesh:
    """The table in its own z-up frame, top face at z = 0: ``objects['table']`` (a centred
    y-up template) turned z-up, or a solid block when no table is given."""
    given = objects.get("table")
    if given is None:
        vertices = trimesh.creation.box(extents=(TABLE_SIZE[0], TABLE_SIZE[1], 1.0)).vertices
        faces = trimesh.creation.box().faces
    else:
        vertices, faces = np.asarray(given.vertices) @ WORLD_ROTATION.T, given.faces
    vertices = vertices - [0.0, 0.0, vertices[:, 2].max()]
    return trimesh.Trimesh(vertices, faces, process=False)


def _table_pose(clip: SynthClip, template: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Table (z-up native frame) under the object's first position, top at its lowest point;
    tables would float below 0.3 m, so then it stands aside at 0.75 m."""
    first = template @ rotation_matrices(clip.object_rotation[0]).T + clip.object_translation[0]
    height = float(first[:, 1].min())
    centre = np.array([first[:, 0].mean(), 0.0, first[:, 2].mean()])
    if height < 0.3:
        height, centre = 0.75, centre + np.array([1.5, 0.0, 0.0])
    top_world = centre + np.array([0.0, height, 0.0])
    return np.zeros(3), WORLD_ROTATION @ top_world + WORLD_OFFSET


def _write_sequence(clip, sbj, intent, template_mesh, vtemp_path, root, path: Path) -> dict[str, float]:
    t = clip.n_frames
    # GRAB stores no betas: its v_template is the rest mesh of all the clip's betas
    native = native_body(clip, root, clip.betas, WORLD_ROTATION, WORLD_OFFSET)
    model, orient, transl = native.model, native.global_orient, native.transl

    (lcoef, lfull, lres), (rcoef, rfull, rres) = bm.clip_hand_pca(root, clip, N_COMPS)
    zeros3 = np.zeros((t, 3))
    body_pose = clip.body_pose.reshape(t, 63)
    f32 = np.float32
    body = {
        "params": {
            "transl": transl.astype(f32),
            "global_orient": orient.astype(f32),
            "body_pose": body_pose.astype(f32),
            "jaw_pose": zeros3.astype(f32),
            "leye_pose": zeros3.astype(f32),
            "reye_pose": zeros3.astype(f32),
            "left_hand_pose": lcoef.astype(f32),
            "right_hand_pose": rcoef.astype(f32),
            "fullpose": np.concatenate([orient, body_pose, zeros3, zeros3, zeros3, lfull, rfull], axis=1).astype(f32),
            "expression": np.zeros((t, 10), dtype=f32),
        },
        "vtemp": vtemp_path,
    }

    template = np.asarray(template_mesh.vertices, dtype=np.float64)
    rot_n, trans_n = native_object_pose(clip, raw_offset(clip.object_name), WORLD_ROTATION, WORLD_OFFSET)
    # Row-vector convention: v @ M with M = rot_n^T, so store axis-angle of rot_n^T.
    obj = {
        "params": {
            "transl": trans_n.astype(f32),
            "global_orient": axis_angles(np.transpose(rot_n, (0, 2, 1))).astype(f32),
        },
        "object_mesh": str(_object_path(clip.object_name)),
    }
    table_orient, table_transl = _table_pose(clip, template)
    table = {
        "params": {
            "transl": np.tile(table_transl, (t, 1)).astype(f32),
            "global_orient": np.tile(table_orient, (t, 1)).astype(f32),
        },
        "table_mesh": str(_object_path("table")),
    }

    contacts = _Contacts(clip, template_mesh, bm.dominant_joint(model))
    joints = []
    for rows, verts, chunk_joints in bm.posed_chunks(model, clip):
        contacts.add(rows, verts)
        joints.append(chunk_joints)
    hands = _hand_params(model, clip, np.concatenate(joints), {"lhand": (lcoef, lfull), "rhand": (rcoef, rfull)}, vtemp_path)

    fields = {
        "gender": clip.gender,
        "sbj_id": sbj,
        "obj_name": clip.object_name,
        "motion_intent": intent,
        "framerate": FPS,
        "n_frames": t,
        "n_comps": N_COMPS,
        "body": body,
        "lhand": hands["lhand"],
        "rhand": hands["rhand"],
        "object": obj,
        "table": table,
        "contact": {"body": contacts.body, "object": contacts.object},
    }
    save_npz(path, {k: object_scalar(v) for k, v in fields.items()})
    return {"left_hand_pca_residual": lres, "right_hand_pca_residual": rres}


def _hand_params(model, clip, joints, hands, vtemp_path: str) -> dict[str, dict]:
    rotations = bm.world_joint_rotations(model, clip)
    out = {}
    for hand, (coef, full) in hands.items():
        wrist = SMPLX_WRISTS[hand]
        out[hand] = {
            "params": {
                "global_orient": axis_angles(WORLD_ROTATION @ rotations[:, wrist]).astype(np.float32),
                "hand_pose": coef.astype(np.float32),
                "transl": (joints[:, wrist] @ WORLD_ROTATION.T + WORLD_OFFSET).astype(np.float32),
                "fullpose": full.astype(np.float32),
            },
            "vtemp": vtemp_path.replace(".ply", f"_{hand}.ply"),
        }
    return out


class _Contacts:
    """Body (T,V) and object (T,N) contact labels, filled a chunk of frames at a time:
    1 + the dominant joint of the body vertex, 0 = no contact."""

    def __init__(self, clip: SynthClip, mesh: trimesh.Trimesh, owner: np.ndarray):
        self.template = np.asarray(mesh.vertices, dtype=np.float64)
        surface, _ = trimesh.sample.sample_surface(mesh, SURFACE_SAMPLES, seed=0)
        self.tree = cKDTree(np.vstack([surface, self.template]))
        self.reach = np.linalg.norm(self.template, axis=1).max() + CONTACT_DISTANCE
        self.rotation = rotation_matrices(clip.object_rotation)
        self.translation = clip.object_translation
        self.owner = owner
        self.body = np.zeros((clip.n_frames, len(owner)), dtype=np.int8)
        self.object = np.zeros((clip.n_frames, len(self.template)), dtype=np.int8)

    def add(self, rows: slice, verts: np.ndarray) -> None:
        for f, frame_verts in zip(range(rows.start, rows.stop), verts, strict=True):
            local = (frame_verts - self.translation[f]) @ self.rotation[f]
            near = np.flatnonzero(np.linalg.norm(local, axis=1) < self.reach)
            if near.size == 0:
                continue
            dist, _ = self.tree.query(local[near], distance_upper_bound=CONTACT_DISTANCE)
            touching = near[np.isfinite(dist)]
            if touching.size == 0:
                continue
            self.body[f, touching] = self.owner[touching] + 1
            d_obj, nearest = cKDTree(local[touching]).query(self.template, distance_upper_bound=CONTACT_DISTANCE)
            hit = np.isfinite(d_obj)
            self.object[f, hit] = self.owner[touching[nearest[hit]]] + 1
