"""One stage's output folder per the data contract: write it atomically, read it lazily.

``data/<stage>/<source>/`` = sequences.parquet + frames.zarr + statics.zarr + objects.zarr
+ rejects.parquet + manifest.json (see ``schemas/shards.py``).
"""

from __future__ import annotations

import json
import os
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import zarr
from pydantic import ValidationError
from zarr.codecs import Crc32cCodec, ZstdCodec

from pipeline.store.arrays import (
    CHUNK_FRAMES,
    SHARD_FRAMES,
    ZSTD_LEVEL,
    WindowReader,
    append_frames,
    create_frame_array,
)
from pipeline.store.atomic import atomic_dir
from pipeline.store.errors import InputSourceError, NothingWritten, ShardIntegrityError
from pipeline.store.output import MANIFEST, check_output_dir
from pipeline.store.tables import (
    REJECT_SCHEMA,
    SchemaVersionError,
    check_version,
    read_table,
    write_table,
)
from schemas.release import RELEASE_SCHEMA_VERSION, ReleaseManifest
from schemas.shards import (
    FRAME_ARRAYS,
    REQUIRED_COLUMNS,
    SCHEMA_KEY,
    SCHEMA_VERSION,
    ArrayInfo,
    SequenceRow,
    StageManifest,
    schema_major,
)

SEQUENCES = "sequences.parquet"
FRAMES = "frames.zarr"
STATICS = "statics.zarr"
OBJECTS = "objects.zarr"
REJECTS = "rejects.parquet"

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
    **{name: pa.string() for name in ("parent_id", "origin", "action", "action_origin", "source_action",
                                      "text_backend", "segment", "sequence", "official_name")},
}


class ContractError(ValueError):
    """Data handed to the writer that breaks the contract (names the sequence and field)."""


