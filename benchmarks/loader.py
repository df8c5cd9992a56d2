"""Task-dataset throughput: clips per second into a training batch, next to a naive loader.

Reads a built release (default the fixture build's ``data/release/InterAct-X``; run
`dvc repro release` first). The fast loader is `pipeline.bench.data` as a training loop uses
it: a torch DataLoader with ``--workers`` processes, batches of ``--batch`` train samples
drawn at random, pinned to ``--cores`` CPU cores. The naive loader is the same dataset (same
canonicalisation, features, normalisation, collation) reading each clip by opening its
Zarr arrays through the generic ``zarr`` API, as code without the store's window reader
would; both are timed in the same run, alternately (best of ``--repeats`` each), after one
warm-up batch (workers started, page cache warm), the naive one over fewer clips. Goal: >= 300 clips/s on two CPU cores (issue 14).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch
import zarr
from torch.utils.data import DataLoader, RandomSampler

from pipeline.bench.data import DATASETS, TaskDataset, task_dataset
from pipeline.store.stage import FRAMES, SEQUENCES
from pipeline.store.tables import read_table


def naive(cls: type[TaskDataset]) -> type[TaskDataset]:
    """``cls`` reading each window through zarr.open_array, one array at a time."""

    class Naive(cls):
        _frame_start: dict[str, int] | None = None

        def read(self, seq_id, names, start, stop):
            if self._frame_start is None:
                index = read_table(self.release / SEQUENCES).select(["seq_id", "frame_start"]).to_pylist()
                self._frame_start = {r["seq_id"]: r["frame_start"] for r in index}
            lo = self._frame_start[seq_id]
            return {n: np.asarray(zarr.open_array(str(self.release / FRAMES / n), mode="r")[lo + start:lo + stop])
                    for n in names}

    Naive.__name__ = Naive.__qualname__ = f"Naive{cls.__name__}"
    return Naive


def clips_per_second(ds: TaskDataset, clips: int, batch: int, workers: int, seed: int = 0) -> float:
    """Samples per second into batches of ``batch``: ``clips`` samples drawn at random with
    replacement (one long epoch, so that a small release still fills whole batches), timed
    after one warm-up batch."""
    sampler = RandomSampler(ds, replacement=True, num_samples=clips + batch,
                            generator=torch.Generator().manual_seed(seed))
    batches = iter(DataLoader(ds, batch_size=batch, sampler=sampler, num_workers=workers))
    next(batches)
    done, t = 0, time.perf_counter()
    for b in batches:
        done += len(b["seq_id"])
    return done / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--release", type=Path, default=Path("data/release/InterAct-X"))
    ap.add_argument("--task", choices=list(DATASETS), default="t2i")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cores", type=int, default=2, help="CPU cores the run is pinned to (0: no pinning)")
    ap.add_argument("--clips", type=int, default=3000, help="samples timed through the fast loader")
    ap.add_argument("--naive-clips", type=int, default=300, help="samples timed through the naive loader")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each loader (best is printed)")
    args = ap.parse_args()
    if args.cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, sorted(os.sched_getaffinity(0))[: args.cores])  # workers inherit it
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()

    t = time.perf_counter()
    ds = task_dataset(args.task, args.release, "train")
    fit_s = time.perf_counter() - t
    slow = naive(type(ds))(args.release, "train", normalisation=ds.normalisation)
    frames = sum(n for _, _, n in ds.samples)
    fast = base = 0.0
    for r in range(args.repeats):  # interleaved, best of each: other jobs on the cores hit both alike
        fast = max(fast, clips_per_second(ds, args.clips, args.batch, args.workers, seed=r))
        base = max(base, clips_per_second(slow, args.naive_clips, args.batch, args.workers, seed=r))

    print(f"{args.release}: task {args.task}, train split: {len(ds)} samples of {ds.spec.length} frames "
          f"({frames:,} valid frames), {len(ds.skipped)} clips skipped")
    print(f"dataset + train normalisation  {fit_s:.2f} s")
    print(f"{cores} cores, {args.workers} workers, batches of {args.batch}, best of {args.repeats}")
    print(f"fast loader (window reader)    {fast:,.0f} clips/s  (goal >= 300)")
    print(f"naive loader (zarr API)        {base:,.0f} clips/s  -> {fast / base:.1f}x")


if __name__ == "__main__":
    main()
