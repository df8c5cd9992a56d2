"""A predictions file's sample as a clip to draw: its 77 markers and its object posed by the
predicted motion, read against the release its samples were cut from.

A predictions file (`pipeline.bench.scoring.predictions`, format 1) names each sample by
``seq_id`` and ``start`` and holds the groups its task generates, in the sample's frame
(its first frame canonicalised: y-up, ground at y = 0, so the ground plane stays where
it is). The release gives what the file does not: the clip's object template and scale,
how many of the L frames hold the clip, and the groups the task is conditioned on (o2h
draws the release's object motion beside the predicted markers, h2o the release's
markers beside the predicted object, p2f the release's past frames).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pipeline.bench.data import task_dataset
from pipeline.bench.data.tasks import TASK_SPECS, sample_windows
from pipeline.bench.scoring.predictions import (
    PREDICTED,
    Layout,
    PredictionsError,
    layout_of,
    load_arrays,
    read_predictions,
)
from pipeline.body.marker_sets import N_MARKERS
from pipeline.geometry.frames import posed_object_points
from pipeline.geometry.rotations import rotation_6d_to_matrix
from pipeline.render.markers import bone_indices, facing, marker_mesh, marker_names
from pipeline.render.scene import ClipGeometry
from pipeline.store import StageReader
from schemas.release import split_column
from schemas.shards import OBJECT_SCALE


@dataclass(frozen=True)
class PredictedSample:
    """One sample of a predictions file over its valid frames (n), in the sample's frame."""

    path: Path
    task: str
    seq_id: str
    start: int
    text: str | None
    predicted: tuple[str, ...]    # the groups the file gave; the others are the release's
    fps: float
    markers: np.ndarray           # (n,77,3) m
    object_vertices: np.ndarray   # (n,O,3) m
    object_faces: np.ndarray      # (M,3)
    synthetic: bool


def posed_object_6d(template: np.ndarray, motion: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """Object vertices (T,V,3) of a centred template (V,3) posed by ``motion`` (T,9): the
    representation's 6D rotation (first two rows of R) then translation; ``scale`` (T,) or None."""
    f64 = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float64)  # noqa: E731
    motion = f64(motion)
    posed = posed_object_points(f64(template), rotation_6d_to_matrix(motion[:, :6]), motion[:, 6:9],
                                None if scale is None else f64(scale))
    return posed.numpy()


def read_sample(path: str | os.PathLike, release: str | os.PathLike, sample: int = 0) -> PredictedSample:
    """Sample ``sample`` of the predictions file ``path``, its clip read from ``release``.

    The file is checked as `read_predictions` checks one, against the samples it names,
    which must be samples of the task cut from clips of ``release``. Raises
    PredictionsError naming the file, the field and what was expected; FileNotFoundError
    for a missing release folder.
    """
    path = Path(path)
    reader = StageReader(release)
    task, samples = _named_samples(path)
    if not 0 <= sample < len(samples):
        raise PredictionsError(f"{path}: --sample {sample}: the file holds {len(samples)} samples "
                               f"(0..{len(samples) - 1})")
    _check_in_release(path, reader, task, samples)
    seq_id, start = samples[sample]
    row = reader.row(seq_id)
    split = row.get(split_column(task))
    try:
        dataset = task_dataset(task, reader.path, split, normalisation=None)
    except ValueError as err:
        raise PredictionsError(f"{path}: field 'seq_id' [{sample}] is {seq_id!r}, in the {task} {split!r} split "
                               f"of {reader.path}, which gives no {task} samples: {err}") from None
    index = next((i for i, (c, s, _) in enumerate(dataset.samples)
                  if dataset.clips[c]["seq_id"] == seq_id and s == start), None)
    if index is None:
        why = dataset.skipped.get(seq_id, "no such window")
        raise PredictionsError(f"{path}: field 'seq_id' [{sample}] is {seq_id!r}, which the {task} dataset of "
                               f"{reader.path} leaves out ({why}); expected a clip the task uses")
    layout = Layout(task, dataset.spec.length, layout_of(dataset).widths, tuple(samples))
    predictions = read_predictions(path, layout)
    truth, _, _, _ = dataset.raw_sample(index)
    n = dataset.samples[index][2]
    groups = {g: predictions.groups[g][sample] if g in predictions.groups else truth[g] for g in ("human", "object")}
    past = dataset.spec.past  # p2f: the file's past frames are ignored; draw the release's
    groups = {g: np.concatenate([truth[g][:past], x[past:]])[:n] for g, x in groups.items()}
    obj = reader.objects().get(row["object"])
    if obj is None:
        raise PredictionsError(f"{reader.path}: objects.zarr has no object {row['object']!r} (of clip {seq_id!r}); "
                               f"expected its centred template")
    scale = (reader.frames(seq_id, [OBJECT_SCALE], start, start + n)[OBJECT_SCALE]
             if OBJECT_SCALE in reader.array_names else None)
    text = predictions.text[sample] if predictions.text is not None else None
    return PredictedSample(
        path=path, task=task, seq_id=seq_id, start=int(start), text=text, predicted=tuple(predictions.groups),
        fps=float(row["fps"]), markers=groups["human"].reshape(n, N_MARKERS, 3).astype(np.float64),
        object_vertices=posed_object_6d(obj["vertices"], groups["object"], scale),
        object_faces=np.asarray(obj["faces"], dtype=np.int64), synthetic=reader.synthetic,
    )


