"""InterCap layout: ``Res/<sub>/<obj>/Seg_<k>/res.pkl`` and ``Seg_<k>/Mesh/00000_second_obj.ply``.

``res.pkl`` is a plain pickle of a dict of arrays: SMPL-X with 10 betas, 12 PCA hand
coefficients for a ``flat_hand_mean=False`` layer, in the camera-1 colour frame (OpenCV,
y down); the object pose is ``ob_pose`` / ``ob_trans``, lists of T arrays (3,), applied
as ``v @ R.T + t`` to the raw, uncentred template. 30 fps.

As in the release there is no template folder: each segment carries its posed object
mesh, which InterCap's fitting code (``prox_second/prox/fit_single_frame.py``) exports per
frame as ``ob_v @ Rodrigues(ob_pose[i]).T + ob_trans[i]`` (trimesh, ``process=False``).
The fixture writes the first frame's only (``%05d`` = 00000), the one InterAct's
``process_intercap.py`` builds its templates from.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import trimesh

from pipeline.synth.clip import SynthClip
from pipeline.synth.native import body_model as bm
from pipeline.synth.native.frames import axis_angles, look_at_camera, rotation_matrices
from pipeline.synth.native.layout import (
    WrittenClip,
    assign_ids,
    check_clip,
    export_mesh,
    raw_offset,
    save_pickle,
    shifted,
    stored_betas,
    unique_name,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose

SOURCE = "InterCap"
FPS = 30.0
N_BETAS = 10
N_COMPS = 12
# Subject 09's gender is disputed, so no clip is written as subject 09.
SUBJECT_POOLS = {"male": ("01", "02", "04", "05", "10"), "female": ("03", "06", "07", "08")}
OBJECT_IDS = {
    "suitcase": "01",
    "skateboard": "02",
    "soccerball": "03",
    "umbrella": "04",
    "racket": "05",
    "toolbox": "06",
    "chair": "07",
    "fantabottle": "08",
    "cup": "09",
    "stool": "10",
}
# The posed object mesh of a segment's first frame.
FIRST_MESH = "Mesh/00000_second_obj.ply"
CAMERA_EYE = np.array([0.7, 1.25, 3.1])
CAMERA_TARGET = np.array([0.0, 0.85, 0.0])

NOTES = """\
InterCap (SYNTHETIC): `Res/<sub 01-10>/<obj 01-10>/Seg_<k>/res.pkl`, a plain pickle of a
dict of float32 arrays (betas (T,10), global_orient, transl, jaw/leye/reye_pose (T,3),
body_pose (T,63), left/right_hand_pose (T,12) PCA for smplx flat_hand_mean=False,
expression (T,10), camera_rotation (T,3,3) identity and camera_translation (T,3) zero,
ob_pose / ob_trans lists of T arrays (3,)). Everything is in the camera-1 colour frame
(OpenCV, y down, z forward). No template folder, as in the release: each segment has its
first frame's posed object mesh `Seg_<k>/Mesh/00000_second_obj.ply` (the uncentred template
posed `v @ R.T + t` by ob_pose[0] / ob_trans[0]); the other frames' meshes are left out.
30 fps. Subject genders as InterCap's (subject 09 is not used: disputed).
"""


def object_id(name: str) -> str:
    """InterCap's two-digit object id for an object word or an id."""
    if name in OBJECT_IDS.values():
        return name
    if name not in OBJECT_IDS:
        raise ValueError(f"InterCap object {name!r}: expected one of {sorted(OBJECT_IDS)} or an id 01-10")
    return OBJECT_IDS[name]


def camera() -> tuple[np.ndarray, np.ndarray]:
    """Camera 1: world -> camera rotation (3,3) and offset (3,)."""
    return look_at_camera(CAMERA_EYE, CAMERA_TARGET)


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-X, male/female, 30 fps) in the InterCap layout under ``out_root``."""
    for clip in clips:
        check_clip(clip, SOURCE, "smplx", ("male", "female"), FPS)
        object_id(clip.object_name)
    subjects = assign_ids(clips, SUBJECT_POOLS)

    rotation, offset = camera()
    written, taken = [], set()
    for clip in clips:
        sub, obj = subjects[clip.subject], object_id(clip.object_name)
        # A clip already named `<its subject>/<its object>/Seg_<k>` keeps its name.
        named = re.fullmatch(rf"{sub}/{obj}/Seg_\d+", clip.name)
        native = unique_name(clip.name if named else None, lambda k, sub=sub, obj=obj: f"{sub}/{obj}/Seg_{k}", taken)
        rel = Path("Res") / native / "res.pkl"
        raw = shifted(objects[clip.object_name], raw_offset(clip.object_name))
        notes = _write_result(clip, rotation, offset, body_models_root, out_root / rel, raw)
        files = (str(rel), str(Path("Res") / native / FIRST_MESH))
        written.append(written_clip(clip, native, files, rotation, offset, notes=notes))
    return written


def _write_result(clip, rotation, offset, root, path: Path, raw: trimesh.Trimesh) -> dict[str, float]:
    t = clip.n_frames
    body = native_body(clip, root, stored_betas(clip, SOURCE, N_BETAS), rotation, offset)
    (lcoef, _, lres), (rcoef, _, rres) = bm.clip_hand_pca(root, clip, N_COMPS)
    rot_n, trans_n = native_object_pose(clip, raw_offset(clip.object_name), rotation, offset)
    ob_pose = axis_angles(rot_n).astype(np.float32)
    ob_trans = trans_n.astype(np.float32)
    f32 = np.float32
    zeros3 = np.zeros((t, 3), dtype=f32)
    result = {
        "betas": np.tile(body.betas, (t, 1)).astype(f32),
        "global_orient": body.global_orient.astype(f32),
        "transl": body.transl.astype(f32),
        "jaw_pose": zeros3,
        "leye_pose": zeros3.copy(),
        "reye_pose": zeros3.copy(),
        "body_pose": clip.body_pose.reshape(t, 63).astype(f32),
        "left_hand_pose": lcoef.astype(f32),
        "right_hand_pose": rcoef.astype(f32),
        "expression": np.zeros((t, 10), dtype=f32),
        "camera_rotation": np.tile(np.eye(3, dtype=f32), (t, 1, 1)),
        "camera_translation": np.zeros((t, 3), dtype=f32),
        "ob_pose": [ob_pose[i] for i in range(t)],
        "ob_trans": [ob_trans[i] for i in range(t)],
    }
    save_pickle(path, result)
    # the first frame's posed mesh, written as InterCap's fitting writes every frame's
    posed = np.asarray(raw.vertices) @ rotation_matrices(ob_pose[0].astype(np.float64)).T + ob_trans[0]
    export_mesh(trimesh.Trimesh(posed, raw.faces, process=False), path.parent / FIRST_MESH)
    return {"left_hand_pca_residual": lres, "right_hand_pca_residual": rres}
