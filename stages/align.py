"""Stage ``align@<source>``: one y-up world, ground at y = 0, cut into clips.

Two passes over the sequences where the source is in ``align.tilt_correction``: the first
collects each sequence's possible ground contacts, the stage fits one ground plane per
camera set-up (the ingest row's ``setup``; a sequence without one is its own set-up; a row
the source's own calibration ``levelled``, CHAIRS with ``metas.json``, takes part in neither), the
second levels every sequence with its set-up's plane and cuts it into clips - at the
segments of ``sources.<source>.annotations`` where a file names the sequence, else evenly.
Annotation lines that could not be read are listed in ``annotation_rejects.parquet`` (file,
line, why), apart from ``rejects.parquet``, whose items are the input sequences and clips.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow as pa
import typer

from pipeline.exec.stage_loop import (
    SequenceResult,
    SequenceTask,
    StageFailed,
    load_sequence,
    open_reader,
    run_sequence_stage,
)
from pipeline.features.clip import body_shape, clip_layer
from pipeline.motion.align import GroundCandidates, align_sequence, ground_candidates, setup_plane
from pipeline.motion.align_config import AlignConfig, SetupGround
from pipeline.motion.clips import annotated_cuts, even_cuts, official_clip_name
from pipeline.store import StageReader, StageRefused
from pipeline.store.tables import REJECT_SCHEMA
from pipeline.text.annotations import read_path
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    check_output,
    console,
    executor_from,
    fail,
    params_or_exit,
    print_counts,
    stage_dir,
)

_layer = lru_cache(maxsize=8)(clip_layer)
ANNOTATION_REJECTS = "annotation_rejects.parquet"


@lru_cache(maxsize=4)
def _static_keys(in_dir: str) -> frozenset[str]:
    group = open_reader(in_dir).statics()
    return frozenset(f"{g}/{k}" for g, sub in group.groups() for k, _ in sub.arrays())


def _sequence(task: SequenceTask):
    """(row, frames, statics, layer, betas, object template) of the task's sequence."""
    row, frames, statics = load_sequence(task)
    num_betas, key = body_shape(row, _static_keys(task.in_dir))
    layer = _layer(task.config.body_models_root, row["body_model"], row["gender"], num_betas, key, task.in_dir)
    obj = open_reader(task.in_dir).objects().get(row["object"], {}).get("vertices")
    return row, frames, statics, layer, statics["betas"][: layer.num_betas], obj


def setup_key(row: dict) -> str:
    """The camera set-up whose sequences share one ground plane: the ingest row's ``setup``,
    else the native item (pieces of one recording share it)."""
    return str(row.get("setup") or f"item {row.get('item') or row['seq_id']}")


def ground_worker(task: SequenceTask) -> GroundCandidates:
    cfg = task.config.section
    row, frames, _, layer, betas, obj = _sequence(task)
    return ground_candidates(frames, betas, layer, obj, np.asarray(row["world_to_yup"], dtype=float).reshape(3, 3),
                             cfg.ground_sample_frames, cfg.ground_contact_band, cfg.ground_inlier,
                             row["fps"], row.get("source_fps"))


def align_worker(task: SequenceTask) -> SequenceResult:
    config: AlignConfig = task.config
    cfg = config.section
    row, frames, statics, layer, betas, obj = _sequence(task)
    # a row the source's own calibration levelled (CHAIRS metas.json) takes no estimated tilt
    ground = config.grounds.get(setup_key(row)) if config.level_ground and not row.get("levelled") else None
    aligned, how = align_sequence(
        frames, betas, layer, obj, np.asarray(row["world_to_yup"], dtype=float).reshape(3, 3),
        None if ground is None else ground.normal, cfg.ground_frames,
    )
    result = SequenceResult()
    segments = config.segments.get(task.seq_id, [])
    cuts = annotated_cuts(segments, row["n_frames"], row["fps"]) if segments else \
        [(a, b, "") for a, b in even_cuts(row["n_frames"], cfg.clip_max_frames, cfg.clip_target_frames)]
    starts = [a for a, _, _ in cuts]
    for a, b, segment in cuts:
        clip_id = f"{task.seq_id}_{a}" if starts.count(a) == 1 else f"{task.seq_id}_{a}_{b}"
        if b - a < cfg.min_clip_frames:
            what = f"segment {segment}" if segment else "clip"
            result.rejects.append((clip_id, f"{what} of {b - a} frames is shorter than align.min_clip_frames"))
            continue
        clip = {k: np.asarray(v)[a:b] for k, v in aligned.items()}
        clip["time"] = clip["time"] - clip["time"][0]
        clip_row = {**row, "seq_id": clip_id, "sequence": task.seq_id, "n_frames": b - a,
                    "clip_start": a, "clip_stop": b, "segment": segment,
                    # the clip's name in the official InterAct release (its texts and split lists)
                    "official_name": official_clip_name(task.seq_id.split("/", 1)[-1], a, row["source"]),
                    "tilt_deg": how.tilt_deg, "ground_offset": how.ground_offset,
                    "ground_setup": setup_key(row) if ground is not None else "",
                    "ground_sequences": ground.sequences if ground is not None else 0,
                    "ground_determined": bool(ground.plane.determined) if ground is not None else False}
        result.outputs.append((clip_row, clip, statics))
    return result


