"""What a task dataset takes from a release folder (``data/release/<name>``), read once.

Only released shards are read: the index, the clips' canonical frames (statics), the
objects' BPS codes and the manifest. Frame windows are read later, per process, through
the store's window reader (`pipeline.store.StageReader.frames`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from pipeline.release.counts import SPLITS
from pipeline.store import StageReader
from pipeline.store.output import MANIFEST
from pipeline.store.stage import OBJECTS
from pipeline.store.tables import check_version
from schemas.release import split_column
from schemas.shards import SCHEMA_KEY
from schemas.split import TASKS

COLUMNS = ("seq_id", "n_frames", "object", "object_name", "text", "action")
CANONICAL = ("canonical_rotation", "canonical_translation")


@dataclass(frozen=True)
class ReleaseView:
    folder: Path
    rows: list[dict[str, Any]]  # the clips of the split, with COLUMNS
    canonical: list[tuple[np.ndarray, np.ndarray]]  # per row: world -> clip canonical frame (R (3,3), t (3,))
    bps: dict[str, np.ndarray]  # object key -> BPS code (B,3) of the objects in ``rows``
    actions: tuple[str, ...]  # the release's action labels, sorted
    std_floor: float
    arrays: tuple[str, ...]  # the release's frame arrays
    marker_sets: dict[str, str]  # body family -> the marker set of its markers (the manifest's)


def open_release(folder: str | Path, task: str, split: str) -> ReleaseView:
    """The clips of ``split`` for ``task`` (index column ``split_<task>``) of a release folder.

    Raises FileNotFoundError for a missing folder and ValueError for a folder that is no
    release, an unknown task or split, or an empty split, each naming folder, task and split.
    """
    folder = Path(folder)
    where = f"{folder} (task {task!r}, split {split!r})"
    if task not in TASKS or split not in SPLITS:
        raise ValueError(f"{where}: expected a task in {TASKS} and a split in {SPLITS}")
    if not folder.is_dir():
        raise FileNotFoundError(f"{where}: no release folder here; build it with `dvc repro release`, "
                                f"or give data/release/<InterAct|InterAct-X>")
    try:
        stage = json.loads((folder / MANIFEST).read_text()).get("stage")
    except (OSError, ValueError, AttributeError) as err:
        raise ValueError(f"{where}: cannot read {MANIFEST} ({err}); expected a release folder") from None
    if stage != "release":
        raise ValueError(f"{where}: {MANIFEST} names stage {stage!r}; the benchmark reads released shards only "
                         f"(data/release/<name>)")
    reader = StageReader(folder)
    manifest = reader.manifest()
    column = split_column(task)
    index = reader.index
    rows_all = index.select([*COLUMNS, column]).to_pylist()
    keep = [i for i, r in enumerate(rows_all) if r[column] == split]
    if not keep:
        counts = {s: sum(r[column] == s for r in rows_all) for s in SPLITS}
        raise ValueError(f"{where}: the split is empty (column {column!r} of {len(rows_all)} clips: {counts}); "
                         f"expected at least one clip")
    statics = reader.statics()
    missing = [n for n in CANONICAL if n not in statics]
    if missing:
        raise ValueError(f"{where}: statics.zarr lacks {missing}; expected each clip's canonical frame "
                         f"(written by the markers stage)")
    R, t = (np.asarray(statics[n][...], dtype=np.float64) for n in CANONICAL)
    rows = [{k: rows_all[i][k] for k in COLUMNS} for i in keep]
    return ReleaseView(folder, rows, [(R[i], t[i]) for i in keep], _bps(folder, {r["object"] for r in rows}, where),
                       tuple(sorted(manifest.actions)), float(manifest.std_floor), tuple(reader.array_names),
                       dict(manifest.marker_sets))


def _bps(folder: Path, objects: set[str], where: str) -> dict[str, np.ndarray]:
    group = zarr.open_group(folder / OBJECTS, mode="r")
    check_version(group.attrs.get(SCHEMA_KEY), folder / OBJECTS)
    out = {}
    for name in sorted(objects):
        if name not in group or "bps" not in group[name]:
            raise ValueError(f"{where}: objects.zarr has no 'bps' for object {name!r}; expected the object "
                             f"assets of the markers stage")
        out[name] = np.asarray(group[name]["bps"][...], dtype=np.float32)
    return out
