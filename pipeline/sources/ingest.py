"""The ingest step shared by all sources: read one item, turn sequences into contract rows."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.sources import get_adapter
from pipeline.sources.base import (
    BODY_OBJECT_ARRAYS,
    BodyModels,
    NativeSequence,
    SourceError,
    check_frames,
    pad_betas,
)
from pipeline.sources.common import read_json
from schemas.shards import OBJECT_SCALE


@dataclass(frozen=True)
class ReadTask:
    """One input item to read (picklable, so a worker process can run it)."""

    source: str
    root: str
    item: str
    body_models_root: str
    options: tuple[tuple[str, Any], ...] = ()
    layout: str = "native"  # sources.<name>.format


FIXTURE_OPTIONS = "SYNTHETIC_OPTIONS.json"


def fixture_options(root: str | Path) -> dict[str, Any]:
    """The reading options a SYNTHETIC fixture root declares for itself
    (``<root>/SYNTHETIC_OPTIONS.json``: ``{"options": {...}}``), for conventions a fixture
    writer chose where the release has none (CHAIRS: the bodies' gender, flat hands). A real
    release has no such file; ``sources.<name>.options`` in params override these."""
    path = Path(root) / FIXTURE_OPTIONS
    if not path.is_file():
        return {}
    data = read_json(path, 'a JSON file {"options": {...}}')
    options = data.get("options") if isinstance(data, dict) else None
    if not isinstance(options, dict):
        raise SourceError(path, "options", "an object of reading options", type(options).__name__)
    return options


def read_item(task: ReadTask) -> list[NativeSequence]:
    adapter = get_adapter(task.source, dict(task.options), task.layout)
    seqs = adapter.read(Path(task.root), task.item, BodyModels(task.body_models_root))
    for seq in seqs:
        check_sequence(seq)
    return seqs


def symlinked_twice(root: Path, items: list[str]) -> dict[str, str]:
    """Items that reach the same file as another item through a symlinked folder (e.g. a
    subject folder linked under a second name): ``{item: the item read instead}``.

    Items are compared by their resolved path (and ``#key`` part); of a group the one
    reached without a symlink is kept, else the first in sorted order.
    """
    root = Path(root)
    base = root.resolve()
    groups: dict[tuple[Path, str], list[str]] = {}
    for item in items:
        file, _, key = item.partition("#")
        groups.setdefault(((root / file).resolve(), key), []).append(item)
    out: dict[str, str] = {}
    for (real, _), same in groups.items():
        if len(same) > 1:
            direct = [i for i in same if base / i.partition("#")[0] == real]
            kept = (direct or sorted(same))[0]
            out.update({i: kept for i in same if i != kept})
    return out


def check_sequence(seq: NativeSequence) -> None:
    """The checks every adapter's output must pass, whatever the source."""
    check_frames(seq.file, "n_frames", seq.n_frames)
    for name in BODY_OBJECT_ARRAYS:
        if name not in seq.frames:
            raise SourceError(seq.file, name, "present in the adapter output", "missing")
        value = seq.frames[name]
        if value.shape[0] != seq.n_frames:
            raise SourceError(seq.file, name, f"{seq.n_frames} frames", value.shape[0])
        if not np.all(np.isfinite(value)):
            raise SourceError(seq.file, name, "finite values", "NaN/Inf")
    scale = seq.frames.get(OBJECT_SCALE)
    if scale is not None and (np.shape(scale) != (seq.n_frames,) or not np.all(np.isfinite(scale))
                              or np.any(np.asarray(scale) <= 0)):
        raise SourceError(seq.file, OBJECT_SCALE, f"({seq.n_frames},) positive scales", np.shape(scale))
    if seq.frame_times is not None and np.any(np.diff(seq.frame_times) <= 0):
        raise SourceError(seq.file, "frame_times", "strictly increasing times")


def to_contract(source: str, seq: NativeSequence, item: str, world_to_yup: np.ndarray
                ) -> tuple[dict[str, Any], dict, dict]:
    """(index row, frame arrays, statics) of one sequence for the `StageWriter`.

    The row keeps the rotation from the sequence's frame to y-up: the adapter's fixed one,
    or the sequence's own where the source calibrates per capture (``extra['world_to_yup']``).
    """
    n = seq.n_frames
    times = seq.frame_times if seq.frame_times is not None else np.arange(n) / seq.fps
    row = dict(
        seq_id=f"{source}/{seq.name}", source=source, subject=seq.subject, object=seq.object,
        gender=seq.gender, body_model=seq.body_model, fps=float(seq.fps), n_frames=n,
        num_betas=int(seq.betas.shape[-1]), item=item, file=seq.file, text=list(seq.text),
        source_action=seq.action, origin="mocap",
        # the camera set-up the sequence was filmed from ('' = its own); align fits one
        # ground plane per set-up
        setup=str(seq.extra.get("setup", "")),
        # seconds from the start of the native recording to this sequence's first frame
        time_origin=float(times[0] if seq.frame_times is not None else seq.extra.get("start_time", 0.0)),
        world_to_yup=np.asarray(seq.extra.get("world_to_yup", world_to_yup), dtype=float).reshape(9).tolist(),
        # True where the source's own calibration levels the sequence (CHAIRS metas.json):
        # align fits no ground tilt to it
        levelled=bool(seq.extra.get("levelled", False)),
    )
    frames = {k: np.asarray(seq.frames[k], dtype=np.float32) for k in BODY_OBJECT_ARRAYS}
    frames[OBJECT_SCALE] = np.asarray(seq.frames.get(OBJECT_SCALE, np.ones(n)), dtype=np.float32)
    # how far the object's size strays from its template's (0 where the source has one size)
    row["object_scale_spread"] = float(np.abs(frames[OBJECT_SCALE].astype(np.float64) - 1.0).max())
    frames["time"] = np.asarray(times - times[0], dtype=np.float32)
    statics = {"betas": pad_betas(np.asarray(seq.betas, dtype=np.float64)).astype(np.float32)}
    return row, frames, statics
