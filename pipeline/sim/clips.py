"""A released (or raw) clip made ready for the simulator: its body model, shape, object template
and the frames tracked, read from a stage output (data contract v1), then its scene and reference."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from pipeline.sim.reference import FRAME_ARRAYS, Reference, ReferenceError, build_reference
from pipeline.sim.scene import ClipScene, clip_scene
from pipeline.store import StageReader
from schemas.sim import SceneParams


@dataclass(frozen=True)
class SimClip:
    """One clip's inputs: vertices (V,3) the object template already scaled; frames the arrays
    of `FRAME_ARRAYS`, frames [0, n) of the clip."""

    seq_id: str
    family: str
    gender: str
    betas: np.ndarray
    object_name: str
    vertices: np.ndarray
    faces: np.ndarray
    frames: dict[str, np.ndarray]
    fps: float
    synthetic: bool


def read_clip(reader: StageReader, seq_id: str, max_frames: int | None = None) -> SimClip:
    """The `SimClip` of ``seq_id`` in a stage output (its first ``max_frames`` frames)."""
    where = f"{reader.path}: {seq_id}"
    row = reader.row(seq_id)  # KeyError names the folder and the clip
    if abs(float(row["fps"]) - 30.0) > 1e-6:
        raise ReferenceError(f"{where}: fps {row['fps']}; the simulator tracks the 30 fps of aligned data")
    n = int(row["n_frames"]) if max_frames is None else min(int(row["n_frames"]), max_frames)
    names = [*FRAME_ARRAYS, *(["object/scale"] if "object/scale" in reader.array_names else [])]
    missing = sorted(set(names) - set(reader.array_names))
    if missing:
        raise ReferenceError(f"{where}: no frame arrays {missing} in {reader.path / 'frames.zarr'}")
    frames = reader.frames(seq_id, names, stop=n)
    objects = reader.objects()
    if row["object"] not in objects:
        raise ReferenceError(f"{where}: object {row['object']!r} has no template in {reader.path / 'objects.zarr'}")
    template = objects[row["object"]]
    scale = np.asarray(frames.pop("object/scale", np.ones(n)), dtype=np.float64).reshape(-1)
    if np.ptp(scale) > 1e-6:
        raise ReferenceError(f"{where}: object/scale varies over the clip ({scale.min():g}..{scale.max():g}); "
                             "a rigid simulated object needs one scale")
    return SimClip(seq_id, row["body_model"], row["gender"], np.asarray(reader.static(seq_id, "betas")),
                   row["object"], np.asarray(template["vertices"], dtype=np.float64) * scale[0],
                   np.asarray(template["faces"]), frames, float(row["fps"]), reader.synthetic)


def prepare(clip: SimClip, body_models_root: str | os.PathLike, scene: SceneParams,
            contact_distance: float) -> tuple[ClipScene, Reference]:
    """The clip's compiled scene and its reference (`SimModelError` / `ReferenceError` name it)."""
    built = clip_scene(body_models_root, clip.family, clip.gender, clip.betas, clip.object_name, clip.vertices,
                       clip.faces, scene, what=clip.seq_id)
    ref = build_reference(built.model, built.skeleton, clip.frames, clip.vertices, contact_distance,
                          fps=clip.fps, where=clip.seq_id, grip_distance=scene.grip_distance)
    return built, ref
