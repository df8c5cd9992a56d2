"""Bring one sequence into the toolkit's world: y-up, metres, ground at y = 0.

Steps: the source's fixed frame rotation (z-up and camera y-down sources), an optional
tilt correction that levels the ground normal fitted through the body's lowest points
(camera frames), then a vertical shift putting the lowest body or object vertex of the
first frames at y = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pipeline.body.forward import body_vertices, rest_pelvis
from pipeline.geometry.frames import rotation_between_vectors
from pipeline.motion.ground import fit_ground_normal
from pipeline.motion.world import object_vertices, transform_sequence

UP = np.array([0.0, 1.0, 0.0])


@dataclass
class Alignment:
    rotation: np.ndarray  # (3,3) source frame -> world
    translation: np.ndarray  # (3,)
    tilt_deg: float  # angle of the tilt correction applied
    ground_offset: float  # metres moved down to put the lowest vertex at y = 0


def _lowest_heights(layer, frames, betas, rotation, sl: slice, chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Per frame in ``sl``: the lowest body point (F,3) after ``rotation`` and its height (F,)."""
    sub = {k: np.asarray(v)[sl] for k, v in frames.items()}
    points, heights = [], []
    n = sub["body/transl"].shape[0]
    for a in range(0, n, chunk):
        part = {k: v[a : a + chunk] for k, v in sub.items()}
        v = body_vertices(layer, part, betas) @ rotation.T
        idx = v[..., 1].argmin(axis=1)
        low = v[np.arange(v.shape[0]), idx]
        points.append(low)
        heights.append(low[:, 1])
    return np.concatenate(points), np.concatenate(heights)


def align_sequence(
    frames: dict[str, np.ndarray],
    betas: np.ndarray,
    layer,
    template: np.ndarray | None,
    world_to_yup: np.ndarray,
    level_ground: bool,
    ground_frames: int,
) -> tuple[dict[str, np.ndarray], Alignment]:
    """Frame arrays in the y-up world with the ground at 0, and the transform applied.

    ``layer`` is the sequence's smplx layer (with its v_template where the source has one),
    ``template`` (V,3) its centred object template (None: body only).
    """
    rotation = np.asarray(world_to_yup, dtype=np.float64)
    tilt = 0.0
    n = np.asarray(frames["body/transl"]).shape[0]
    if level_ground:
        points, _ = _lowest_heights(layer, frames, betas, rotation, slice(None))
        normal = fit_ground_normal(points, UP)
        level = rotation_between_vectors(torch.as_tensor(normal), torch.as_tensor(UP)).numpy()
        tilt = float(np.degrees(np.arccos(np.clip(normal @ UP, -1.0, 1.0))))
        rotation = level @ rotation
    sl = slice(0, n) if ground_frames <= 0 else slice(0, min(n, ground_frames))
    _, heights = _lowest_heights(layer, frames, betas, rotation, sl)
    low = heights.min()
    if template is not None and len(template):
        obj = object_vertices(template, np.asarray(frames["object/rotation"])[sl],
                              np.asarray(frames["object/translation"])[sl]) @ rotation.T
        low = min(low, obj[..., 1].min())
    translation = np.array([0.0, -low, 0.0])
    out = transform_sequence(frames, rotation, translation, rest_pelvis(layer, betas))
    return out, Alignment(rotation, translation, tilt, float(low))
