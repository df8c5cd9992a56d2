"""OMOMO layout: joblib dumps ``{train,test}_diffusion_manip_seq_joints24.p`` of
``{int: seq}``, meshes ``captured_objects/<obj>_cleaned_simplified.obj`` and the text
JSON ``omomo_text_anno_json_data/<seq_name>.json``.

30 fps, z-up, SMPL-X gendered with 16 betas and no hand pose (the release has none).
Objects are posed ``v = scale * R @ v + t`` on the raw, uncentred template; mop and
vacuum come in ``_top`` / ``_bottom`` parts with ``obj_bottom_*`` poses.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import joblib
import numpy as np
import trimesh

from pipeline.synth.clip import SynthClip
from pipeline.synth.native import body_model as bm
from pipeline.synth.native.frames import Y_UP_TO_Z_UP, rotation_matrices
from pipeline.synth.native.layout import (
    PICKLE_PROTOCOL,
    WrittenClip,
    assign_ids,
    check_clip,
    export_mesh,
    raw_offset,
    raw_templates,
    seed_for,
    stored_betas,
    unique_name,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose

SOURCE = "OMOMO"
FPS = 30.0
N_BETAS = 16
TRAIN_FILE = "train_diffusion_manip_seq_joints24.p"
TEST_FILE = "test_diffusion_manip_seq_joints24.p"
TEST_SUBJECTS = (16, 17)
MAX_TRAIN_SUBJECT = 15
TWO_PART = ("mop", "vacuum")
# The bottom part of a two-part object: faces below this fraction of its height.
BOTTOM_FRACTION = 0.25
WORLD_ROTATION = Y_UP_TO_Z_UP
WORLD_OFFSET = np.zeros(3)
# SMPL's 24 joints from SMPL-X's: the 22 body joints, then the middle-finger bases
# standing in for SMPL's hand joints.
JOINTS24 = tuple(range(22)) + (28, 43)
PARENTS24 = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21)

NOTES = """\
OMOMO (SYNTHETIC): joblib dumps `train_diffusion_manip_seq_joints24.p` (subjects 1-15)
and `test_diffusion_manip_seq_joints24.p` (subjects 16-17) of `{int: seq}`; each seq a
dict of seq_name ('sub3_largetable_012'), gender, betas (1,16), trans (T,3), root_orient
(T,3), pose_body (T,63), rest_offsets (24,3), trans2joint (3,), obj_trans (T,3,1),
obj_rot (T,3,3), obj_scale (T,) (one scale per object here: the clean truth is rigid; the
official loader applies it per frame), obj_com_pos (T,3) (mop / vacuum add obj_bottom_trans,
obj_bottom_rot, obj_bottom_scale). float32, 30 fps, z-up world, SMPL-X gendered, no hand
pose (zero = flat hands). Objects `captured_objects/<obj>_cleaned_simplified.obj`
(`_top.obj` / `_bottom.obj` for mop and vacuum), uncentred and unscaled, posed
`scale * R @ v + t`. trans2joint = -J0 (the rest pelvis joint), rest_offsets = rest joint
minus parent joint (the root row holds J0). Text: `omomo_text_anno_json_data/<seq>.json`.
"""


def object_scale(name: str) -> float:
    """A fixed per-object scale between the raw file and the captured size."""
    return float(np.random.default_rng(seed_for("omomo-scale", name)).uniform(0.8, 1.25))


def split_two_part(mesh: trimesh.Trimesh) -> dict[str, trimesh.Trimesh]:
    """Top and bottom parts of a mop / vacuum: faces whose centre is in the lowest
    ``BOTTOM_FRACTION`` of the height form the bottom."""
    centres = mesh.vertices[mesh.faces].mean(axis=1)[:, 1]
    low, high = mesh.vertices[:, 1].min(), mesh.vertices[:, 1].max()
    bottom = centres < low + BOTTOM_FRACTION * (high - low)
    if bottom.all() or not bottom.any():
        # No face above (or below) the cut: split by rank so both parts exist.
        bottom = centres <= np.quantile(centres, BOTTOM_FRACTION)
    return {"top": _faces_mesh(mesh, ~bottom), "bottom": _faces_mesh(mesh, bottom)}


def _faces_mesh(mesh: trimesh.Trimesh, keep: np.ndarray) -> trimesh.Trimesh:
    faces = mesh.faces[keep]
    used = np.unique(faces)
    index = np.full(len(mesh.vertices), -1)
    index[used] = np.arange(used.size)
    return trimesh.Trimesh(mesh.vertices[used], index[faces], process=False)


def mesh_paths(name: str) -> dict[str, Path]:
    """Part -> mesh path of an object ('whole' for one-part objects)."""
    folder = Path("captured_objects")
    if name in TWO_PART:
        return {part: folder / f"{name}_cleaned_simplified_{part}.obj" for part in ("top", "bottom")}
    return {"whole": folder / f"{name}_cleaned_simplified.obj"}


def subject_numbers(clips: Sequence[SynthClip]) -> dict[str, int]:
    """OMOMO subject number per clip subject: ``sub<k>`` subjects keep k; the others take
    the first free train number (1-15), then the test ones (16-17)."""
    pool = tuple(f"sub{k}" for k in range(1, MAX_TRAIN_SUBJECT + 1)) + tuple(f"sub{k}" for k in TEST_SUBJECTS)
    ids = assign_ids(clips, {"male": pool, "female": pool})
    return {subject: int(native[3:]) for subject, native in ids.items()}


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-X male/female, 30 fps) in the OMOMO layout under ``out_root``."""
    for clip in clips:
        check_clip(clip, SOURCE, "smplx", ("male", "female"), FPS)
    for name, raw in raw_templates(clips, objects, object_scale).items():
        parts = split_two_part(raw) if name in TWO_PART else {"whole": raw}
        for part, path in mesh_paths(name).items():
            export_mesh(parts[part], out_root / path)

    numbers = subject_numbers(clips)
    splits: dict[str, dict[int, dict]] = {TRAIN_FILE: {}, TEST_FILE: {}}
    taken: set[str] = set()
    written = []
    for clip in clips:
        sub = numbers[clip.subject]
        # A clip already named `sub<its number>_<its object>_<nnn>` keeps its name.
        named = re.fullmatch(rf"sub{sub}_{re.escape(clip.object_name)}_\d{{3}}", clip.name)
        seq_name = unique_name(clip.name if named else None,
                               lambda k, sub=sub, obj=clip.object_name: f"sub{sub}_{obj}_{k:03d}", taken)
        file = TEST_FILE if sub in TEST_SUBJECTS else TRAIN_FILE
        splits[file][len(splits[file])] = _sequence(clip, seq_name, objects[clip.object_name], body_models_root)
        text = out_root / "omomo_text_anno_json_data" / f"{seq_name}.json"
        text.parent.mkdir(parents=True, exist_ok=True)
        text.write_text(json.dumps({seq_name: clip.text}) + "\n")
        files = (file, str(text.relative_to(out_root)), *map(str, mesh_paths(clip.object_name).values()))
        written.append(written_clip(clip, seq_name, files, WORLD_ROTATION, WORLD_OFFSET, notes={"hands": "not stored"}))
    for file, data in splits.items():
        joblib.dump(data, out_root / file, protocol=PICKLE_PROTOCOL)
    return written