def sample_geometry(sample: PredictedSample, frames: np.ndarray | None = None) -> ClipGeometry:
    """The sample at its frame indices ``frames`` (all by default) as a `ClipGeometry` that
    `pipeline.render.render_clip` draws: the marker mesh in place of the body mesh, the
    markers' centre as the pelvis the camera follows, the markers' facing as a yaw-only
    global orientation (all the camera reads of it)."""
    idx = np.arange(len(sample.markers)) if frames is None else np.asarray(frames, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= len(sample.markers)):
        raise IndexError(f"{sample.path}: sample {sample.seq_id}@{sample.start} has {len(sample.markers)} frames; "
                         f"asked for frames {int(idx.min())}..{int(idx.max())}")
    markers = sample.markers[idx]
    names = marker_names()
    vertices, faces = marker_mesh(markers, bone_indices(names))
    yaw = np.zeros((len(idx), 3))
    yaw[:, 1] = facing(markers, names)
    return ClipGeometry(
        seq_id=sample.seq_id, frames=sample.start + idx, fps=sample.fps, body_vertices=vertices, body_faces=faces,
        pelvis=markers.mean(axis=1), global_orient=yaw, object_vertices=sample.object_vertices[idx],
        object_faces=sample.object_faces, synthetic=sample.synthetic,
    )


def sample_caption(sample: PredictedSample) -> str:
    """SYNTHETIC (when the release is) and what the sample is: task, clip, start, text."""
    given = f" {sample.text!r}" if sample.text else ""
    return f"{'SYNTHETIC  ' if sample.synthetic else ''}{sample.task} {sample.seq_id}@{sample.start}{given}"


def _named_samples(path: Path) -> tuple[str, list[tuple[str, int]]]:
    """(task, [(seq_id, start)]) a predictions file names: just enough read to check the
    rest of it with `read_predictions`."""
    arrays = load_arrays(path, ("task", "seq_id", "start"))
    for field in ("task", "seq_id", "start"):
        if field not in arrays:
            raise PredictionsError(f"{path}: field {field!r} is missing; a predictions file holds 'format', "
                                   f"'task', 'seq_id', 'start' and the task's groups")
    task, seq_id, start = (arrays[k] for k in ("task", "seq_id", "start"))
    if task.shape != () or str(task) not in PREDICTED:
        raise PredictionsError(f"{path}: field 'task' is {task.tolist()!r}; expected one of {list(PREDICTED)}")
    if seq_id.dtype.kind != "U" or seq_id.ndim != 1:
        raise PredictionsError(f"{path}: field 'seq_id' has dtype {seq_id.dtype} shape {seq_id.shape}; "
                               f"expected str (N,)")
    if start.dtype.kind not in "iu" or start.shape != seq_id.shape:
        raise PredictionsError(f"{path}: field 'start' has dtype {start.dtype} shape {start.shape}; expected int "
                               f"{seq_id.shape}, one per seq_id")
    return str(task), list(zip(seq_id.tolist(), (int(s) for s in start), strict=True))


def _check_in_release(path: Path, reader: StageReader, task: str, samples: list[tuple[str, int]]) -> None:
    known = set(reader.seq_ids)
    for i, (seq_id, start) in enumerate(samples):
        if seq_id not in known:
            raise PredictionsError(f"{path}: field 'seq_id' [{i}] is {seq_id!r}, not a clip of {reader.path}; "
                                   f"give the release the samples were cut from (--release)")
        starts = [s for s, _ in sample_windows(int(reader.row(seq_id)["n_frames"]), TASK_SPECS[task])]
        if start not in starts:
            raise PredictionsError(f"{path}: field 'start' [{i}] is {start} for clip {seq_id!r}; its {task} "
                                   f"samples start at {starts}")
