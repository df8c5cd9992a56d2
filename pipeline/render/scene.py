"""A clip's geometry from any stage's shards: the posed body mesh and the posed object.

The body is the smplx forward pass (`pipeline.body.forward.body_vertices`) of the body
model under ``body_models.root`` with the clip's betas, or with the subject's own
``v_template/<subject>`` from statics.zarr when the stage has one (GRAB-style subjects,
whose shape is a template, not betas). The object is ``scale * R(rotation) @ v + translation``
of its centred template in objects.zarr (``object/scale`` where the stage has it).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pipeline.body.forward import body_vertices
from pipeline.features.clip import body_shape, clip_layer
from pipeline.motion.world import frame_object_vertices
from pipeline.store import StageReader
from schemas.shards import OBJECT_SCALE

POSE_ARRAYS = ["body/transl", "body/global_orient", "body/body_pose", "body/left_hand_pose",
               "body/right_hand_pose", "object/rotation", "object/translation"]


@dataclass(frozen=True)
class ClipGeometry:
    """Posed meshes of frames ``frames`` (T,) of one clip, world y-up, metres."""

    seq_id: str
    frames: np.ndarray          # (T,) frame indices within the clip
    fps: float
    body_vertices: np.ndarray   # (T,V,3)
    body_faces: np.ndarray      # (F,3)
    pelvis: np.ndarray          # (T,3) root joint
    global_orient: np.ndarray   # (T,3) axis-angle
    object_vertices: np.ndarray | None   # (T,O,3), None when the stage has no such object
    object_faces: np.ndarray | None      # (M,3)
    synthetic: bool


_layer = lru_cache(maxsize=8)(clip_layer)


def clip_layer_of(reader: StageReader, seq_id: str, body_models_root) -> tuple[object, np.ndarray]:
    """(smplx layer, betas (B,)) of a clip: its subject's template when statics has one."""
    row = reader.row(seq_id)
    statics = reader.statics()
    templates = [f"v_template/{k}" for k in statics["v_template"].array_keys()] if "v_template" in statics else []
    num_betas, key = body_shape(row, templates)
    layer = _layer(str(body_models_root), row["body_model"], row["gender"], num_betas, key, str(reader.path))
    betas = np.zeros(layer.num_betas)
    if "betas" in statics:
        given = reader.static(seq_id, "betas")[: layer.num_betas]
        betas[: len(given)] = given
    return layer, betas


def clip_geometry(reader: StageReader, seq_id: str, body_models_root, frames: np.ndarray | None = None) -> ClipGeometry:
    """The posed body and object of ``seq_id`` at clip frame indices ``frames`` (all by default)."""
    row = reader.row(seq_id)
    idx = np.arange(int(row["n_frames"])) if frames is None else np.asarray(frames, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= int(row["n_frames"])):
        raise IndexError(f"{reader.path}: {seq_id} has {row['n_frames']} frames; asked for frames "
                         f"{int(idx.min())}..{int(idx.max())}")
    lo, hi = (int(idx.min()), int(idx.max()) + 1) if idx.size else (0, 0)
    names = POSE_ARRAYS + [OBJECT_SCALE] * (OBJECT_SCALE in reader.array_names)
    window = reader.frames(seq_id, names, start=lo, stop=hi)
    pose = {k: np.asarray(v)[idx - lo] for k, v in window.items()}
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    verts, joints = body_vertices(layer, pose, betas, joints=True)
    obj = reader.objects().get(row["object"])
    obj_verts = obj_faces = None
    if obj is not None:
        obj_verts = frame_object_vertices(obj["vertices"], pose)
        obj_faces = np.asarray(obj["faces"], dtype=np.int64)
    return ClipGeometry(
        seq_id=seq_id, frames=idx, fps=float(row["fps"]), body_vertices=verts,
        body_faces=np.asarray(layer.faces, dtype=np.int64), pelvis=joints[:, 0],
        global_orient=pose["body/global_orient"].astype(np.float64), object_vertices=obj_verts,
        object_faces=obj_faces, synthetic=reader.synthetic,
    )
