"""Rigid changes of the world frame applied to a sequence's body and object parameters.

For a world change ``x' = R x + t``, smplx parameters transform as
``global_orient' = R * global_orient`` and ``transl' = R (transl + J0) - J0 + t``, because
smplx rotates the body about its rest root joint J0 before adding ``transl``. The object's
per-frame scale (``object/scale``) is unchanged by a rigid change.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import torch

from pipeline.geometry.frames import posed_object_points
from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from schemas.shards import OBJECT_SCALE


def _compose(rotation: np.ndarray, axis_angle: np.ndarray) -> np.ndarray:
    r = torch.as_tensor(rotation, dtype=torch.float64)
    m = axis_angle_to_matrix(torch.as_tensor(np.asarray(axis_angle), dtype=torch.float64))
    return matrix_to_axis_angle(r @ m).numpy()


def transform_sequence(frames: dict[str, np.ndarray], rotation: np.ndarray, translation: np.ndarray,
                       pelvis_rest: np.ndarray) -> dict[str, np.ndarray]:
    """Frame arrays after the world change x' = R x + t (R (3,3), t (3,), J0 (3,))."""
    R = np.asarray(rotation, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64)
    j0 = np.asarray(pelvis_rest, dtype=np.float64)
    out = dict(frames)
    out["body/global_orient"] = _compose(R, frames["body/global_orient"])
    out["body/transl"] = (np.asarray(frames["body/transl"]) + j0) @ R.T - j0 + t
    out["object/rotation"] = _compose(R, frames["object/rotation"])
    out["object/translation"] = np.asarray(frames["object/translation"]) @ R.T + t
    return out


def object_vertices(template: np.ndarray, rotation: np.ndarray, translation: np.ndarray,
                    scale: np.ndarray | None = None) -> np.ndarray:
    """Posed object vertices (T,V,3) from the centred template (V,3), axis-angle (T,3), t (T,3)
    and the per-frame scale (T,) (``object/scale``; None: 1), through `posed_object_points`."""
    f64 = partial(torch.as_tensor, dtype=torch.float64)
    posed = posed_object_points(f64(np.asarray(template)), axis_angle_to_matrix(f64(np.asarray(rotation))),
                                f64(np.asarray(translation)), None if scale is None else f64(np.asarray(scale)))
    return posed.numpy()


def frame_object_vertices(template: np.ndarray, frames: dict[str, np.ndarray], rows=slice(None)) -> np.ndarray:
    """`object_vertices` of contract ``frames`` at ``rows`` (with ``object/scale`` where the frames have it)."""
    scale = frames.get(OBJECT_SCALE)
    return object_vertices(template, np.asarray(frames["object/rotation"])[rows],
                           np.asarray(frames["object/translation"])[rows],
                           None if scale is None else np.asarray(scale)[rows])
