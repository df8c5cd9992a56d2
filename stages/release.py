"""Stage ``release``: data/split/<source> for every enabled source -> data/release/InterAct
(captured clips) and data/release/InterAct-X (captured + augmented)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import typer

from pipeline.release.build import (
    INTERACT,
    INTERACT_X,
    ReleaseConfig,
    ReleaseFailed,
    build_releases,
)
from pipeline.release.inputs import load_quality
from pipeline.store import StageRefused
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    fail,
    params_or_exit,
    print_counts,
    stage_dir,
    write_metrics,
)


def _params_hash(params) -> str:
    """sha256 of exactly the params this stage reads (the dvc.yaml `params` of release)."""
    read = {"release": params.release.model_dump(mode="json"), "synthetic": params.synthetic,
            "on_error": params.on_error, "sources": sorted(params.sources)}
    return hashlib.sha256(json.dumps(read, sort_keys=True).encode()).hexdigest()


def release(
    in_dir: Path | None = typer.Option(None, "--in", help="Folder holding <source>/ split outputs (default: data/split)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Release folder (default: data/release); gets InterAct/ and InterAct-X/."),
    metrics: Path = typer.Option(Path("metrics/release.json"), help="Headline counts of both releases (JSON)."),
    force: bool = FORCE_OPTION,
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Merge every enabled source's split shards into the InterAct and InterAct-X releases.

    Each release is a contract folder (sequences.parquet, frames.zarr, statics.zarr,
    objects.zarr, rejects.parquet) with manifest.json (counts per source, objects, quality
    figures, hashes) and normalisation/<task>.npz (train-split mean/std per frame array).
    """
    params = params_or_exit(params_path)
    r = params.release
    src = in_dir or stage_dir(params, "split")
    out = out_dir or stage_dir(params, "release")
    quality, notes = load_quality(r.quality_dir, list(params.sources))
    config = ReleaseConfig(version=r.version, normalise=tuple(r.normalise), std_floor=r.std_floor,
                           synthetic=params.synthetic, params_hash=_params_hash(params),
                           marker_sets=dict(params.markers.sets), quality=quality,
                           notes=tuple(notes), on_error=params.on_error, progress=params.executor.progress)
    try:
        manifests = build_releases({s: src / s for s in params.sources}, out, config, force=force)
    except (ReleaseFailed, StageRefused) as err:
        fail(str(err))
    report = {"synthetic": params.synthetic, "dataset_version": r.version}
    for name in (INTERACT, INTERACT_X):
        m = manifests[name]
        t = m.totals
        report[name] = {"clips": t.clips, "captured": t.captured, "augmented": t.augmented, "frames": t.frames,
                        "hours": round(t.hours, 6), "texts": t.texts, "objects": t.objects,
                        "subjects": t.subjects, "rejected": m.n_rejected}
        print_counts(m, out / name, detail=f"{t.clips} clips ({t.augmented} augmented), {t.hours:.3f} h, "
                                           f"{t.texts} texts, {t.objects} objects")
    write_metrics(metrics, report)
