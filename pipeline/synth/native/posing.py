"""A clip's body root and object pose in a source's native frame, the first step of every
native writer: ``x_native = rotation @ x_world + offset`` applied to the clip's SMPL-family
root (about the rest pelvis of the betas the source stores) and to its object pose (of the
template as the source shifts it). The math is in ``frames.py``; this is what each writer
asks of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from pipeline.synth.clip import SynthClip
from pipeline.synth.native import body_model as bm
from pipeline.synth.native.frames import body_root_to_frame, object_pose_to_frame, rotation_matrices


@dataclass(frozen=True)
class NativeBody:
    """A clip's body as a source stores it, its root in the source's native frame."""

    betas: np.ndarray  # (k,) the betas the source stores
    model: Any  # the clip's smplx layer (family, gender) with k betas
    pelvis: np.ndarray  # (3,) the rest pelvis joint J0 of ``betas``
    global_orient: np.ndarray  # (T,3) axis-angle, native frame
    transl: np.ndarray  # (T,3) smplx ``transl``, native frame


def native_body(clip: SynthClip, body_models_root: Path, betas: np.ndarray, rotation: np.ndarray,
                offset: np.ndarray) -> NativeBody:
    """``clip``'s body with ``betas`` (k,) and its root moved by ``rotation`` (3,3), ``offset`` (3,)."""
    model = bm.body_model(body_models_root, clip.body_model, clip.gender, betas.shape[0])
    pelvis = bm.rest_pelvis(model, betas)
    orient, transl = body_root_to_frame(clip.global_orient, clip.transl, pelvis, rotation, offset)
    return NativeBody(betas, model, pelvis, orient, transl)


def native_object_pose(clip: SynthClip, template_shift: np.ndarray, rotation: np.ndarray,
                       offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``clip``'s object pose of the template shifted by ``template_shift`` (3,) (the
    source's own template ``v_c + template_shift``), moved by ``rotation`` (3,3), ``offset``
    (3,) -> rotation (T,3,3), translation (T,3)."""
    return object_pose_to_frame(rotation_matrices(clip.object_rotation), clip.object_translation,
                                template_shift, rotation, offset)


def own_mean_shift(template: trimesh.Trimesh) -> np.ndarray:
    """The ``template_shift`` (3,) of a source whose poses apply to the clip's template
    centred at its own vertex mean: ``-mean(v_c)``."""
    return -np.asarray(template.vertices, dtype=np.float64).mean(axis=0)