class StageWriter:
    """Collect a stage's sequences, then write the whole folder atomically on `commit`.

    Frame arrays are appended to Zarr as sequences arrive (buffered to whole shards, so
    memory stays at about one shard per array and the bytes do not depend on how the
    sequences were batched). Use as a context manager: an exception discards everything.

    The output folder is checked when the writer is made, before any work
    (`pipeline.store.output.check_output_dir`: ``inputs`` are the folders the stage reads,
    ``force`` allows replacing another stage's output). A stage that was given items
    (``n_input`` > 0) and rejected every one commits nothing and raises `NothingWritten`.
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
        inputs: Iterable[str | os.PathLike] = (),
        force: bool = False,
    ):
        self.out_dir = Path(out_dir)
        self.stage, self.source, self.synthetic = stage, source, synthetic
        self.chunk_frames, self.shard_frames = chunk_frames, shard_frames
        inputs = tuple(inputs)
        check_output_dir(self.out_dir, stage, source, inputs=inputs, force=force)
        self._ctx = atomic_dir(self.out_dir, stage=stage, source=source, inputs=inputs, force=force)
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
            try:
                if self.n_input and not self._rows:
                    raise NothingWritten(self.stage, self.source, str(self.out_dir), self.n_input,
                                         dict(self.reasons()))
                self._finish()
            except BaseException as err:  # discard the temporary folder, then raise
                self._ctx.__exit__(type(err), err, err.__traceback__)
                raise
        return self._ctx.__exit__(exc_type, exc, tb)

    @property
    def n_sequences(self) -> int:
        return len(self._rows)

    @property
    def n_rejected(self) -> int:
        return len(self._rejects)

    def reasons(self) -> Counter:
        """How often each reject reason was given."""
        return Counter(r["reason"] for r in self._rejects)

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
                             chunks=value.shape if value.ndim else (), fill_value=0,
                             compressors=(ZstdCodec(level=ZSTD_LEVEL), Crc32cCodec()),  # damage is an error
                             # an all-zero value (zero betas) is written too: a missing chunk is damage
                             config={"write_empty_chunks": True})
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
    """Lazy view of one stage output: index in memory, frames read per window on demand.

    Damage is a `ShardIntegrityError` naming shard, array and clip. Opening checks the index:
    every ``seq_id`` unique, frame ranges disjoint and inside every frame array. A shard's
    index (checksum, every chunk present and inside the file) is checked when the shard is
    first read, or for all shards at once by `check_shards`; each chunk's checksum when it is
    read. With ``source``, an output whose manifest names another source is refused
    (`InputSourceError`).
    """

    def __init__(self, path: str | os.PathLike, source: str | None = None):
        self.path = Path(path)
        if not self.path.is_dir():
            raise FileNotFoundError(f"{self.path}: no stage output here; run its stage first")
        if source is not None:
            self._check_source(source)
        self.index = read_table(self.path / SEQUENCES)
        frames = zarr.open_group(self.path / FRAMES, mode="r")
        check_version(frames.attrs.get(SCHEMA_KEY), self.path / FRAMES)
        self.synthetic = bool(frames.attrs.get("synthetic", False))
        self._array_names = sorted(_array_paths(frames))
        self._readers: dict[str, WindowReader] = {}
        ids = self.index.column("seq_id").to_pylist()
        self._start = self.index.column("frame_start").to_numpy()
        self._stop = self.index.column("frame_stop").to_numpy()
        self._row_of = _unique_rows(ids, str(self.path))
        self._ids = ids
        self._by_start = np.argsort(self._start, kind="stable")
        lengths = {n: _array_length(self.path / FRAMES / n) for n in self._array_names}
        check_frame_ranges(ids, self._start, self._stop, self.index.column("n_frames").to_numpy(), lengths,
                           str(self.path))

    def check_shards(self) -> None:
        """Check every shard index of every frame array now (a stage does before any work);
        the error names the clip whose rows are damaged. The arrays of statics.zarr and
        objects.zarr (one chunk each, small) are read whole: a missing chunk, a checksum
        or decompression failure names the array."""
        for name in self._array_names:
            reader = WindowReader(self.path / FRAMES / name, self._clip_at)
            try:
                reader.check()
            finally:
                reader.close()
        for folder in (STATICS, OBJECTS):
            group = zarr.open_group(self.path / folder, mode="r")
            for name in _array_paths(group):
                array = group[name]
                try:
                    if array.size and array.nchunks_initialized < array.nchunks:
                        raise ValueError("its chunk file is missing")
                    array[...]
                except Exception as err:  # what zarr's codecs raise on damaged bytes varies (RuntimeError, ValueError)
                    raise ShardIntegrityError(str(self.path), f"{folder}/{name}", None,
                                              f"unreadable ({type(err).__name__}: {err})") from None

    def _check_source(self, source: str) -> None:
        path = self.path / MANIFEST
        try:
            found = json.loads(path.read_text()).get("source")
        except (OSError, ValueError, AttributeError) as err:
            raise InputSourceError(f"{path}: cannot read the input's manifest ({err}); expected the output "
                                   f"of a stage for source {source!r}") from None
        if found != source:
            raise InputSourceError(f"{self.path}: its {MANIFEST} names source {found!r}, but the stage runs "
                                   f"for source {source!r}; give the {source} folder as input (--in), or "
                                   f"--source {found}")

    def _clip_at(self, row: int) -> str | None:
        """The seq_id whose frame range holds ``row`` (None between ranges)."""
        k = int(np.searchsorted(self._start[self._by_start], row, side="right")) - 1
        if k < 0:
            return None
        i = int(self._by_start[k])
        return self._ids[i] if row < self._stop[i] else None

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
        try:
            return {n: self._reader(n).read(lo + start, lo + stop) for n in (names or self._array_names)}
        except ShardIntegrityError as err:
            raise err.for_clip(seq_id) from None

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
        path = self.path / MANIFEST
        data = json.loads(path.read_text())
        model = ReleaseManifest if data.get("stage") == "release" else StageManifest
        if model is ReleaseManifest:
            found = str(data.get("release_schema_version"))
            if schema_major(found) != schema_major(RELEASE_SCHEMA_VERSION):
                raise SchemaVersionError(f"{path}: a release manifest of schema {found}; this toolkit reads "
                                         f"{RELEASE_SCHEMA_VERSION}. Rebuild it with `dvc repro release`.")
        try:
            return model.model_validate(data)
        except ValidationError as err:
            problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors())
            raise ValueError(f"{path}: not a valid {model.__name__} ({problems})") from None

    def _row_index(self, seq_id: str) -> int:
        try:
            return self._row_of[seq_id]
        except KeyError:
            raise KeyError(f"{self.path}: no sequence {seq_id!r}") from None

    def _reader(self, name: str) -> WindowReader:
        if name not in self._readers:
            if name not in self._array_names:
                raise KeyError(f"{self.path / FRAMES}: no frame array {name!r}; has {self._array_names}")
            self._readers[name] = WindowReader(self.path / FRAMES / name, self._clip_at)
        return self._readers[name]


def _unique_rows(ids: list[str], shard: str) -> dict[str, int]:
    """seq_id -> row of sequences.parquet; a seq_id given twice is refused by name."""
    row_of: dict[str, int] = {}
    for i, seq_id in enumerate(ids):
        if seq_id in row_of:
            raise ShardIntegrityError(shard, SEQUENCES, seq_id, f"seq_id appears in rows {row_of[seq_id]} and {i}; "
                                                                "every seq_id must be unique")
        row_of[seq_id] = i
    return row_of


def check_frame_ranges(ids: list[str], start: np.ndarray, stop: np.ndarray, n_frames: np.ndarray,
                       lengths: dict[str, int], shard: str) -> None:
    """Refuse frame ranges [frame_start, frame_stop) of sequences.parquet (one per row, (S,)
    each) that are not ranges, disagree with n_frames, run past a frame array (``lengths``:
    array name -> rows) or overlap another row's range."""
    start, stop, n_frames = (np.asarray(x, dtype=np.int64) for x in (start, stop, n_frames))

    def first(bad: np.ndarray) -> int | None:
        hits = np.flatnonzero(bad)
        return int(hits[0]) if hits.size else None

    if (i := first((start < 0) | (stop < start))) is not None:
        raise ShardIntegrityError(shard, SEQUENCES, ids[i], f"frame range [{start[i]}, {stop[i]}) is not a range "
                                                            "of rows (expected 0 <= frame_start <= frame_stop)")
    if (i := first(stop - start != n_frames)) is not None:
        raise ShardIntegrityError(shard, SEQUENCES, ids[i], f"frame range [{start[i]}, {stop[i]}) holds "
                                                            f"{stop[i] - start[i]} rows, but n_frames is {n_frames[i]}")
    for name, n in lengths.items():
        if (i := first(stop > n)) is not None:
            raise ShardIntegrityError(shard, f"{FRAMES}/{name}", ids[i],
                                      f"frame range [{start[i]}, {stop[i]}) runs past the array's {n} rows")
    order = np.argsort(start, kind="stable")
    order = order[stop[order] > start[order]]  # empty ranges overlap nothing
    if (k := first(start[order[1:]] < stop[order[:-1]])) is not None:
        prev, cur = int(order[k]), int(order[k + 1])
        raise ShardIntegrityError(
            shard, f"{FRAMES} (every frame array)", ids[cur],
            f"frame range [{start[cur]}, {stop[cur]}) overlaps clip {ids[prev]!r} "
            f"[{start[prev]}, {stop[prev]}) in sequences.parquet")


def _array_length(path: Path) -> int:
    return int(json.loads((path / "zarr.json").read_text())["shape"][0])


def _array_paths(group: zarr.Group, prefix: str = "") -> list[str]:
    out = [prefix + name for name, _ in group.arrays()]
    for name, sub in group.groups():
        out += _array_paths(sub, f"{prefix}{name}/")
    return out


def read_json(path: str | os.PathLike) -> Any:
    return json.loads(Path(path).read_text())
