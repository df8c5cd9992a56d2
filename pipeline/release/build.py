"""Merge every source's split shards into the two releases, in one pass over the clips.

``<out>/InterAct`` holds the captured clips (origin mocap), ``<out>/InterAct-X`` the
captured and the augmented ones. Each is a contract stage folder written by one
`StageWriter`, plus ``normalisation/<task>.npz`` and a `ReleaseManifest`. The whole of
``<out>`` is built in a temporary folder and renamed into place, so a killed run leaves the
previous release or none. Sources are taken in sorted order and clips in index order, so
the same inputs give the same bytes.
"""

from __future__ import annotations

import fnmatch
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.exec.executors import SerialExecutor
from pipeline.release.counts import action_table, split_table, table_counts, totals
from pipeline.release.files import write_npz
from pipeline.release.index import passthrough_types, release_row, typed_index
from pipeline.release.inputs import SourceInput, layout_mismatch, open_source, reference_layout
from pipeline.release.keys import RULE, SEPARATOR, release_keys
from pipeline.release.moments import RunningMoments, moments
from pipeline.store import StageWriter
from pipeline.store.atomic import atomic_dir
from pipeline.store.output import check_output_dir
from pipeline.store.stage import FRAMES, MANIFEST, SEQUENCES
from pipeline.store.tables import read_table, write_table
from schemas.release import (
    NormalisationInfo,
    ReleasedObject,
    ReleaseManifest,
    SourceCounts,
    split_column,
)
from schemas.shards import StageManifest
from schemas.split import TASKS

INTERACT, INTERACT_X = "InterAct", "InterAct-X"
NORMALISATION = "normalisation"
HAND_ARRAYS = ("body/left_hand_pose", "body/right_hand_pose")
HAND_STILL = 1e-6  # rad: a hand whose pose never moves more than this is not captured


class ReleaseFailed(RuntimeError):
    """An item could not be released and the build was asked to stop (on_error: fail)."""


@dataclass(frozen=True)
class ReleaseConfig:
    version: str
    normalise: tuple[str, ...]
    std_floor: float
    synthetic: bool
    params_hash: str
    marker_sets: dict[str, str]  # body family -> marker set of the markers (markers.sets)
    quality: dict[str, dict | None] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    on_error: str = "skip"
    progress: bool = True


class _Release:
    """One output release: its writer, what went where per source, its train moments."""

    def __init__(self, name: str, writer: StageWriter, arrays: dict[str, tuple[int, ...]]):
        self.name, self.writer = name, writer
        self.rows: list[dict[str, Any]] = []
        self.n_input: dict[str, int] = {}
        self.rejected: dict[str, int] = {}
        self.excluded: dict[str, int] = {}
        self.hands: dict[str, bool] = {}
        self.moments = {t: {a: RunningMoments(shape) for a, shape in arrays.items()} for t in TASKS}
        self.train_ids: dict[str, list[str]] = {t: [] for t in TASKS}

    def count_in(self, source: str, n: int = 1) -> None:
        self.n_input[source] = self.n_input.get(source, 0) + n

    def reject(self, source: str, item: str, reason: str, file: str = "", field: str = "") -> None:
        self.writer.reject(item, reason, file=file, field=field)
        self.rejected[source] = self.rejected.get(source, 0) + 1

    def exclude(self, source: str) -> None:
        self.excluded[source] = self.excluded.get(source, 0) + 1

    def add(self, source: str, row: dict, frames: dict, statics: dict, clip_moments: dict, hands: bool) -> None:
        self.writer.add_sequence({k: v for k, v in row.items() if k not in ("frame_start", "frame_stop")},
                                 frames, statics)
        self.rows.append(row)
        self.hands[source] = self.hands.get(source, False) or hands
        for task in TASKS:
            if row[split_column(task)] == "train":
                self.train_ids[task].append(row["seq_id"])
                for name, m in clip_moments.items():
                    self.moments[task][name].add(m)


