"""The per-clip loop of the stages that change poses (correct, augment): each worker gets
a `ClipConfig` (its stage's params section, the seed, and the settings to recompute the
derived arrays with `pipeline.features.derived.clip_derived`) and loads its clip's body
layer and object assets with `load_clip`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

from pipeline.exec import Executor
from pipeline.exec.stage_loop import (
    SequenceResult,
    SequenceTask,
    load_sequence,
    open_reader,
    run_sequence_stage,
)
from pipeline.features.clip import body_shape, clip_layer
from pipeline.features.derived import DerivedConfig, derived_config
from pipeline.store import StageReader, StageRefused, StageWriter
from schemas.params import Params

OBJECT_ASSETS = ("sdf_values", "sdf_origin", "sdf_spacing", "sample_points")

Section = TypeVar("Section")  # the stage's params section: CorrectParams, AugmentParams


@dataclass(frozen=True)
class ClipConfig(Generic[Section]):
    """The config of every task of a clip stage (`SequenceTask.config`); picklable, so that
    it crosses a process pool (fork or spawn)."""

    derived: DerivedConfig  # the markers stage's settings, to recompute the derived arrays
    section: Section  # the stage's own params section
    seed: int  # params.seed


class MissingAssets(StageRefused):
    """An input whose objects lack the markers stage's assets (SDF grid, surface points)."""


def check_object_assets(reader: StageReader, in_dir: Path, stage: str) -> dict[str, dict]:
    """The objects of ``reader`` (name -> arrays); raises `MissingAssets` naming the file and
    fields when an object a clip uses lacks one of `OBJECT_ASSETS`."""
    objects = reader.objects()
    for name in sorted(set(reader.index.column("object").to_pylist())):
        missing = [k for k in OBJECT_ASSETS if k not in objects.get(name, {})]
        if missing:
            raise MissingAssets(f"{Path(in_dir) / 'objects.zarr'}: object {name!r} lacks {', '.join(missing)}; "
                                f"{stage} expects the markers stage's object assets (run `interact markers` first)")
    return objects


@lru_cache(maxsize=4)
def object_assets(in_dir: str) -> dict[str, dict[str, np.ndarray]]:
    """All objects of ``in_dir`` with their assets, read once per worker process."""
    return open_reader(in_dir).objects()


def load_clip(task: SequenceTask) -> tuple[dict, dict, dict, object, np.ndarray, dict]:
    """(row, frames, statics, float32 body layer, betas (B,), object assets) of a task's clip;
    the layer built as the markers stage builds it."""
    row, frames, statics = load_sequence(task)
    derived: DerivedConfig = task.config.derived
    num_betas, key = body_shape(row, derived.template_keys)
    layer = clip_layer(derived.body_models_root, row["body_model"], row["gender"], num_betas, key, task.in_dir)
    assets = object_assets(task.in_dir)[row["object"]]
    return row, frames, statics, layer, np.asarray(statics["betas"][:num_betas]), assets


def run_clip_stage(params: Params, stage: str, source: str, in_dir: Path, out_dir: Path,
                   worker: Callable[[SequenceTask], SequenceResult], section: Section, executor: Executor,
                   force: bool = False) -> tuple[StageWriter, list[dict]]:
    """Run ``worker`` (which calls `load_clip`) over ``in_dir`` into ``out_dir``, each task
    with the `ClipConfig` of ``section`` (the stage's params section); ``force`` lets it
    replace another stage's output folder. Resumable: a rerun after a kill runs only the
    clips left (`pipeline.exec.resume`). Returns the writer and the rows written.

    Raises FileNotFoundError (no input), `MissingAssets`, and what `run_sequence_stage`
    raises (`StageFailed`, `StageRefused`)."""
    reader = StageReader(in_dir)
    derived = derived_config(params, reader, check_object_assets(reader, in_dir, stage))
    writer = run_sequence_stage(stage=stage, source=source, in_dir=in_dir, out_dir=out_dir, worker=worker,
                                executor=executor, config=ClipConfig(derived, section, params.seed),
                                on_error=params.on_error, force=force, resume=True)
    return writer, StageReader(out_dir).index.to_pylist()
