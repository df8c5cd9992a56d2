"""One stage's output folder per the data contract: write it atomically, read it lazily.

``data/<stage>/<source>/`` = sequences.parquet + frames.zarr + statics.zarr + objects.zarr
+ rejects.parquet + manifest.json (see ``schemas/shards.py``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import zarr

from pipeline.store.arrays import (
    CHUNK_FRAMES,
    SHARD_FRAMES,
    WindowReader,
    append_frames,
    create_frame_array,
)
from pipeline.store.atomic import atomic_dir
from pipeline.store.tables import REJECT_SCHEMA, check_version, read_table, write_table
from schemas.release import ReleaseManifest
from schemas.shards import (
    FRAME_ARRAYS,
    REQUIRED_COLUMNS,
    SCHEMA_KEY,
    SCHEMA_VERSION,
    ArrayInfo,
    SequenceRow,
    StageManifest,
)

SEQUENCES = "sequences.parquet"
FRAMES = "frames.zarr"
STATICS = "statics.zarr"
OBJECTS = "objects.zarr"
REJECTS = "rejects.parquet"
MANIFEST = "manifest.json"

BASE_SCHEMA = pa.schema(
    [
        ("seq_id", pa.string()),
        ("source", pa.string()),
        ("subject", pa.string()),
        ("object", pa.string()),
        ("gender", pa.string()),
        ("body_model", pa.string()),
        ("fps", pa.float64()),
        ("n_frames", pa.int64()),
        ("frame_start", pa.int64()),
        ("frame_stop", pa.int64()),
    ]
)

# Types of the columns later stages add, where values alone cannot tell them (an offline
# build leaves `text_rephrased` empty in every row, which would infer as list<null>).
STAGE_COLUMN_TYPES: dict[str, pa.DataType] = {
    **{name: pa.list_(pa.string()) for name in ("text", "text_origin", "text_rephrased", "text_simplified")},
    **{name: pa.string() for name in ("parent_id", "origin", "action", "text_backend", "segment", "sequence")},
}


class ContractError(ValueError):
    """Data handed to the writer that breaks the contract (names the sequence and field)."""


class StageWriter:
    """Collect a stage's sequences, then write the whole folder atomically on `commit`.

    Frame arrays are appended to Zarr as sequences arrive (buffered to whole shards, so
    memory stays at about one shard per array and the bytes do not depend on how the
    sequences were batched). Use as a context manager: an exception discards everything.
    """

    def __init__(
        self,
        out_dir: str | os.PathLike,
        stage: str,
        source: str,
        *,
        synthetic: bool,
        chunk_frames: int = CHUNK_FRAMES,
        shard_frames: int = SHARD_FRAMES,
    ):
        self.out_dir = Path(out_dir)
        self.stage, self.source, self.synthetic = stage, source, synthetic
        self.chunk_frames, self.shard_frames = chunk_frames, shard_frames
        self._ctx = atomic_dir(self.out_dir)
        self._tmp: Path | None = None
        self._rows: list[dict[str, Any]] = []
        self._seq_ids: set[str] = set()
        self._frames: zarr.Group | None = None
        self._arrays: dict[str, zarr.Array] = {}
        self._buffers: dict[str, list[np.ndarray]] = {}
        self._buffered = 0
        self._n_frames = 0
        self._statics: dict[str, list[np.ndarray]] = {}
        self._static_keys: dict[str, np.ndarray] = {}
        self._objects: dict[str, dict[str, np.ndarray]] = {}
        self._object_attrs: dict[str, dict[str, Any]] = {}
        self._rejects: list[dict[str, str]] = []
        self._tables: dict[str, pa.Table] = {}
        self.n_input = 0

    def __enter__(self) -> StageWriter:
        self._tmp = self._ctx.__enter__()
        self._frames = zarr.open_group(self._tmp / FRAMES, mode="w", zarr_format=3)
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self._finish()
        return self._ctx.__exit__(exc_type, exc, tb)

    @property
    def n_sequences(self) -> int:
        return len(self._rows)

    @property
    def n_rejected(self) -> int:
        return len(self._rejects)

    # -- adding data -------------------------------------------------------------------
    def add_table(self, filename: str, table: pa.Table) -> None:
        """A stage-specific Parquet table written beside the shards in the same atomic commit
        (e.g. annotate's ``texts.parquet``)."""
        reserved = {SEQUENCES, REJECTS, FRAMES, STATICS, OBJECTS, MANIFEST}
        if filename in reserved or "/" in filename or not filename.endswith(".parquet"):
            raise ContractError(f"extra table {filename!r}: expected a new '<name>.parquet', not one of {sorted(reserved)}")
        self._tables[filename] = table

    def add_sequence(
        self,
        row: dict[str, Any],
        frames: dict[str, np.ndarray],
        statics: dict[str, np.ndarray] | None = None,
    ) -> None:
        """Append one sequence: its index row (without frame_start/stop) and frame arrays.

        ``frames`` maps contract names ('body/transl', ...) to arrays (n_frames, ...); every
        sequence of a stage has the same names and trailing shapes. ``statics`` holds the
        per-sequence constants (betas, ...), stacked in row order in statics.zarr.
        """
        seq_id = row.get("seq_id", "<no seq_id>")
        if seq_id in self._seq_ids:
            raise ContractError(f"sequence {seq_id!r}: seq_id already written in this stage")
        n = int(row["n_frames"])
        for name, value in frames.items():
            want = FRAME_ARRAYS.get(name)
            if want is not None and tuple(np.shape(value)[1:]) != want:
                raise ContractError(
                    f"sequence {seq_id!r}: field '{name}' has shape {np.shape(value)}, "
                    f"expected (n_frames, {', '.join(map(str, want))})"
                )
        if not self._arrays:
            for name, value in sorted(frames.items()):
                self._arrays[name] = create_frame_array(
                    self._frames, name, tuple(np.shape(value)[1:]),
                    chunk_frames=self.chunk_frames, shard_frames=self.shard_frames,
                )
                self._buffers[name] = []
        if set(frames) != set(self._arrays):
            raise ContractError(
                f"sequence {seq_id!r}: frame arrays {sorted(frames)} differ from the stage's "
                f"{sorted(self._arrays)}"
            )
        for name, value in frames.items():
            value = np.asarray(value)
            expected = (n, *self._arrays[name].shape[1:])
            if value.shape != expected:
                raise ContractError(
                    f"sequence {seq_id!r}: field '{name}' has shape {value.shape}, expected {expected}"
                )
            if not np.all(np.isfinite(value)):
                raise ContractError(f"sequence {seq_id!r}: field '{name}' holds NaN or Inf")
        full = {**row, "frame_start": self._n_frames, "frame_stop": self._n_frames + n}
        SequenceRow.model_validate(full)
        for name, value in (statics or {}).items():
            self._statics.setdefault(name, [])
            if len(self._statics[name]) != len(self._rows):
                raise ContractError(f"sequence {seq_id!r}: static '{name}' missing for earlier sequences")
            self._statics[name].append(np.asarray(value))
        self._rows.append(full)
        self._seq_ids.add(seq_id)
        for name, value in frames.items():
            self._buffers[name].append(np.asarray(value, dtype=self._arrays[name].dtype))
        self._n_frames += n
        self._buffered += n
        if self._buffered >= self.shard_frames:
            self._flush(final=False)

    def add_static(self, key: str, value: np.ndarray) -> None:
        """A constant not tied to one sequence, e.g. ``v_template/<subject>``."""
        self._static_keys[key] = np.asarray(value)

    def add_object(self, name: str, arrays: dict[str, np.ndarray], attrs: dict | None = None) -> None:
        """One object's template arrays (``vertices``, ``faces``, later assets)."""
        self._objects[name] = {k: np.asarray(v) for k, v in arrays.items()}
        self._object_attrs[name] = dict(attrs or {})

    def reject(self, item: str, reason: str, *, file: str = "", field: str = "") -> None:
        self._rejects.append({"stage": self.stage, "item": item, "reason": reason,
                              "file": str(file), "field": field})

    # -- writing -----------------------------------------------------------------------
    def _flush(self, final: bool) -> None:
        if not self._buffered:
            return
        take = self._buffered if final else (self._buffered // self.shard_frames) * self.shard_frames
        for name, parts in self._buffers.items():
            stacked = np.concatenate(parts, axis=0)
            append_frames(self._arrays[name], stacked[:take])
            self._buffers[name] = [stacked[take:]] if take < len(stacked) else []
        self._buffered -= take

    def _finish(self) -> None:
        self._flush(final=True)
        tmp = self._tmp
        attrs = {SCHEMA_KEY: SCHEMA_VERSION, "stage": self.stage, "source": self.source,
                 "synthetic": self.synthetic}
        self._frames.attrs.update(attrs)
        write_table(_rows_table(self._rows), tmp / SEQUENCES)
        statics = zarr.open_group(tmp / STATICS, mode="w", zarr_format=3)
        statics.attrs.update({**attrs, "seq_ids": [r["seq_id"] for r in self._rows]})
        for name, values in sorted(self._statics.items()):
            if len(values) != len(self._rows):
                raise ContractError(f"static '{name}' given for {len(values)} of {len(self._rows)} sequences")
            _write_whole(statics, name, np.stack(values))
        for key, value in sorted(self._static_keys.items()):
            _write_whole(statics, key, value)
        objects = zarr.open_group(tmp / OBJECTS, mode="w", zarr_format=3)
        objects.attrs.update(attrs)
        for name in sorted(self._objects):
            group = objects.create_group(name)
            group.attrs.update(self._object_attrs[name])
            for key, value in sorted(self._objects[name].items()):
                _write_whole(group, key, value)
        write_table(pa.Table.from_pylist(self._rejects, schema=REJECT_SCHEMA), tmp / REJECTS)
        for filename, table in sorted(self._tables.items()):
            write_table(table, tmp / filename)
        manifest = StageManifest(
            stage=self.stage, source=self.source, n_input=self.n_input,
            n_sequences=len(self._rows), n_rejected=len(self._rejects), n_frames=self._n_frames,
            frame_arrays={k: ArrayInfo(shape=list(a.shape), dtype=str(a.dtype))
                          for k, a in sorted(self._arrays.items())},
            objects=sorted(self._objects), synthetic=self.synthetic,
        )
        (tmp / MANIFEST).write_text(manifest.model_dump_json(indent=2) + "\n")


def _write_whole(group: zarr.Group, name: str, value: np.ndarray) -> None:
    arr = group.create_array(name, shape=value.shape, dtype=value.dtype,
                             chunks=value.shape if value.ndim else (), fill_value=0)
    if value.size:
        arr[...] = value


def _rows_table(rows: list[dict[str, Any]]) -> pa.Table:
    if not rows:
        return BASE_SCHEMA.empty_table()
    extra = sorted({k for r in rows for k in r} - set(REQUIRED_COLUMNS))
    columns = {f.name: pa.array([r[f.name] for r in rows], type=f.type) for f in BASE_SCHEMA}
    for name in extra:
        columns[name] = pa.array([r.get(name) for r in rows], type=STAGE_COLUMN_TYPES.get(name))
    return pa.table(columns)


class StageReader:
    """Lazy view of one stage output: index in memory, frames read per window on demand."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if not self.path.is_dir():
            raise FileNotFoundError(f"{self.path}: no stage output here; run its stage first")
        self.index = read_table(self.path / SEQUENCES)
        frames = zarr.open_group(self.path / FRAMES, mode="r")
        check_version(frames.attrs.get(SCHEMA_KEY), self.path / FRAMES)
        self.synthetic = bool(frames.attrs.get("synthetic", False))
        self._array_names = sorted(_array_paths(frames))
        self._readers: dict[str, WindowReader] = {}
        ids = self.index.column("seq_id").to_pylist()
        self._row_of = {s: i for i, s in enumerate(ids)}
        self._start = self.index.column("frame_start").to_numpy()
        self._stop = self.index.column("frame_stop").to_numpy()

    @property
    def seq_ids(self) -> list[str]:
        return list(self._row_of)

    @property
    def array_names(self) -> list[str]:
        return list(self._array_names)

    def row(self, seq_id: str) -> dict[str, Any]:
        return self.index.slice(self._row_index(seq_id), 1).to_pylist()[0]

    def frames(
        self,
        seq_id: str,
        names: list[str] | None = None,
        start: int = 0,
        stop: int | None = None,
    ) -> dict[str, np.ndarray]:
        """Frames [start, stop) of one sequence (all of it by default), per array name."""
        i = self._row_index(seq_id)
        lo, hi = int(self._start[i]), int(self._stop[i])
        stop = hi - lo if stop is None else stop
        if not 0 <= start <= stop <= hi - lo:
            raise IndexError(f"{seq_id}: window [{start}, {stop}) outside its {hi - lo} frames")
        return {n: self._reader(n).read(lo + start, lo + stop) for n in (names or self._array_names)}

    def statics(self) -> zarr.Group:
        group = zarr.open_group(self.path / STATICS, mode="r")
        check_version(group.attrs.get(SCHEMA_KEY), self.path / STATICS)
        return group

    def static(self, seq_id: str, name: str) -> np.ndarray:
        return np.asarray(self.statics()[name][self._row_index(seq_id)])

    def objects(self) -> dict[str, dict[str, np.ndarray]]:
        group = zarr.open_group(self.path / OBJECTS, mode="r")
        check_version(group.attrs.get(SCHEMA_KEY), self.path / OBJECTS)
        return {name: {k: np.asarray(a[...]) for k, a in g.arrays()} for name, g in group.groups()}

    def rejects(self) -> pa.Table:
        return read_table(self.path / REJECTS)

    def manifest(self) -> StageManifest:
        """The stage manifest; a release folder's is the richer `ReleaseManifest`."""
        data = json.loads((self.path / MANIFEST).read_text())
        model = ReleaseManifest if data.get("stage") == "release" else StageManifest
        return model.model_validate(data)

    def _row_index(self, seq_id: str) -> int:
        try:
            return self._row_of[seq_id]
        except KeyError:
            raise KeyError(f"{self.path}: no sequence {seq_id!r}") from None

    def _reader(self, name: str) -> WindowReader:
        if name not in self._readers:
            if name not in self._array_names:
                raise KeyError(f"{self.path / FRAMES}: no frame array {name!r}; has {self._array_names}")
            self._readers[name] = WindowReader(self.path / FRAMES / name)
        return self._readers[name]


def _array_paths(group: zarr.Group, prefix: str = "") -> list[str]:
    out = [prefix + name for name, _ in group.arrays()]
    for name, sub in group.groups():
        out += _array_paths(sub, f"{prefix}{name}/")
    return out


def read_json(path: str | os.PathLike) -> Any:
    return json.loads(Path(path).read_text())