def build_releases(inputs: dict[str, str | os.PathLike], out_dir: str | os.PathLike,
                   config: ReleaseConfig, force: bool = False) -> dict[str, ReleaseManifest]:
    """Write ``out_dir``/InterAct and ``out_dir``/InterAct-X from source -> split folder.

    ``out_dir`` is checked first (`check_output_dir`; ``force`` replaces another stage's output)."""
    check_output_dir(out_dir, "release", inputs=inputs.values(), force=force)
    sources = [open_source(name, inputs[name]) for name in sorted(inputs)]
    good = [s for s in sources if s.ok]
    arrays = reference_layout({s.name: (s.arrays, len(s.rows)) for s in good})
    statics = reference_layout({s.name: (s.static_layout(), len(s.rows)) for s in good})
    for s in good:
        s.error = (layout_mismatch(s.arrays, arrays, f"{s.path / FRAMES}: frame arrays")
                   or layout_mismatch(s.static_layout(), statics, f"{s.path}/statics.zarr: per-clip statics"))
    good = [s for s in sources if s.ok]
    object_keys = release_keys({s.name: set(s.objects) | {r["object"] for r in s.rows} for s in good})
    subject_keys = release_keys({s.name: {r["subject"] for r in s.rows} | _template_subjects(s) for s in good})
    types, dropped = passthrough_types({s.name: s.reader.index.schema for s in good})
    keep = set(types)
    norm = {a: shape for a, shape in arrays.items() if any(fnmatch.fnmatchcase(a, p) for p in config.normalise)}
    notes = list(config.notes)
    notes += [f"release.normalise pattern {p!r} matches no frame array" for p in config.normalise
              if not any(fnmatch.fnmatchcase(a, p) for a in arrays)]

    out_dir = Path(out_dir)
    with atomic_dir(out_dir, stage="release", inputs=inputs.values(), force=force) as tmp:
        with (StageWriter(tmp / INTERACT, "release", INTERACT, synthetic=config.synthetic) as w_cap,
              StageWriter(tmp / INTERACT_X, "release", INTERACT_X, synthetic=config.synthetic) as w_all):
            cap, allx = _Release(INTERACT, w_cap, norm), _Release(INTERACT_X, w_all, norm)
            for s in sources:
                cap.n_input.setdefault(s.name, 0)
                allx.n_input.setdefault(s.name, 0)
                if not s.ok:
                    _reject_source(s, cap, allx, config.on_error)
            tasks = [(s, r) for s in good for r in s.rows]
            clips = SerialExecutor(config.progress).map(
                lambda t: _load_clip(t[0], t[1], object_keys, subject_keys, keep, arrays, norm),
                tasks, "release")
            for outcome in clips:
                s, raw = outcome.item
                releases = [cap, allx] if raw.get("origin") != "augmented" else [allx]
                if raw.get("origin") == "augmented":
                    cap.count_in(s.name)
                    cap.exclude(s.name)
                for rel in releases:
                    rel.count_in(s.name)
                if not outcome.ok:
                    reason = f"{type(outcome.error).__name__}: {outcome.error}"
                    if config.on_error == "fail":
                        raise ReleaseFailed(f"release: {raw.get('seq_id')} ({s.path}): {reason}")
                    for rel in releases:
                        rel.reject(s.name, str(raw.get("seq_id")), reason, file=str(s.path))
                    continue
                row, frames, seq_statics, clip_moments, hands = outcome.value
                for rel in releases:
                    rel.add(s.name, row, frames, seq_statics, clip_moments, hands)
            w_cap.n_input = sum(cap.n_input.values()) - sum(cap.excluded.values())
            w_all.n_input = sum(allx.n_input.values())
            for w in (w_cap, w_all):
                for s in good:
                    for name, value in sorted(s.objects.items()):
                        w.add_object(object_keys[(s.name, name)], value,
                                     {"source": s.name, "name": name})
                    for key, value in sorted(s.shared_statics.items()):
                        w.add_static(_static_key(s.name, key, subject_keys), value)
        manifests = {}
        for rel in (cap, allx):
            folder = tmp / rel.name
            table = typed_index(read_table(folder / SEQUENCES), types)
            write_table(table, folder / SEQUENCES)
            normalisation = _write_normalisation(rel, folder, config.std_floor)
            manifest = _manifest(rel, folder, sources, object_keys, subject_keys, dropped, normalisation,
                                 notes, config)
            (folder / MANIFEST).write_text(manifest.model_dump_json(indent=2) + "\n")
            manifests[rel.name] = manifest
    return manifests


