"""Frame arrays in Zarr v3: sharded, zstd, crc32c per chunk, frame axis first.

Writing goes through the ``zarr`` package. Reading a window goes through `WindowReader`,
which reads the shard index and only the inner chunks a window overlaps, straight from
the shard files (the layout is the Zarr v3 sharding spec; `WindowReader` checks that an
array has exactly the codecs written here and falls back to ``zarr`` otherwise). The
fast path exists because the generic ``zarr`` read costs milliseconds per call, which
would starve a training loop that draws thousands of random windows per second.

Damage is an error, never data (`ShardIntegrityError`): each inner chunk carries a crc32c
checksum (the Zarr v3 ``crc32c`` codec after zstd) and so does each shard index (the
sharding codec's index codecs). Every chunk inside the array's extent is written, zeros
included (``write_empty_chunks``), so a chunk or shard file missing from such an array is
damage, not fill. Arrays written before the checksums (inner codecs ``bytes, zstd``) are
still read, with missing chunks as fill as zarr reads them.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import google_crc32c
import numpy as np
import zarr
import zstandard
from zarr.codecs import Crc32cCodec, ZstdCodec

from pipeline.store.errors import ShardIntegrityError

CHUNK_FRAMES = 128
SHARD_FRAMES = 128 * 512
ZSTD_LEVEL = 3
_MISSING = np.uint64(2**64 - 1)
_CRC = 4  # bytes of a crc32c checksum, little-endian, after the data it covers


def create_frame_array(
    group: zarr.Group,
    name: str,
    trailing: tuple[int, ...],
    dtype: str = "float32",
    chunk_frames: int = CHUNK_FRAMES,
    shard_frames: int = SHARD_FRAMES,
) -> zarr.Array:
    """An empty (0, *trailing) array that `append_frames` grows shard by shard."""
    if shard_frames % chunk_frames:
        raise ValueError(f"shard_frames={shard_frames} must be a multiple of chunk_frames={chunk_frames}")
    return group.create_array(
        name,
        shape=(0, *trailing),
        chunks=(chunk_frames, *trailing),
        shards=(shard_frames, *trailing),
        dtype=dtype,
        compressors=(ZstdCodec(level=ZSTD_LEVEL), Crc32cCodec()),
        fill_value=0,
        config={"write_empty_chunks": True},
    )


def append_frames(array: zarr.Array, values: np.ndarray) -> None:
    """Append rows (n, *trailing) at the end of ``array``."""
    start = array.shape[0]
    array.resize((start + values.shape[0], *array.shape[1:]))
    array[start:] = values


class WindowReader:
    """Read rows [start, stop) of one frame array, touching only the chunks they overlap.

    ``clip_of`` maps a row to the clip (seq_id) it belongs to, so that an error names the
    clip being read. `check` reads every shard index up front.
    """

    def __init__(self, path: str | os.PathLike, clip_of: Callable[[int], str | None] | None = None):
        self.path = Path(path)
        self._clip_of = clip_of
        parts = self.path.parts
        at = max((i for i, p in enumerate(parts) if p.endswith(".zarr")), default=len(parts) - 1)
        self._shard_dir, self._array = str(Path(*parts[:at]) if at else "."), "/".join(parts[at:])
        meta = json.loads((self.path / "zarr.json").read_text())
        self.shape = tuple(meta["shape"])
        self.dtype = np.dtype(meta["data_type"])
        self.fill_value = meta["fill_value"]
        layout = _our_layout(meta)
        self._fast = layout is not None
        self.chunks_read = 0  # inner chunks decoded, for tests and benchmarks
        if self._fast:
            self._checksums = layout == "checksummed"  # also: every chunk in the extent is written
            sharding = meta["codecs"][0]["configuration"]
            self.shard_frames = meta["chunk_grid"]["configuration"]["chunk_shape"][0]
            self.chunk_frames = sharding["chunk_shape"][0]
            self._chunk_shape = tuple(sharding["chunk_shape"])
            self._per_shard = self.shard_frames // self.chunk_frames
            self._n_chunks = -(-self.shape[0] // self.chunk_frames)
            self._zero_key = "/".join("0" for _ in self.shape[1:])
            self._fds: dict[int, int | None] = {}
            self._index: dict[int, np.ndarray | None] = {}
            self._entries: dict[int, list[tuple[int, int] | None] | None] = {}  # python ints: fast to index
            self._zstd = zstandard.ZstdDecompressor()
            self._chunk_nbytes = int(np.prod(self._chunk_shape)) * self.dtype.itemsize
            self._le_dtype = self.dtype.newbyteorder("<")
            self._index_nbytes = self._per_shard * 16 + _CRC  # (offset, nbytes) uint64 pairs + crc32c
        else:
            self._zarr = zarr.open_array(str(self.path), mode="r")

    def read(self, start: int, stop: int) -> np.ndarray:
        """Rows [start, stop) as a new array of shape (stop-start, *trailing)."""
        n = self.shape[0]
        if not 0 <= start <= stop <= n:
            raise IndexError(f"{self.path}: rows [{start}, {stop}) outside [0, {n})")
        if not self._fast:
            return np.asarray(self._zarr[start:stop])
        out = np.empty((stop - start, *self.shape[1:]), dtype=self.dtype)
        c = self.chunk_frames
        for chunk in range(start // c, (stop - 1) // c + 1 if stop > start else start // c):
            lo, hi = chunk * c, (chunk + 1) * c
            a, b = max(lo, start), min(hi, stop)
            data = self._chunk(chunk, a)
            out[a - start : b - start] = data[a - lo : b - lo]
        return out

    def check(self) -> None:
        """Read and check every shard index (checksum, chunks present and inside the file)."""
        if self._fast:
            for shard in range(-(-self._n_chunks // self._per_shard)):
                self._shard_index(shard, shard * self.shard_frames)

    def _damaged(self, row: int, problem: str) -> ShardIntegrityError:
        clip = self._clip_of(row) if self._clip_of else None
        return ShardIntegrityError(self._shard_dir, self._array, clip, problem)

    def _shard_file(self, shard: int) -> Path:
        key = self.path / "c" / str(shard)
        return key / self._zero_key if self._zero_key else key

    def _chunk(self, chunk: int, row: int) -> np.ndarray:
        shard, inner = divmod(chunk, self._per_shard)
        entries = self._entries.get(shard)
        if entries is None:
            self._shard_index(shard, row)
            entries = self._entries[shard]
        entry = entries[inner] if entries is not None else None
        if entry is None:
            return np.full(self._chunk_shape, self.fill_value, dtype=self.dtype)
        offset, nbytes = entry
        raw = os.pread(self._fds[shard], nbytes, offset)
        if len(raw) != nbytes:
            raise self._bad_chunk(row, chunk, shard, f"{len(raw)} of its {nbytes} bytes (truncated)")
        data = raw
        if self._checksums:
            data = memoryview(raw)[:-_CRC]
            if google_crc32c.value(data) != int.from_bytes(raw[-_CRC:], "little"):
                raise self._bad_chunk(row, chunk, shard, "crc32c checksum mismatch (bytes changed on disk)")
        try:
            decoded = self._zstd.decompress(data, max_output_size=self._chunk_nbytes)
        except zstandard.ZstdError as err:
            raise self._bad_chunk(row, chunk, shard, f"cannot be decompressed ({err})") from None
        if len(decoded) != self._chunk_nbytes:
            raise self._bad_chunk(row, chunk, shard, f"decodes to {len(decoded)} bytes, expected {self._chunk_nbytes}")
        self.chunks_read += 1
        return np.frombuffer(decoded, dtype=self._le_dtype).reshape(self._chunk_shape)

    def _bad_chunk(self, row: int, chunk: int, shard: int, problem: str) -> ShardIntegrityError:
        lo = chunk * self.chunk_frames
        name = self._shard_file(shard).relative_to(self.path)
        return self._damaged(row, f"chunk of rows [{lo}, {lo + self.chunk_frames}) in shard file {name}: {problem}")

    def _shard_index(self, shard: int, row: int) -> np.ndarray | None:
        if shard in self._index:
            return self._index[shard]
        key = self._shard_file(shard)
        name = key.relative_to(self.path)
        if not key.exists():
            if self._checksums:
                raise self._damaged(row, f"shard file {name} is missing (rows [{shard * self.shard_frames}, "
                                         f"{min((shard + 1) * self.shard_frames, self.shape[0])}) of the array)")
            self._fds[shard], self._index[shard], self._entries[shard] = None, None, None
            return None
        fd = os.open(key, os.O_RDONLY)
        try:
            index = self._read_index(fd, shard, row, name)
        except BaseException:
            os.close(fd)
            raise
        self._fds[shard], self._index[shard] = fd, index
        self._entries[shard] = [None if o == int(_MISSING) else (o, n) for o, n in index.tolist()]
        return index

    def _read_index(self, fd: int, shard: int, row: int, name: Path) -> np.ndarray:
        """The (offset, nbytes) pairs of a shard file, checked against its crc32c and its size."""
        size = os.fstat(fd).st_size
        if size < self._index_nbytes:
            raise self._damaged(row, f"shard file {name}: {size} bytes, shorter than its index (truncated)")
        raw = os.pread(fd, self._index_nbytes, size - self._index_nbytes)
        if google_crc32c.value(raw[:-_CRC]) != int.from_bytes(raw[-_CRC:], "little"):
            raise self._damaged(row, f"shard file {name}: index checksum mismatch (file truncated or changed)")
        index = np.frombuffer(raw[:-_CRC], dtype="<u8").reshape(-1, 2)
        first = shard * self._per_shard
        present = index[:, 0] != _MISSING
        limit = np.uint64(size - self._index_nbytes)
        outside = present & ((index[:, 0] > limit) | (index[:, 1] > limit - np.minimum(index[:, 0], limit)))
        if outside.any():
            inner = int(np.flatnonzero(outside)[0])
            lo = (first + inner) * self.chunk_frames
            raise self._damaged(lo, f"shard file {name}: chunk of rows [{lo}, {lo + self.chunk_frames}) lies past "
                                    f"the file's {int(limit)} data bytes (truncated)")
        if self._checksums:
            needed = min(self._per_shard, self._n_chunks - first)
            missing = np.flatnonzero(~present[:needed])
            if missing.size:
                lo = (first + int(missing[0])) * self.chunk_frames
                raise self._damaged(lo, f"shard file {name}: chunk of rows [{lo}, {lo + self.chunk_frames}) is "
                                        f"missing ({missing.size} of the {needed} chunks it should hold)")
        return index

    def close(self) -> None:
        if self._fast:
            for fd in self._fds.values():
                if fd is not None:
                    os.close(fd)
            self._fds.clear()
            self._index.clear()
            self._entries.clear()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _our_layout(meta: dict) -> str | None:
    """'checksummed' when the array is exactly what `create_frame_array` writes, 'legacy' for
    the same layout without chunk checksums (written before them), else None."""
    try:
        (codec,) = meta["codecs"]
        if codec["name"] != "sharding_indexed":
            return None
        conf = codec["configuration"]
        inner = [c["name"] for c in conf["codecs"]]
        index = [c["name"] for c in conf["index_codecs"]]
        endian = conf["codecs"][0]["configuration"]["endian"]
        chunk = conf["chunk_shape"]
        shard = meta["chunk_grid"]["configuration"]["chunk_shape"]
        ours = (
            endian == "little"
            and index == ["bytes", "crc32c"]
            and conf["index_location"] == "end"
            and meta["chunk_key_encoding"]["configuration"]["separator"] == "/"
            and list(chunk[1:]) == list(meta["shape"][1:])
            and list(shard[1:]) == list(meta["shape"][1:])
            and shard[0] % chunk[0] == 0
        )
    except (KeyError, ValueError, TypeError, IndexError):
        return None
    if not ours:
        return None
    return {("bytes", "zstd", "crc32c"): "checksummed", ("bytes", "zstd"): "legacy"}.get(tuple(inner))