def setup_planes(reader: StageReader, in_dir: Path, params, config: AlignConfig) -> dict[str, SetupGround]:
    """First pass: one ground plane per camera set-up of ``reader``'s sequences.

    A sequence whose candidates fail here is left out of its set-up's pool; the second
    pass meets the same error and rejects it."""
    tasks = [SequenceTask(str(in_dir.resolve()), sid, config) for sid in reader.seq_ids
             if not reader.row(sid).get("levelled")]
    pools: dict[str, list[GroundCandidates]] = defaultdict(list)
    for outcome in executor_from(params).map(ground_worker, tasks, f"align ground {reader.manifest().source}"):
        if outcome.ok:
            pools[setup_key(reader.row(outcome.item.seq_id))].append(outcome.value)
    planes = {}
    for key in sorted(pools):
        plane = setup_plane(pools[key], config.section.ground_contact_band, config.section.ground_inlier)
        planes[key] = SetupGround(plane, len(pools[key]))
        note = "" if plane.determined else " (undetermined: contacts along a line; not levelled)"
        console.print(f"align: set-up {key}: {len(pools[key])} sequences, {plane.n_inliers} contacts, "
                      f"tilt {plane.tilt_deg():.3f} deg{note}", highlight=False)
    return planes


def sequence_segments(reader: StageReader, path: Path) -> tuple[dict[str, list], dict[str, list], int]:
    """seq_id -> [(start s, end s, "<file>:<line>")] of the annotation lines with a time
    range in the file named after the sequence, seq_id -> [(item, reason)] of that file's
    lines that were not read, and how many files named a sequence.

    Files named after no sequence of ``reader`` (e.g. per-clip HumanML3D files) are the
    annotate stage's to attach; align cuts nothing at them."""
    by_name = {sid.split("/", 1)[-1]: sid for sid in reader.seq_ids}
    durations = {name: reader.row(sid)["n_frames"] / reader.row(sid)["fps"] for name, sid in by_name.items()}
    segments: dict[str, list] = {}
    issues: dict[str, list] = {}
    files = 0
    for name, found in sorted(read_path(path, durations).items()):
        sid = by_name.get(name)
        if sid is None:
            continue
        files += 1
        kept = [(r.start, r.end, f"{r.file}:{r.line}") for r in found.records if not r.whole]
        if kept:
            segments[sid] = kept
        if found.issues:
            issues[sid] = [(f"{i.file}:{i.line}", f"annotation line skipped: {i}") for i in found.issues]
    return segments, issues, files


def align(
    source: str = typer.Option(..., "--source", "-s", help="Which source."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/resample/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/align/<source>)."),
    force: bool = FORCE_OPTION,
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Rotate to y-up, level camera frames by one ground plane per camera set-up, put the
    ground at y = 0, cut into clips (at sources.<source>.annotations segments, else evenly)."""
    params = params_or_exit(params_path)
    in_dir = Path(in_dir or stage_dir(params, "resample", source))
    out = Path(out_dir or stage_dir(params, "align", source))
    check_output(out, "align", source, inputs=[in_dir], force=force)  # before the ground-plane pass
    config = AlignConfig(params.align, str(params.body_models.root), source in params.align.tilt_correction)
    try:
        reader = StageReader(in_dir, source=source)
        tables = {}
        if config.level_ground:
            config = replace(config, grounds=setup_planes(reader, in_dir, params, config))
        annotations = params.sources[source].annotations if source in params.sources else None
        if annotations is not None:
            segments, issues, files = sequence_segments(reader, Path(annotations))
            config = replace(config, segments=segments)
            # lines, not input items: kept apart from rejects.parquet (as annotate's text_rejects)
            tables[ANNOTATION_REJECTS] = pa.Table.from_pylist(
                [{"stage": "align", "item": item, "reason": reason, "file": item.rsplit(":", 1)[0], "field": "text"}
                 for lines in issues.values() for item, reason in lines], schema=REJECT_SCHEMA)
            console.print(f"align {source}: {files} annotation files name a sequence; "
                          f"{sum(map(len, segments.values()))} segments, "
                          f"{sum(map(len, issues.values()))} lines skipped", highlight=False)
        writer = run_sequence_stage(
            stage="align", source=source, in_dir=in_dir, out_dir=out,
            worker=align_worker, executor=executor_from(params), config=config,
            on_error=params.on_error, force=force, tables=tables,
        )
    except (StageFailed, StageRefused, FileNotFoundError, ValueError) as err:
        fail(str(err))
    print_counts(writer)