def _template_subjects(s: SourceInput) -> set[str]:
    return {k.split("/", 1)[1] for k in s.shared_statics if k.startswith("v_template/")}


def _static_key(source: str, key: str, subject_keys: dict[tuple[str, str], str]) -> str:
    """v_template/<subject> -> v_template/<subject's release key>; others get the source."""
    group, _, name = key.rpartition("/")
    if group == "v_template":
        return f"v_template/{subject_keys[(source, name)]}"
    return f"{group}/{source}{SEPARATOR}{name}" if group else f"{source}{SEPARATOR}{name}"


def _reject_source(s: SourceInput, cap: _Release, allx: _Release, on_error: str) -> None:
    if on_error == "fail":
        raise ReleaseFailed(f"release: source {s.name}: {s.error}")
    origin = {r["seq_id"]: r.get("origin") for r in s.rows}
    for item in s.items:
        targets = [allx] if origin.get(item) == "augmented" else [cap, allx]
        if origin.get(item) == "augmented":
            cap.count_in(s.name)
            cap.exclude(s.name)
        for rel in targets:
            rel.count_in(s.name)
            rel.reject(s.name, item, f"source {s.name} not released: {s.error}", file=str(s.path))


def _load_clip(s: SourceInput, raw: dict, object_keys, subject_keys, keep: set[str],
               arrays: dict[str, tuple[int, ...]], norm: dict[str, tuple[int, ...]]):
    """(release row, frames, statics, train moments per normalised array, hands move) of a clip."""
    if raw["source"] != s.name or not str(raw["seq_id"]).startswith(f"{s.name}/"):
        raise ValueError(f"{s.path / SEQUENCES}: field 'seq_id'/'source' = {raw['seq_id']!r}/{raw['source']!r}; "
                         f"expected '{s.name}/<native name>' of source {s.name!r}")
    if raw["object"] not in s.objects:
        raise ValueError(f"{s.path}/objects.zarr: field 'object' = {raw['object']!r} has no template; "
                         f"expected one of {sorted(s.objects)}")
    row = release_row(raw, object_keys[(s.name, raw["object"])], subject_keys[(s.name, raw["subject"])], keep)
    frames = {name: _read_array(s, raw["seq_id"], name) for name in sorted(arrays)}
    for name, value in frames.items():
        if not np.all(np.isfinite(value)):
            bad = int(np.flatnonzero(~np.isfinite(value).reshape(len(value), -1).all(axis=1))[0])
            raise ValueError(f"{s.path / FRAMES}: field '{name}' holds NaN or Inf (first at clip frame {bad}); "
                             f"expected finite values")
    seq_statics = {}
    if s.seq_statics:
        if raw["seq_id"] not in s.statics_row:
            raise ValueError(f"{s.path}/statics.zarr: no statics for {raw['seq_id']!r} in its seq_ids")
        i = s.statics_row[raw["seq_id"]]
        seq_statics = {name: arr[i] for name, arr in s.seq_statics.items()}
    hands = any(name in frames and len(frames[name]) > 1 and float(np.ptp(frames[name], axis=0).max()) > HAND_STILL
                for name in HAND_ARRAYS)
    return row, frames, seq_statics, {n: moments(frames[n]) for n in norm}, hands


