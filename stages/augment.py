"""Stage ``augment@<source>``: InterAct-X. Every captured clip passes through unchanged, plus
``augment.n_variants`` contact-invariant augmentations of it (`pipeline.optim.augment_clip`)."""

from __future__ import annotations

import hashlib
from collections import Counter
from pathlib import Path

import numpy as np
import typer

from pipeline.exec.stage_loop import SequenceResult, SequenceTask, StageFailed
from pipeline.features.derived import clip_derived
from pipeline.optim.augment import augment_clip
from pipeline.optim.clip_stage import ClipConfig, load_clip, run_clip_stage
from pipeline.optim.columns import figure_columns
from pipeline.quality.posed import pose_frames
from schemas.optim import AugmentParams
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    executor_from,
    note_device,
    open_output,
    params_or_exit,
    print_counts,
    refusals,
    write_metrics,
)

# columns that describe the captured clip's correction, not its augmentations; but an
# augmented clip keeps its parent's correct_status (made from a corrected, untouched or
# diverged - so uncorrected - capture), which the release carries
CAPTURED_ONLY = ("before_", "after_", "correct_")
INHERITED = ("correct_status",)


def variant_seed(seed: int, seq_id: str, k: int) -> int:
    """The augmentation seed of variant ``k`` of ``seq_id``: stable across runs, machines and orders."""
    digest = hashlib.sha256(f"{seed}/{seq_id}/{k}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1  # 63 bits: fits the int64 column


def variant_id(seq_id: str, k: int) -> str:
    return f"{seq_id}_x{k}"


def augment_worker(task: SequenceTask) -> SequenceResult:
    cfg: ClipConfig[AugmentParams] = task.config
    row, frames, statics, layer, betas, assets = load_clip(task)
    result = SequenceResult(outputs=[(row, frames, statics)])
    if row.get("origin", "mocap") != "mocap":
        return result  # only captured clips are augmented
    params = cfg.section
    inherited = {k: v for k, v in row.items() if not k.startswith(CAPTURED_ONLY) or k in INHERITED}
    for k in range(params.n_variants):
        poses, report = augment_clip(pose_frames(frames), betas, layer, assets, params,
                                     seed=variant_seed(cfg.seed, task.seq_id, k))
        moved = {**frames, **poses}
        arrays, canonical = clip_derived(moved, row, statics, cfg.derived, task.in_dir)
        report.pop("origin")
        out_row = {**inherited, "seq_id": variant_id(task.seq_id, k), "origin": "augmented",
                   "parent_id": task.seq_id, "augment_variant": k, **figure_columns(report, "augment_")}
        result.outputs.append((out_row, {**moved, **arrays}, {**statics, **canonical}))
    return result


def augment(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/correct/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/augment/<source>)."),
    force: bool = FORCE_OPTION,
    metrics: Path | None = typer.Option(None, help="Metrics file (default: metrics/augment/<source>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Add augment.n_variants augmented clips per captured clip (params: augment).

    Each moves the object trajectory by a seeded random offset and re-aligns
    the human to it (captured clips pass through unchanged). New rows: seq_id
    <parent>_x<k>, origin augmented, parent_id, the parent's text, action and
    segment columns, and the figures as augment_* columns (offset_m,
    contact_distance_change_m, align_error, penetration_m, ...).
    """
    params = params_or_exit(params_path)
    src, out = open_output(params, "augment", "correct", source, in_dir, out_dir, force)
    note_device("augment", params.augment.device)
    with refusals(FileNotFoundError, StageFailed):
        writer, index = run_clip_stage(params, "augment", source, src, out, augment_worker, params.augment,
                                       executor_from(params, params.augment.device), force)
    augmented = [r for r in index if r.get("origin") == "augmented"]
    status = Counter(r["augment_status"] for r in augmented)
    report = {"source": source, "synthetic": params.synthetic, "captured": len(index) - len(augmented),
              "augmented": len(augmented), "rejected": writer.n_rejected,
              **{f"status_{s}": status.get(s, 0) for s in ("augmented", "no_contact", "diverged")}}
    for name in ("offset_m", "contact_distance_change_m", "contact_distance_change_p95_m",
                 "contact_distance_change_max_m", "body_change_m", "align_error"):
        values = [r[f"augment_{name}"] for r in augmented if r.get(f"augment_{name}") is not None]
        report[f"mean_{name}"] = float(np.mean(values)) if values else None
    values = [r["augment_contact_distance_change_max_m"] for r in augmented
              if r.get("augment_contact_distance_change_max_m") is not None]
    report["worst_contact_distance_change_m"] = float(np.max(values)) if values else None
    write_metrics(metrics or Path("metrics") / "augment" / f"{source}.json", report)
    print_counts(writer, detail=f"{report['captured']} captured + {len(augmented)} augmented, "
                                f"{status.get('diverged', 0)} diverged, {status.get('no_contact', 0)} without contact")
