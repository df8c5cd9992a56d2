"""Shard store throughput on a 1M-frame SYNTHETIC shard (random-walk motion).

Prints write and read throughput (frames/s) and random 300-frame windows per second over
the seven body/object arrays, next to the same windows read through the generic ``zarr``
API in the same run. Goal: >= 2,000 windows/s on two CPU cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import zarr

from pipeline.store import StageReader, StageWriter
from schemas.shards import FRAME_ARRAYS

BODY_OBJECT = [k for k in FRAME_ARRAYS if k != "markers"]


def synthetic_sequences(n_frames: int, seq_len: int, seed: int):
    rng = np.random.default_rng(seed)
    for i in range(n_frames // seq_len):
        frames = {k: np.cumsum(rng.standard_normal((seq_len, *FRAME_ARRAYS[k]), dtype=np.float32)
                               * 0.01, axis=0) for k in BODY_OBJECT}
        row = dict(seq_id=f"bench/{i:06d}", source="bench", subject="s", object="box",
                   gender="neutral", body_model="smplx", fps=30.0, n_frames=seq_len)
        yield row, frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--windows", type=int, default=5000)
    ap.add_argument("--window", type=int, default=300)
    ap.add_argument("--dir", type=Path, default=None, help="where to write (default: a temp dir)")
    args = ap.parse_args()
    root = args.dir or Path(tempfile.mkdtemp(prefix="interact-bench-"))
    out = root / "bench" / "synthetic"
    seq_len = 300

    t = time.perf_counter()
    with StageWriter(out, "bench", "synthetic", synthetic=True) as w:
        for row, frames in synthetic_sequences(args.frames, seq_len, 0):
            w.add_sequence(row, frames)
    write_s = time.perf_counter() - t
    n = (args.frames // seq_len) * seq_len
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())

    reader = StageReader(out)
    t = time.perf_counter()
    for name in BODY_OBJECT:
        reader._reader(name).read(0, n)
    read_s = time.perf_counter() - t

    rng = np.random.default_rng(1)
    ids = reader.seq_ids
    picks = [(ids[int(rng.integers(len(ids)))], int(rng.integers(0, seq_len - args.window + 1)))
             for _ in range(args.windows)]
    # windows may cross sequences in the raw arrays; here they stay inside one sequence
    t = time.perf_counter()
    for seq_id, start in picks:
        reader.frames(seq_id, BODY_OBJECT, start, start + args.window)
    fast_s = time.perf_counter() - t

    group = zarr.open_group(out / "frames.zarr", mode="r")
    arrays = [group[k] for k in BODY_OBJECT]
    k = max(50, args.windows // 50)
    t = time.perf_counter()
    for seq_id, start in picks[:k]:
        lo = reader.row(seq_id)["frame_start"] + start
        for a in arrays:
            a[lo : lo + args.window]
    zarr_rate = k / (time.perf_counter() - t)
    fast_rate = args.windows / fast_s

    print("SYNTHETIC data (random-walk motion), 7 arrays = 165 float32 per frame")
    print(f"frames                 {n:,}  on disk {size / 2**20:.0f} MiB")
    print(f"write                  {n / write_s:,.0f} frames/s")
    print(f"read (whole arrays)    {n / read_s:,.0f} frames/s")
    print(f"random {args.window}-frame windows {fast_rate:,.0f} windows/s  (goal >= 2,000)")
    print(f"  same via zarr API    {zarr_rate:,.0f} windows/s  -> {fast_rate / zarr_rate:.1f}x")


if __name__ == "__main__":
    main()
