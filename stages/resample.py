"""Stage ``resample@<source>``: every sequence to the target frame rate (30 fps)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from pipeline.exec.stage_loop import (
    SequenceResult,
    SequenceTask,
    StageFailed,
    load_sequence,
    run_sequence_stage,
)
from pipeline.motion.resample import resample_frames, split_at_gaps
from pipeline.store import StageRefused
from schemas.params import ResampleParams
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    executor_from,
    fail,
    params_or_exit,
    print_counts,
    stage_dir,
)


def resample_worker(task: SequenceTask) -> SequenceResult:
    cfg: ResampleParams = task.config
    row, frames, statics = load_sequence(task)
    times = np.asarray(frames["time"], dtype=np.float64)
    pieces = split_at_gaps(times, row["fps"], cfg.max_gap)
    result = SequenceResult()
    for k, (a, b) in enumerate(pieces):
        name = task.seq_id if len(pieces) == 1 else f"{task.seq_id}_p{k}"
        if b - a < cfg.min_frames:
            result.rejects.append((name, f"piece of {b - a} frames between gaps in frame times is "
                                         f"shorter than resample.min_frames={cfg.min_frames}"))
            continue
        out = resample_frames({n: v[a:b] for n, v in frames.items()}, times[a:b], cfg.fps)
        n = out["time"].shape[0]
        if n < cfg.min_frames:
            result.rejects.append((name, f"{n} frames at {cfg.fps} fps, fewer than resample.min_frames"))
            continue
        new_row = {**row, "seq_id": name, "fps": float(cfg.fps), "n_frames": n,
                   "source_fps": float(row["fps"]), "source_frames": [a, b]}
        result.outputs.append((new_row, out, statics))
    return result


def resample(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/ingest/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/resample/<source>)."),
    force: bool = FORCE_OPTION,
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Resample every sequence to resample.fps (slerp for rotations, linear for translations)."""
    params = params_or_exit(params_path)
    try:
        writer = run_sequence_stage(
            stage="resample", source=source,
            in_dir=in_dir or stage_dir(params, "ingest", source),
            out_dir=out_dir or stage_dir(params, "resample", source),
            worker=resample_worker, executor=executor_from(params), config=params.resample,
            on_error=params.on_error, force=force,
        )
    except (StageFailed, StageRefused, FileNotFoundError) as err:
        fail(str(err))
    print_counts(writer)