def _read_array(s: SourceInput, seq_id: str, name: str) -> np.ndarray:
    try:
        return s.reader.frames(seq_id, [name])[name]
    except Exception as err:  # a damaged shard fails in many ways (decoder errors, absurd sizes)
        raise ValueError(f"{s.path / FRAMES / name}: frames of {seq_id} cannot be read "
                         f"({type(err).__name__}: {err or 'damaged shard'}); expected an intact Zarr v3 shard") from err


def _write_normalisation(rel: _Release, folder: Path, floor: float) -> dict[str, NormalisationInfo]:
    """normalisation/<task>.npz: per array '<name>/mean', '<name>/std' (float64, population std
    floored at ``floor``), 'n_frames', 'n_clips', 'std_floor' and the train 'seq_ids'."""
    (folder / NORMALISATION).mkdir()
    info = {}
    for task in TASKS:
        arrays: dict[str, np.ndarray] = {}
        n_frames = 0
        for name, acc in sorted(rel.moments[task].items()):
            mean, std = acc.result(floor)
            arrays[f"{name}/mean"], arrays[f"{name}/std"] = mean, std
            n_frames = acc.count
        ids = rel.train_ids[task]
        arrays.update(n_frames=np.int64(n_frames), n_clips=np.int64(len(ids)), std_floor=np.float64(floor),
                      seq_ids=np.array(ids, dtype=np.str_) if ids else np.zeros(0, dtype="<U1"))
        file = f"{NORMALISATION}/{task}.npz"
        write_npz(folder / file, arrays)
        info[task] = NormalisationInfo(file=file, n_clips=len(ids), n_frames=n_frames,
                                       arrays=sorted(rel.moments[task]))
    return info


def _manifest(rel: _Release, folder: Path, sources: list[SourceInput], object_keys, subject_keys,
              dropped: dict[str, str], normalisation: dict[str, NormalisationInfo], notes: list[str],
              config: ReleaseConfig) -> ReleaseManifest:
    stage = StageManifest.model_validate_json((folder / MANIFEST).read_text())
    per_source = {}
    for s in sources:
        rows = [r for r in rel.rows if r["source"] == s.name]
        per_source[s.name] = SourceCounts(
            **table_counts(rows, rel.hands.get(s.name, False)), n_input=rel.n_input.get(s.name, 0),
            n_rejected=rel.rejected.get(s.name, 0), n_excluded=rel.excluded.get(s.name, 0),
            readable=s.reader is not None, input_hash=s.input_hash)
    objects = sorted((ReleasedObject(key=k, source=src, name=n) for (src, n), k in object_keys.items()
                      if k in stage.objects), key=lambda o: o.key)
    kind = ("captured (mocap) clips only" if rel.name == INTERACT
            else "captured (mocap) and augmented clips")
    synthetic = ("SYNTHETIC: built from the toolkit's procedural fixtures and synthetic body models, "
                 "not captured data. " if config.synthetic else "")
    rel_notes = list(notes)
    rel_notes += [f"task {t}: no train clip; its normalisation statistics are NaN"
                  for t, i in normalisation.items() if i.n_clips == 0]
    return ReleaseManifest(
        **stage.model_dump(), name=rel.name, dataset_version=config.version,
        description=f"{synthetic}{rel.name} {config.version}: {kind} of {', '.join(s.name for s in sources)}.",
        sources=[s.name for s in sources], totals=totals(rel.rows, any(rel.hands.values())),
        per_source=per_source, splits=split_table(rel.rows, TASKS), actions=action_table(rel.rows),
        object_list=objects, object_keys="objects.zarr groups and the index column `object`: "
        + RULE.format(column="object"),
        subject_keys="the index column `subject` and statics.zarr v_template/<subject>: "
        + RULE.format(column="subject"),
        quality={s.name: config.quality.get(s.name) for s in sources}, normalisation=normalisation,
        std_floor=config.std_floor, marker_sets=dict(config.marker_sets), params_hash=config.params_hash,
        dropped_columns=dropped, notes=rel_notes,
    )
