"""Stage ``filter@<source>``: drop augmented clips (and, with filter.captured, captured ones)
that `pipeline.optim.filter_clip` judges unreasonable; write the Table-2 quality metrics."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import typer

from pipeline.exec.stage_loop import (
    SequenceResult,
    SequenceTask,
    StageFailed,
    load_sequence,
    run_sequence_stage,
)
from pipeline.optim.columns import prefixed
from pipeline.optim.filter import filter_clip
from pipeline.optim.offsets import max_offset
from pipeline.quality.summary import dataset_figures
from pipeline.store import StageReader, StageRefused
from schemas.optim import FilterParams
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    executor_from,
    fail,
    open_input,
    params_or_exit,
    print_counts,
    write_metrics,
)


def clip_report(row: dict) -> dict:
    """The report `filter_clip` judges, rebuilt from a row of the augment stage's output."""
    if row.get("origin") == "augmented":
        return {**prefixed(row, "augment_"), "origin": "augmented"}
    return {**prefixed(row, ""), "status": row.get("correct_status"), "diverged": row.get("correct_diverged", "")}


def filter_worker(task: SequenceTask) -> SequenceResult:
    row, frames, statics = load_sequence(task)
    params: FilterParams = task.config
    reason = filter_clip(frames, clip_report(row), params)
    if reason is not None:
        return SequenceResult(rejects=[(task.seq_id, reason)])
    return SequenceResult(outputs=[(row, frames, statics)])


def dropped_with_parents(reader: StageReader, params: FilterParams) -> dict[str, str]:
    """seq_id -> reason for the captured clips `filter_clip` drops (only with
    ``params.captured``) and for every augmented clip whose parent is among them: a clip
    derived from a dropped capture is not released without it."""
    if not params.captured:
        return {}
    rows = reader.index.to_pylist()
    out = {}
    for row in rows:
        if row.get("origin") != "augmented":
            reason = filter_clip(reader.frames(row["seq_id"]), clip_report(row), params)
            if reason is not None:
                out[row["seq_id"]] = reason
    for row in rows:
        if row.get("origin") == "augmented" and row.get("parent_id") in out:
            out[row["seq_id"]] = f"parent {row['parent_id']} rejected: {out[row['parent_id']]}"
    return out


def quality_table(source_rows: list[dict], kept_rows: list[dict]) -> dict:
    """Table 2 of one source: raw (the markers output), corrected (every captured clip after
    correction), augmented (the augmented clips the filter kept) and augmented_parents (the
    corrected clips those were made from, one entry per augmented clip: the like-for-like
    reference of the augmented row). All four are taken on the same vertices
    (`pipeline.quality.surface.quality_surface`)."""
    captured = [r for r in source_rows if r.get("origin") != "augmented"]
    augmented = [r for r in kept_rows if r.get("origin") == "augmented"]
    frames = [r["n_frames"] for r in augmented]
    return {
        "raw": dataset_figures([prefixed(r, "before_") for r in captured], [r["n_frames"] for r in captured]),
        "corrected": dataset_figures([prefixed(r, "after_") for r in captured], [r["n_frames"] for r in captured]),
        "augmented": dataset_figures([prefixed(r, "augment_") for r in augmented], frames),
        "augmented_parents": dataset_figures([prefixed(r, "augment_parent_") for r in augmented], frames),
    }


def check_displacement_bound(params) -> None:
    """Stop when filter.max_displacement_m can never fire: at or above the largest offset
    augment's sampler draws (a rule that can never fire filters nothing)."""
    reach = max_offset(params.augment)
    if params.filter.max_displacement_m >= reach:
        fail(f"filter.max_displacement_m = {params.filter.max_displacement_m:g} can never fire: augment draws "
             f"offsets of at most {reach:.4f} m (augment.horizontal_range_m = {params.augment.horizontal_range_m:g}, "
             f"augment.vertical_range_m = {params.augment.vertical_range_m:g}); set it below that", 2)


def filter_stage(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/augment/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/filter/<source>)."),
    force: bool = FORCE_OPTION,
    metrics: Path | None = typer.Option(None, help="Metrics file (default: metrics/filter/<source>.json)."),
    quality: Path | None = typer.Option(None, help="Table-2 metrics file (default: metrics/quality/<source>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Drop unreasonable augmentations, each with its failing figure (params: filter).

    Dropped clips go to rejects.parquet; filter.captured also judges captured
    clips. Writes the Table-2 analogue of the source (metrics/quality): the
    penetration, contact ratio, hand-object gap, jitter and foot sliding of
    the raw, corrected and augmented clips (and of the augmented clips'
    parents); `dvc metrics show` prints it. Stops (exit 2) when
    filter.max_displacement_m is beyond what augment's offsets reach.
    """
    params = params_or_exit(params_path)
    check_displacement_bound(params)
    source_reader, src, out = open_input(params, "filter", "augment", source, in_dir, out_dir, force)  # before judging captured clips
    rows = source_reader.index.to_pylist()
    try:
        writer = run_sequence_stage(stage="filter", source=source, in_dir=src, out_dir=out, worker=filter_worker,
                                    executor=executor_from(params), config=params.filter,
                                    on_error=params.on_error, skip=dropped_with_parents(source_reader, params.filter),
                                    force=force)
    except (StageFailed, StageRefused) as err:
        fail(str(err))
    reader = StageReader(out)
    kept = reader.index.to_pylist()
    origin = {r["seq_id"]: r.get("origin") for r in rows}
    dropped = Counter(origin.get(item, "unknown") for item in reader.rejects().column("item").to_pylist())
    reasons = Counter(r.split(":", 1)[0] for r in reader.rejects().column("reason").to_pylist())
    report = {"source": source, "synthetic": params.synthetic, "input": len(rows), "kept": len(kept),
              "rejected": writer.n_rejected, "rejected_augmented": dropped.get("augmented", 0),
              "rejected_captured": writer.n_rejected - dropped.get("augmented", 0),
              "rejected_by": dict(sorted(reasons.items()))}
    write_metrics(metrics or Path("metrics") / "filter" / f"{source}.json", report)
    table = {"source": source, "synthetic": params.synthetic, **quality_table(rows, kept)}
    write_metrics(quality or Path("metrics") / "quality" / f"{source}.json", table)
    print_counts(writer, detail=f"{dropped.get('augmented', 0)} augmented clips rejected")
