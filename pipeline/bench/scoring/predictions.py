"""The predictions file: what a model generated for the test split of one task, so that
`pipeline.bench.scoring.score` scores any model, ours or an outside one, the same way.

One ``.npz`` per task run (``np.load`` reads it, no pickles), format 1:

- ``format`` () int: 1; ``task`` () str: t2i, a2i, o2h, h2o or p2f;
- ``seq_id`` (N,) str and ``start`` (N,) int: the sample, a clip of the task's test split
  (index column ``split_<task>``) and its first frame, as the task's dataset cuts them
  (`pipeline.bench.data.tasks.sample_windows`); every sample of the split exactly once;
- one (N, L, D) float array per group the task predicts (`PREDICTED`): ``human`` the 77
  markers (L, 231), ``object`` its 6D rotation and translation (L, 9), in metres, not
  normalised, in the sample's frame (its first frame canonicalised:
  `pipeline.bench.data.frames`), L the task's sample length; frames past a clip's end
  are ignored (write zeros); for p2f the 10 past frames are ignored too;
- ``text`` (N,) str, optional (t2i, a2i): the text each sample was generated from
  (default: the dataset's text of the sample).
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.release.files import write_npz

PREDICTIONS_FORMAT = 1
# the groups of the representation a task generates; the others are its condition
PREDICTED: dict[str, tuple[str, ...]] = {
    "t2i": ("human", "object"),
    "a2i": ("human", "object"),
    "o2h": ("human",),
    "h2o": ("object",),
    "p2f": ("human", "object"),
}
FIELDS = ("format", "task", "seq_id", "start", "text")


class PredictionsError(ValueError):
    """A predictions file that is missing, unreadable or does not fit the task's test split."""


@dataclass(frozen=True)
class Predictions:
    """Samples (seq_id (N,), start (N,) int64) and group -> (N, L, D) float32 values."""

    task: str
    seq_id: tuple[str, ...]
    start: np.ndarray
    groups: dict[str, np.ndarray]
    text: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Layout:
    """What a predictions file of a task must hold: L, group -> D, the (seq_id, start) samples."""

    task: str
    length: int
    widths: dict[str, int]
    samples: tuple[tuple[str, int], ...]


def layout_of(dataset) -> Layout:
    """The `Layout` of a task dataset (`pipeline.bench.data.datasets.TaskDataset`) of the test split."""
    groups, _, _, _ = dataset.raw_sample(0)
    samples = tuple((dataset.clips[c]["seq_id"], int(s)) for c, s, _ in dataset.samples)
    return Layout(dataset.task, dataset.spec.length, {g: int(groups[g].shape[1]) for g in PREDICTED[dataset.task]},
                  samples)


def write_predictions(path: str | os.PathLike, predictions: Predictions) -> None:
    """Write ``predictions`` as a format-1 file (module docstring); same arrays, same bytes."""
    arrays = {"format": np.int64(PREDICTIONS_FORMAT), "task": np.str_(predictions.task),
              "seq_id": np.asarray(predictions.seq_id, dtype=str),
              "start": np.asarray(predictions.start, dtype=np.int64),
              **{g: np.asarray(v, dtype=np.float32) for g, v in predictions.groups.items()}}
    if predictions.text is not None:
        arrays["text"] = np.asarray(predictions.text, dtype=str)
    write_npz(path, arrays)


