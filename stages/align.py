"""Stage ``align@<source>``: one y-up world, ground at y = 0, cut into clips."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import typer

from pipeline.body.models import body_layer
from pipeline.exec.stage_loop import (
    SequenceResult,
    SequenceTask,
    StageFailed,
    load_sequence,
    open_reader,
    run_sequence_stage,
)
from pipeline.motion.align import align_sequence
from pipeline.motion.clips import even_cuts
from stages.common import PARAMS_OPTION, executor_from, fail, params_or_exit, stage_dir


@lru_cache(maxsize=8)
def _layer(root: str, family: str, gender: str, num_betas: int, subject_key: str | None, in_dir: str):
    v_template = None
    if subject_key is not None:
        v_template = np.asarray(open_reader(in_dir).statics()[subject_key][...])
    return body_layer(root, family, gender, num_betas=num_betas, v_template=v_template)


def align_worker(task: SequenceTask) -> SequenceResult:
    cfg = task.config
    row, frames, statics = load_sequence(task)
    reader = open_reader(task.in_dir)
    key = f"v_template/{row['subject']}"
    has_template = key in _static_keys(task.in_dir)
    num_betas = int(row.get("num_betas") or 16) if not has_template else 10
    layer = _layer(cfg["body_models_root"], row["body_model"], row["gender"], max(num_betas, 1),
                   key if has_template else None, task.in_dir)
    obj = reader.objects().get(row["object"], {}).get("vertices")
    aligned, how = align_sequence(
        frames, statics["betas"][: layer.num_betas], layer, obj,
        np.asarray(row["world_to_yup"], dtype=float).reshape(3, 3), cfg["level_ground"], cfg["ground_frames"],
    )
    result = SequenceResult()
    for a, b in even_cuts(row["n_frames"], cfg["clip_max_frames"], cfg["clip_target_frames"]):
        clip_id = f"{task.seq_id}_{a}"
        if b - a < cfg["min_clip_frames"]:
            result.rejects.append((clip_id, f"clip of {b - a} frames is shorter than align.min_clip_frames"))
            continue
        clip = {k: np.asarray(v)[a:b] for k, v in aligned.items()}
        clip["time"] = clip["time"] - clip["time"][0]
        clip_row = {**row, "seq_id": clip_id, "sequence": task.seq_id, "n_frames": b - a,
                    "clip_start": a, "tilt_deg": how.tilt_deg, "ground_offset": how.ground_offset}
        result.outputs.append((clip_row, clip, statics))
    return result


@lru_cache(maxsize=4)
def _static_keys(in_dir: str) -> frozenset[str]:
    group = open_reader(in_dir).statics()
    return frozenset(f"{g}/{k}" for g, sub in group.groups() for k, _ in sub.arrays())


def align(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/resample/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/align/<source>)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Rotate to y-up, level tilted camera frames, put the ground at y = 0, cut into clips."""
    params = params_or_exit(params_path)
    cfg = params.align
    config = dict(
        body_models_root=str(params.body_models.root),
        level_ground=source in cfg.tilt_correction, ground_frames=cfg.ground_frames,
        clip_max_frames=cfg.clip_max_frames, clip_target_frames=cfg.clip_target_frames,
        min_clip_frames=cfg.min_clip_frames,
    )
    try:
        run_sequence_stage(
            stage="align", source=source,
            in_dir=in_dir or stage_dir(params, "resample", source),
            out_dir=out_dir or stage_dir(params, "align", source),
            worker=align_worker, executor=executor_from(params), config=config,
            on_error=params.on_error,
        )
    except (StageFailed, FileNotFoundError) as err:
        fail(str(err))
