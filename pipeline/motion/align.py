"""Bring one sequence into the toolkit's world: y-up, metres, ground at y = 0.

Steps: the source's fixed frame rotation (z-up and camera y-down sources), an optional
tilt correction that levels the ground plane of the sequence's camera set-up (fitted by
`setup_plane` to the contacts that `ground_candidates` collects from every sequence the
camera filmed), then a vertical shift putting the lowest body or object vertex of the
first frames at y = 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from pipeline.body.forward import body_vertices, rest_pelvis
from pipeline.geometry.frames import rotation_between_vectors
from pipeline.motion.ground import UP, GroundPlane, contact_mask, grouped, refine_ground
from pipeline.motion.world import frame_object_vertices, transform_sequence

# Candidates a sequence hands on for pooling: vertices this far (m) above their group's
# lowest along the sequence's own plane, far more than that plane's error across a body.
CANDIDATE_BAND = 0.05


@dataclass
class Alignment:
    rotation: np.ndarray  # (3,3) source frame -> world
    translation: np.ndarray  # (3,)
    tilt_deg: float  # angle of the tilt correction applied
    ground_offset: float  # metres moved down to put the lowest vertex at y = 0


@dataclass
class GroundCandidates:
    """Possible ground contacts of one sequence in its rough y-up frame (after world_to_yup)."""

    points: np.ndarray  # (N,3) float32
    groups: np.ndarray  # (N,) int: one id per body or object per frame, contiguous
    plane: GroundPlane  # the sequence's own plane (for reporting; pooling refits)


def _lowest_heights(layer, frames, betas, rotation, sl: slice, chunk: int = 256) -> np.ndarray:
    """Per frame in ``sl``: the height (F,) of the lowest body vertex after ``rotation``."""
    sub = {k: np.asarray(v)[sl] for k, v in frames.items()}
    heights = []
    n = sub["body/transl"].shape[0]
    for a in range(0, n, chunk):
        part = {k: v[a : a + chunk] for k, v in sub.items()}
        heights.append((body_vertices(layer, part, betas) @ rotation.T)[..., 1].min(axis=1))
    return np.concatenate(heights)


def sample_frames(n_frames: int, count: int, fps: float = 30.0, source_fps: float | None = None) -> np.ndarray:
    """At most ``count`` frame indices spread evenly over [0, n_frames).

    With ``source_fps`` (the rate before resampling to ``fps``), only frames whose time is
    a source sample are taken (every third of a 10 fps source at 30 fps): interpolated
    frames need not touch the ground. Falls back to all frames when fewer than 3 coincide.
    """
    frames = np.arange(n_frames)
    if source_fps:
        step = frames * float(source_fps) / float(fps)
        measured = frames[np.abs(step - np.round(step)) < 1e-6]
        frames = measured if len(measured) >= 3 else frames
    pick = np.unique(np.linspace(0, len(frames) - 1, min(len(frames), max(count, 2))).round().astype(int))
    return frames[pick]


def ground_candidates(frames: dict[str, np.ndarray], betas: np.ndarray, layer, template: np.ndarray | None,
                      world_to_yup: np.ndarray, frame_count: int = 100, contact_band: float = 1e-4,
                      inlier: float = 0.005, fps: float = 30.0, source_fps: float | None = None,
                      seed: int = 0) -> GroundCandidates:
    """The first pass of the set-up ground fit for one sequence.

    Body (and object, ``template`` (V,3)) vertices of up to ``frame_count`` frames
    (`sample_frames` with ``fps`` / ``source_fps``), turned by
    ``world_to_yup`` (3,3); the sequence's own plane from them (`refine_ground`); and the
    vertices within `CANDIDATE_BAND` of each group's lowest along that plane, which
    `setup_plane` pools with the other sequences of the set-up.
    """
    rotation = np.asarray(world_to_yup, dtype=np.float64)
    idx = sample_frames(np.asarray(frames["body/transl"]).shape[0], frame_count, fps, source_fps)
    sub = {k: np.asarray(v)[idx] for k, v in frames.items()}
    sets = [body_vertices(layer, sub, betas) @ rotation.T]
    if template is not None and len(template):
        sets.append(frame_object_vertices(template, sub) @ rotation.T)
    parts = [grouped(v, k * len(idx)) for k, v in enumerate(sets)]
    points = np.concatenate([p for p, _ in parts])
    groups = np.concatenate([g for _, g in parts])
    plane = refine_ground(points, groups, UP, contact_band=contact_band, inlier=inlier, seed=seed)
    keep = contact_mask(points, groups, plane.normal, CANDIDATE_BAND)
    return GroundCandidates(points[keep].astype(np.float32), groups[keep], plane)


def setup_plane(candidates: Sequence[GroundCandidates], contact_band: float = 1e-4, inlier: float = 0.005,
                seed: int = 0) -> GroundPlane:
    """One ground plane for all sequences of a camera set-up, from their candidates (in one
    rough y-up frame: the set-up's sequences share the camera and world_to_yup)."""
    points, groups, base = [], [], 0
    for c in candidates:
        if len(c.groups):
            points.append(np.asarray(c.points, dtype=np.float64))
            groups.append(np.asarray(c.groups) - c.groups.min() + base)
            base = int(groups[-1].max()) + 1
    if not points:
        return GroundPlane(UP.copy(), 0.0, 0, 0, False)
    return refine_ground(np.concatenate(points), np.concatenate(groups), UP, contact_band=contact_band,
                         inlier=inlier, seed=seed)


def align_sequence(
    frames: dict[str, np.ndarray],
    betas: np.ndarray,
    layer,
    template: np.ndarray | None,
    world_to_yup: np.ndarray,
    ground_normal: np.ndarray | None,
    ground_frames: int,
) -> tuple[dict[str, np.ndarray], Alignment]:
    """Frame arrays in the y-up world with the ground at 0, and the transform applied.

    ``layer`` is the sequence's smplx layer (with its v_template where the source has one),
    ``template`` (V,3) its centred object template (None: body only), ``ground_normal`` (3,)
    the set-up's ground normal in the frame after ``world_to_yup`` (None: no tilt correction).
    """
    rotation = np.asarray(world_to_yup, dtype=np.float64)
    tilt = 0.0
    n = np.asarray(frames["body/transl"]).shape[0]
    if ground_normal is not None:
        normal = np.asarray(ground_normal, dtype=np.float64)
        level = rotation_between_vectors(torch.as_tensor(normal), torch.as_tensor(UP)).numpy()
        tilt = float(np.degrees(np.arccos(np.clip(normal @ UP / np.linalg.norm(normal), -1.0, 1.0))))
        rotation = level @ rotation
    sl = slice(0, n) if ground_frames <= 0 else slice(0, min(n, ground_frames))
    low = _lowest_heights(layer, frames, betas, rotation, sl).min()
    if template is not None and len(template):
        obj = frame_object_vertices(template, frames, sl) @ rotation.T
        low = min(low, obj[..., 1].min())
    translation = np.array([0.0, -low, 0.0])
    out = transform_sequence(frames, rotation, translation, rest_pelvis(layer, betas))
    return out, Alignment(rotation, translation, tilt, float(low))