def _sequence(clip: SynthClip, seq_name: str, template_mesh, root) -> dict:
    body = native_body(clip, root, stored_betas(clip, SOURCE, N_BETAS), WORLD_ROTATION, WORLD_OFFSET)
    rest_joints = bm.rest_joints(body.model, body.betas)[list(JOINTS24)]
    offsets = rest_joints - np.where(np.array(PARENTS24)[:, None] < 0, 0.0, rest_joints[np.maximum(PARENTS24, 0)])
    scale = object_scale(clip.object_name)
    rot_n, trans_n = native_object_pose(clip, raw_offset(clip.object_name), WORLD_ROTATION, WORLD_OFFSET)
    template = np.asarray(template_mesh.vertices, dtype=np.float64)
    com = (clip.object_translation + template.mean(axis=0) @ rotation_matrices(clip.object_rotation).transpose(0, 2, 1))
    t = clip.n_frames
    f32 = np.float32
    seq = {
        "seq_name": seq_name,
        "gender": clip.gender,
        "betas": body.betas[None].astype(f32),
        "trans": body.transl.astype(f32),
        "root_orient": body.global_orient.astype(f32),
        "pose_body": clip.body_pose.reshape(t, 63).astype(f32),
        "rest_offsets": offsets.astype(f32),
        "trans2joint": (-body.pelvis).astype(f32),
        "obj_trans": trans_n[:, :, None].astype(f32),
        "obj_rot": rot_n.astype(f32),
        "obj_scale": np.full(t, scale, dtype=f32),
        "obj_com_pos": (com @ WORLD_ROTATION.T + WORLD_OFFSET).astype(f32),
    }
    if clip.object_name in TWO_PART:
        seq["obj_bottom_trans"] = seq["obj_trans"].copy()
        seq["obj_bottom_rot"] = seq["obj_rot"].copy()
        seq["obj_bottom_scale"] = seq["obj_scale"].copy()
    return seq