def load_arrays(path: str | os.PathLike, fields: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The arrays of a predictions file (only ``fields`` where given, those it has), unchecked;
    PredictionsError where there is no file or it is no .npz."""
    path = Path(path)
    if not path.is_file():
        raise PredictionsError(f"{path}: no predictions file here; write one with `interact sample` or "
                               f"pipeline.bench.scoring.write_predictions (format {PREDICTIONS_FORMAT})")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files if fields is None or k in fields}
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise PredictionsError(f"{path}: cannot read it as an .npz predictions file ({err})") from None


def read_predictions(path: str | os.PathLike, layout: Layout) -> Predictions:
    """Read a predictions file and check it against ``layout``: fields, dtypes, shapes, and
    that its samples are those of the test split, each once. Raises PredictionsError
    naming the file, the field and what was expected."""
    path = Path(path)
    arrays = load_arrays(path)
    where = lambda field: f"{path}: field {field!r}"  # noqa: E731
    groups = PREDICTED[layout.task]
    missing = [f for f in ("format", "task", "seq_id", "start", *groups) if f not in arrays]
    if missing:
        raise PredictionsError(f"{where(missing[0])} is missing; a {layout.task} predictions file holds "
                               f"{['format', 'task', 'seq_id', 'start', *groups]} (and optionally 'text')")
    unknown = sorted(set(arrays) - {*FIELDS, *groups})
    if unknown:
        raise PredictionsError(f"{where(unknown[0])} is not part of the format; task {layout.task!r} predicts "
                               f"groups {list(groups)}, the others are its condition")
    if arrays["format"].shape != () or int(arrays["format"]) != PREDICTIONS_FORMAT:
        raise PredictionsError(f"{where('format')} is {arrays['format'].tolist()!r}; expected {PREDICTIONS_FORMAT}")
    if str(arrays["task"]) != layout.task:
        raise PredictionsError(f"{where('task')} is {str(arrays['task'])!r}; expected {layout.task!r}")
    seq_id, start = arrays["seq_id"], arrays["start"]
    n = len(layout.samples)
    if seq_id.dtype.kind != "U" or seq_id.shape != (n,):
        raise PredictionsError(f"{where('seq_id')} has dtype {seq_id.dtype} shape {seq_id.shape}; expected str "
                               f"({n},), one per sample of the {layout.task} test split")
    if start.dtype.kind not in "iu" or start.shape != (n,):
        raise PredictionsError(f"{where('start')} has dtype {start.dtype} shape {start.shape}; expected int ({n},)")
    _check_samples(path, layout, seq_id.tolist(), start.tolist())
    values = {}
    for g in groups:
        x, shape = arrays[g], (n, layout.length, layout.widths[g])
        if x.dtype.kind != "f" or x.shape != shape:
            raise PredictionsError(f"{where(g)} has dtype {x.dtype} shape {x.shape}; expected float32 {shape} "
                                   f"(samples, frames, features)")
        if not np.isfinite(x).all():
            raise PredictionsError(f"{where(g)} holds NaN or infinite values; expected finite values (zeros in "
                                   f"frames past a clip's end)")
        values[g] = x.astype(np.float32, copy=False)
    text = arrays.get("text")
    if text is not None and (text.dtype.kind != "U" or text.shape != (n,)):
        raise PredictionsError(f"{where('text')} has dtype {text.dtype} shape {text.shape}; expected str ({n},)")
    return Predictions(layout.task, tuple(seq_id.tolist()), start.astype(np.int64), values,
                       None if text is None else tuple(text.tolist()))


def _check_samples(path: Path, layout: Layout, seq_id: Sequence[str], start: Sequence[int]) -> None:
    expected = set(layout.samples)
    starts: dict[str, list[int]] = {}
    for s, f in layout.samples:
        starts.setdefault(s, []).append(f)
    seen = set()
    for i, key in enumerate(zip(seq_id, (int(s) for s in start), strict=True)):
        if key[0] not in starts:
            raise PredictionsError(f"{path}: field 'seq_id' [{i}] is {key[0]!r}, not a clip of the "
                                   f"{layout.task} test split; expected one of {sorted(starts)[:5]}...")
        if key not in expected:
            raise PredictionsError(f"{path}: field 'start' [{i}] is {key[1]} for clip {key[0]!r}; its "
                                   f"{layout.task} samples start at {starts[key[0]]}")
        if key in seen:
            raise PredictionsError(f"{path}: fields 'seq_id', 'start' [{i}]: sample {key} given twice; "
                                   f"expected each sample once")
        seen.add(key)
