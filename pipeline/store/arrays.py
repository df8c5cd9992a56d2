"""Frame arrays in Zarr v3: sharded, zstd, frame axis first.

Writing goes through the ``zarr`` package. Reading a window goes through `WindowReader`,
which reads the shard index and only the inner chunks a window overlaps, straight from
the shard files (the layout is the Zarr v3 sharding spec; `WindowReader` checks that an
array has exactly the codecs written here and falls back to ``zarr`` otherwise). The
fast path exists because the generic ``zarr`` read costs milliseconds per call, which
would starve a training loop that draws thousands of random windows per second.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import zarr
import zstandard
from zarr.codecs import ZstdCodec

CHUNK_FRAMES = 128
SHARD_FRAMES = 128 * 512
ZSTD_LEVEL = 3
_MISSING = np.uint64(2**64 - 1)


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
        compressors=ZstdCodec(level=ZSTD_LEVEL),
        fill_value=0,
    )


def append_frames(array: zarr.Array, values: np.ndarray) -> None:
    """Append rows (n, *trailing) at the end of ``array``."""
    start = array.shape[0]
    array.resize((start + values.shape[0], *array.shape[1:]))
    array[start:] = values


class WindowReader:
    """Read rows [start, stop) of one frame array, touching only the chunks they overlap."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        meta = json.loads((self.path / "zarr.json").read_text())
        self.shape = tuple(meta["shape"])
        self.dtype = np.dtype(meta["data_type"])
        self.fill_value = meta["fill_value"]
        self._fast = _is_our_layout(meta)
        self.chunks_read = 0  # inner chunks decoded, for tests and benchmarks
        if self._fast:
            sharding = meta["codecs"][0]["configuration"]
            self.shard_frames = meta["chunk_grid"]["configuration"]["chunk_shape"][0]
            self.chunk_frames = sharding["chunk_shape"][0]
            self._chunk_shape = tuple(sharding["chunk_shape"])
            self._per_shard = self.shard_frames // self.chunk_frames
            self._zero_key = "/".join("0" for _ in self.shape[1:])
            self._fds: dict[int, int | None] = {}
            self._index: dict[int, np.ndarray | None] = {}
            self._zstd = zstandard.ZstdDecompressor()
            self._chunk_nbytes = int(np.prod(self._chunk_shape)) * self.dtype.itemsize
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
            data = self._chunk(chunk)
            a, b = max(lo, start), min(hi, stop)
            out[a - start : b - start] = data[a - lo : b - lo]
        return out

    def _chunk(self, chunk: int) -> np.ndarray:
        shard, inner = divmod(chunk, self._per_shard)
        index = self._shard_index(shard)
        if index is None or index[inner, 0] == _MISSING:
            return np.full(self._chunk_shape, self.fill_value, dtype=self.dtype)
        offset, nbytes = index[inner]
        raw = os.pread(self._fds[shard], int(nbytes), int(offset))
        self.chunks_read += 1
        return np.frombuffer(self._zstd.decompress(raw, max_output_size=self._chunk_nbytes), dtype=self.dtype.newbyteorder("<")).reshape(
            self._chunk_shape
        )

    def _shard_index(self, shard: int) -> np.ndarray | None:
        if shard not in self._index:
            key = self.path / "c" / str(shard)
            if self._zero_key:
                key = key / self._zero_key
            if not key.exists():
                self._fds[shard], self._index[shard] = None, None
            else:
                fd = os.open(key, os.O_RDONLY)
                size = os.fstat(fd).st_size
                nbytes = self._per_shard * 16 + 4  # (offset, nbytes) uint64 pairs + crc32c
                raw = os.pread(fd, nbytes, size - nbytes)
                self._fds[shard] = fd
                self._index[shard] = np.frombuffer(raw[:-4], dtype="<u8").reshape(-1, 2)
        return self._index[shard]

    def close(self) -> None:
        if self._fast:
            for fd in self._fds.values():
                if fd is not None:
                    os.close(fd)
            self._fds.clear()
            self._index.clear()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _is_our_layout(meta: dict) -> bool:
    """True when the array is exactly what `create_frame_array` writes."""
    try:
        (codec,) = meta["codecs"]
        if codec["name"] != "sharding_indexed":
            return False
        conf = codec["configuration"]
        inner = [c["name"] for c in conf["codecs"]]
        index = [c["name"] for c in conf["index_codecs"]]
        endian = conf["codecs"][0]["configuration"]["endian"]
        chunk = conf["chunk_shape"]
        shard = meta["chunk_grid"]["configuration"]["chunk_shape"]
        return (
            inner == ["bytes", "zstd"]
            and endian == "little"
            and index == ["bytes", "crc32c"]
            and conf["index_location"] == "end"
            and meta["chunk_key_encoding"]["configuration"]["separator"] == "/"
            and list(chunk[1:]) == list(meta["shape"][1:])
            and list(shard[1:]) == list(meta["shape"][1:])
            and shard[0] % chunk[0] == 0
        )
    except (KeyError, ValueError, TypeError, IndexError):
        return False
