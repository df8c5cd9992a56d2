"""What the correct, augment and filter stages share: a clip's body layer and object assets
in a worker, report figures as Parquet columns, metrics files."""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from pipeline.exec.stage_loop import (
    SequenceTask,
    StageFailed,
    load_sequence,
    open_reader,
    run_sequence_stage,
)
from pipeline.features.clip import body_shape, clip_layer
from pipeline.store import StageReader, StageRefused, StageWriter
from stages.common import check_output, console, executor_from, fail
from stages.markers import derived_config

OBJECT_ASSETS = ("sdf_values", "sdf_origin", "sdf_spacing", "sample_points")


def open_input(params, stage: str, in_dir: Path) -> tuple[StageReader, dict]:
    """The input reader and the markers stage's settings for recomputing derived arrays;
    stops the stage naming the file and field when the object assets are missing."""
    try:
        reader = StageReader(in_dir)
    except FileNotFoundError as err:
        fail(str(err))
    objects = reader.objects()
    used = set(reader.index.column("object").to_pylist())
    for name in sorted(used):
        missing = [k for k in OBJECT_ASSETS if k not in objects.get(name, {})]
        if missing:
            fail(f"{Path(in_dir) / 'objects.zarr'}: object {name!r} lacks {', '.join(missing)}; {stage} expects "
                 "the markers stage's object assets (run `interact markers` first)")
    return reader, derived_config(params, reader, objects)


def note_device(stage: str, device: str) -> None:
    if device == "cuda" and not torch.cuda.is_available():
        console.print(f"{stage}: device cuda asked for, but torch sees no GPU: running on the CPU", highlight=False)


@lru_cache(maxsize=4)
def object_assets(in_dir: str) -> dict[str, dict[str, np.ndarray]]:
    """All objects of ``in_dir`` with their assets, read once per worker process."""
    return open_reader(in_dir).objects()


def load_clip(task: SequenceTask) -> tuple[dict, dict, dict, object, np.ndarray, dict]:
    """(row, frames, statics, float32 body layer, betas, object assets) of a task's clip; the
    layer built as the markers stage builds it."""
    row, frames, statics = load_sequence(task)
    derived = task.config["derived"]
    num_betas, key = body_shape(row, derived["template_keys"])
    layer = clip_layer(derived["body_models_root"], row["body_model"], row["gender"], num_betas, key, task.in_dir)
    assets = object_assets(task.in_dir)[row["object"]]
    return row, frames, statics, layer, np.asarray(statics["betas"][:num_betas]), assets


def run_clip_stage(params, stage: str, source: str, in_dir: Path, out_dir: Path, worker, config: dict,
                   force: bool = False) -> tuple[StageWriter, list[dict]]:
    """Run ``worker`` (which calls `load_clip`) over ``in_dir`` into ``out_dir``; ``config``
    is passed on with the markers stage's settings added; ``force`` lets it replace another
    stage's output folder. Returns the writer and the rows written."""
    check_output(out_dir, stage, source, inputs=[in_dir], force=force)
    _, derived = open_input(params, stage, in_dir)
    note_device(stage, getattr(params, stage).device)
    try:
        writer = run_sequence_stage(stage=stage, source=source, in_dir=in_dir, out_dir=out_dir, worker=worker,
                                    executor=executor_from(params), config={"derived": derived, **config},
                                    on_error=params.on_error, force=force)
    except (StageFailed, StageRefused) as err:
        fail(str(err))
    return writer, StageReader(out_dir).index.to_pylist()


def figure_columns(report: dict, prefix: str, skip: tuple[str, ...] = ("seconds", "device")) -> dict:
    """Report entries as row columns ``<prefix><key>``: integers kept, other numbers as float
    (None for NaN), strings kept; timings and the device are left out (same inputs give the
    same bytes)."""
    out = {}
    for key, value in report.items():
        if key in skip or key.endswith("_seconds"):
            continue
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            out[prefix + key] = int(value)
        elif isinstance(value, bool | float | np.floating):
            value = float(value)
            out[prefix + key] = value if math.isfinite(value) else None
        else:
            out[prefix + key] = str(value)
    return out


def prefixed(row: dict, prefix: str) -> dict:
    """The columns of ``row`` starting with ``prefix``, without it (None back to NaN)."""
    return {k[len(prefix):]: (float("nan") if v is None else v) for k, v in row.items() if k.startswith(prefix)}
