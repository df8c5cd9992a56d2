"""Stage ``correct@<source>``: the paper's interaction correction (full body, then hands) of
every captured clip, with markers, joints and features recomputed from the corrected poses."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import typer

from pipeline.exec.stage_loop import SequenceResult, SequenceTask, StageFailed
from pipeline.features.derived import clip_derived
from pipeline.optim.clip_stage import ClipConfig, load_clip, run_clip_stage
from pipeline.optim.columns import figure_columns, prefixed
from pipeline.optim.correct import correct_clip
from pipeline.quality.posed import pose_frames
from pipeline.quality.summary import dataset_figures
from schemas.optim import CorrectParams
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    executor_from,
    fail,
    note_device,
    open_output,
    params_or_exit,
    print_counts,
    refusals,
    write_metrics,
)


def correct_worker(task: SequenceTask) -> SequenceResult:
    cfg: ClipConfig[CorrectParams] = task.config
    row, frames, statics, layer, betas, assets = load_clip(task)
    poses, report = correct_clip(pose_frames(frames), betas, layer, assets, cfg.section)
    corrected = {**frames, **poses}
    arrays, canonical = clip_derived(corrected, row, statics, cfg.derived, task.in_dir)
    status = report.pop("status")
    diverged = report.pop("diverged")
    kept = report.pop("kept")
    quality = {k: v for k, v in report.items() if k.startswith(("before_", "after_"))}
    steps = {k: v for k, v in report.items() if k not in quality}
    out_row = {**row, "origin": "mocap", "parent_id": None, "correct_status": status, "correct_diverged": diverged,
               "correct_kept": kept,
               **figure_columns(quality, ""), **figure_columns(steps, "correct_")}
    return SequenceResult(outputs=[(out_row, {**corrected, **arrays}, {**statics, **canonical})])


def correct(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/markers/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/correct/<source>)."),
    force: bool = FORCE_OPTION,
    metrics: Path | None = typer.Option(None, help="Metrics file (default: metrics/correct/<source>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Correct penetration, contact and jitter of every clip (params: correct; the hand
    step's range-of-motion prior from correct.hand_limits, the hand-limits stage's file).

    Rows gain quality figures before and after (before_*, after_*:
    penetration_m, contact_ratio, hand_object_gap_m, jitter_joints,
    foot_sliding_m, ...) and correct_status: corrected, no_contact (passed
    through untouched), diverged (input kept; correct_diverged says which
    step and figure) or kept (input kept: the correction would have made
    correct_kept's figures worse). Markers, joints and features are recomputed.
    """
    params = params_or_exit(params_path)
    limits = params.correct.hand_limits
    if limits is None or not Path(limits).is_file():
        fail(f"correct.hand_limits: {'null' if limits is None else f'{limits} does not exist'}; the hand step "
             "needs the range-of-motion limits file (run `interact hand-limits`, or `dvc repro hand-limits`)")
    src, out = open_output(params, "correct", "markers", source, in_dir, out_dir, force)
    note_device("correct", params.correct.device)
    with refusals(FileNotFoundError, StageFailed):
        writer, index = run_clip_stage(params, "correct", source, src, out, correct_worker, params.correct.for_source(source),
                                       executor_from(params, params.correct.device), force)
    status = Counter(r["correct_status"] for r in index)
    frames = [r["n_frames"] for r in index]
    report = {"source": source, "synthetic": params.synthetic, "clips": writer.n_sequences,
              "rejected": writer.n_rejected, **{s: status.get(s, 0) for s in ("corrected", "no_contact", "diverged", "kept")},
              "before": dataset_figures([prefixed(r, "before_") for r in index], frames),
              "after": dataset_figures([prefixed(r, "after_") for r in index], frames)}
    write_metrics(metrics or Path("metrics") / "correct" / f"{source}.json", report)
    print_counts(writer, detail=f"{status.get('corrected', 0)} corrected, {status.get('no_contact', 0)} without "
                                f"contact, {status.get('diverged', 0)} diverged, {status.get('kept', 0)} kept as "
                                "captured (correction would have made them worse)")
