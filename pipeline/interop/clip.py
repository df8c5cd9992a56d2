"""One released clip as the exporters need it: the shaped body rig, its per-joint motion and
the posed object.

The rig is the body model's own skeleton (smplx joint order and names) at the clip's shape:
rest vertices and joints shaped by its betas (or its subject's v_template), the model's skin
weights. Posing it with the clip's joint rotations by linear blend skinning gives smplx's
forward pass *without pose correctives* (smplx adds ``posedirs`` offsets before skinning;
no skinned-mesh format carries them).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch
from smplx.joint_names import JOINT_NAMES, SMPLH_JOINT_NAMES

from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.motion.world import transform_sequence
from pipeline.render.scene import POSE_ARRAYS, clip_layer_of
from pipeline.store import StageReader
from schemas.shards import OBJECT_SCALE

JOINT_NAMES_OF = {"smplx": tuple(JOINT_NAMES[:55]), "smplh": tuple(SMPLH_JOINT_NAMES[:52])}


@dataclass(frozen=True)
class BodyRig:
    """A body model at one shape: skeleton and skinned mesh at rest (world y-up, metres)."""

    family: str                  # smplx | smplh
    gender: str
    joint_names: tuple[str, ...]  # (J,)
    parents: np.ndarray          # (J,) int, parents[0] = -1
    rest_joints: np.ndarray      # (J,3)
    rest_vertices: np.ndarray    # (V,3)
    weights: np.ndarray          # (V,J) skin weights, rows sum to 1
    faces: np.ndarray            # (F,3) int


@dataclass(frozen=True)
class ClipMotion:
    """The clip's motion on its rig, frame axis first."""

    fps: float
    rotations: np.ndarray        # (T,J,3) local joint rotations, axis-angle (smplx's full pose)
    root_position: np.ndarray    # (T,3) world position of the root joint (rest pelvis + transl)
    transl: np.ndarray           # (T,3) smplx's transl
    betas: np.ndarray            # (B,) the clip's betas


@dataclass(frozen=True)
class ObjectMotion:
    """The clip's object: centred template and its per-frame pose ``s R v + t``."""

    name: str
    vertices: np.ndarray         # (V,3)
    faces: np.ndarray            # (F,3) int
    rotation: np.ndarray         # (T,3) axis-angle
    translation: np.ndarray      # (T,3)
    scale: np.ndarray | None     # (T,) or None (size of the template)


@dataclass(frozen=True)
class ExportClip:
    seq_id: str
    rig: BodyRig
    motion: ClipMotion
    object: ObjectMotion | None
    synthetic: bool              # from a SYNTHETIC build: say so in what is written
    frames: dict[str, np.ndarray]  # the contract pose arrays (T, ...) the motions came from


def body_rig(layer, betas: np.ndarray, gender: str) -> BodyRig:
    """The `BodyRig` of an smplx ``layer`` (`pipeline.body.models.body_layer`) at betas (B,)."""
    family = "smplx" if hasattr(layer, "expression") else "smplh"
    skinner = SubsetSkinner(layer, np.arange(layer.v_template.shape[0]))
    with torch.no_grad():
        vertices, joints = skinner.shaped_rest(torch.as_tensor(np.asarray(betas, dtype=np.float64)))
    parents = layer.parents.numpy().astype(np.int64).copy()
    parents[0] = -1
    return BodyRig(family=family, gender=gender, joint_names=JOINT_NAMES_OF[family], parents=parents,
                   rest_joints=joints.double().numpy(), rest_vertices=vertices.double().numpy(),
                   weights=layer.lbs_weights.double().numpy(), faces=np.asarray(layer.faces, dtype=np.int64))


def clip_motion(frames: dict[str, np.ndarray], rig: BodyRig, fps: float, betas: np.ndarray) -> ClipMotion:
    """The `ClipMotion` of contract pose arrays (T, ...) on ``rig``."""
    t = {k: torch.as_tensor(np.asarray(v, dtype=np.float64)) for k, v in frames.items()}
    transl = t["body/transl"].numpy()
    return ClipMotion(fps=float(fps), rotations=full_pose(t, rig.family).numpy(),
                      root_position=transl + rig.rest_joints[0], transl=transl,
                      betas=np.asarray(betas, dtype=np.float64))


def read_clip(reader: StageReader, seq_id: str, body_models_root) -> ExportClip:
    """One clip of a stage folder (a release) with its rig and its object."""
    row = reader.row(seq_id)
    names = POSE_ARRAYS + [OBJECT_SCALE] * (OBJECT_SCALE in reader.array_names)
    frames = {k: np.asarray(v, dtype=np.float64) for k, v in reader.frames(seq_id, names).items()}
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    rig = body_rig(layer, betas, row["gender"])
    template = reader.objects().get(row["object"])
    obj = None
    if template is not None:
        obj = ObjectMotion(name=row["object"], vertices=np.asarray(template["vertices"], dtype=np.float64),
                           faces=np.asarray(template["faces"], dtype=np.int64),
                           rotation=frames["object/rotation"], translation=frames["object/translation"],
                           scale=frames.get(OBJECT_SCALE))
    return ExportClip(seq_id=seq_id, rig=rig, motion=clip_motion(frames, rig, float(row["fps"]), betas),
                      object=obj, synthetic=reader.synthetic, frames=frames)


def change_world(clip: ExportClip, rotation: np.ndarray) -> ExportClip:
    """``clip`` in the world ``x' = R x`` (R (3,3); e.g. to a z-up tool's frame): the rig is
    the same (rest pose in model space), the root and the object move."""
    frames = transform_sequence(clip.frames, rotation, np.zeros(3), clip.rig.rest_joints[0])
    obj = clip.object
    if obj is not None:
        obj = replace(obj, rotation=frames["object/rotation"], translation=frames["object/translation"])
    return replace(clip, frames=frames, object=obj,
                   motion=clip_motion(frames, clip.rig, clip.motion.fps, clip.motion.betas))

