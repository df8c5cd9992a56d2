"""Stage ``markers@<source>``: 77 markers, joints and interaction features for every clip,
plus object assets (surface points, BPS, SDF grid); ``interact markers correspond``."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import torch
import typer

from pipeline.body.correspond import correspond, correspondence_error, load_correspondence
from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import BodyModelError, body_layer, check_body_models
from pipeline.exec.stage_loop import (
    SequenceResult,
    SequenceTask,
    StageFailed,
    load_sequence,
    run_sequence_stage,
)
from pipeline.features.derived import clip_derived, derived_config
from pipeline.geometry.bps import bps_basis, load_bps_basis
from pipeline.objects.assets import AssetConfig, object_assets
from pipeline.store import StageRefused
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    console,
    executor_from,
    fail,
    open_input,
    params_or_exit,
    print_counts,
    write_metrics,
)

app = typer.Typer(
    help="Stage markers@<source> (`interact markers --source S`) and marker tools (`interact markers correspond`).",
)


def markers_worker(task: SequenceTask) -> SequenceResult:
    row, frames, statics = load_sequence(task)
    arrays, canonical = clip_derived(frames, row, statics, task.config, task.in_dir)
    return SequenceResult(outputs=[(row, {**frames, **arrays}, {**statics, **canonical})])


def _basis(params) -> np.ndarray:
    m = params.markers
    if m.bps_basis is not None:
        return load_bps_basis(m.bps_basis, n=None).double().numpy()
    return bps_basis(m.bps_points, seed=params.seed).double().numpy()


def _correspondence_metric(params) -> dict:
    root, m = params.body_models.root, params.markers
    try:
        h = body_layer(root, "smplh", "neutral", num_betas=16, dtype=torch.float64)
        x = body_layer(root, "smplx", "neutral", num_betas=16, dtype=torch.float64)
    except BodyModelError as err:
        return {"correspondence": None, "why": str(err)}
    mean, worst = correspondence_error(h, x, load_marker_set(m.sets["smplh"], root).ids,
                                       load_marker_set(m.sets["smplx"], root).ids, m.correspondence_poses)
    return {"correspondence_mean_m": mean, "correspondence_max_m": worst,
            "correspondence_poses": m.correspondence_poses}


@app.callback(invoke_without_command=True)
def markers(
    ctx: typer.Context,
    source: str | None = typer.Option(None, "--source", "-s", help="Which source (runs the stage)."),
    in_dir: Path | None = typer.Option(None, "--in", help="Input (default: data/align/<source>)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Output (default: data/markers/<source>)."),
    force: bool = FORCE_OPTION,
    metrics: Path | None = typer.Option(None, help="Metrics file (default: metrics/markers/<source>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Markers (N,77,3), joints (N,52,3) and interaction features per clip; object assets."""
    if ctx.invoked_subcommand is not None:
        return
    if source is None:
        fail("interact markers: give --source S to run the stage, or a subcommand (see --help)", 2)
    params = params_or_exit(params_path)
    m = params.markers
    reader, src, out = open_input(params, "markers", "align", source, in_dir, out_dir, force)  # before the object assets
    # every (family, gender) the clips use, up front: a missing model stops the stage once
    used = zip(reader.index.column("body_model").to_pylist(), reader.index.column("gender").to_pylist(), strict=True)
    try:
        check_body_models(params.body_models.root, used)
    except BodyModelError as err:
        fail(str(err))
    for family, name in sorted(m.sets.items()):  # a set that is absent stops the stage before any work
        try:
            load_marker_set(name, params.body_models.root)
        except ValueError as err:
            fail(f"markers.sets.{family}: {err}")
    basis = _basis(params)
    acfg = AssetConfig(n_points=m.object_points, seed=params.seed, sdf_spacing=m.sdf_spacing,
                       sdf_padding=m.sdf_padding)
    objects, bad_objects = {}, {}
    for name, arrays in sorted(reader.objects().items()):
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                assets = object_assets(arrays["vertices"], arrays["faces"], basis, acfg, name, m.cache_dir)
            for w in caught:
                console.print(f"[yellow]warning:[/yellow] {w.message}", highlight=False)
            objects[name] = {**arrays, **assets}
        except ValueError as err:
            bad_objects[name] = str(err)
    for why in bad_objects.values():
        console.print(f"[yellow]rejected object[/yellow] {why}", highlight=False)
    config = derived_config(params, reader, objects)
    try:
        writer = run_sequence_stage(
            stage="markers", source=source, in_dir=src, out_dir=out, worker=markers_worker,
            executor=executor_from(params), config=config, on_error=params.on_error, objects=objects,
            force=force,
            skip={sid: f"object {obj!r} rejected: {bad_objects[obj]}"
                  for sid, obj in zip(reader.seq_ids, reader.index.column("object").to_pylist(), strict=True)
                  if obj in bad_objects},
        )
    except (StageFailed, StageRefused, BodyModelError) as err:
        fail(str(err))
    report = {"source": source, "clips": writer.n_sequences, "rejected": writer.n_rejected,
              "synthetic": params.synthetic, **_correspondence_metric(params)}
    write_metrics(metrics or Path("metrics") / "markers" / f"{source}.json", report)
    print_counts(writer)


@app.command("correspond")
def correspond_cmd(
    body_models: Path | None = typer.Option(None, help="Folder with smplh/ and smplx/ models (default: body_models.root)."),
    smplh_set: str = typer.Option("smplh", help="SMPL-H marker set: a name or a .json path."),
    gender: str = typer.Option("neutral", help="Which gender's models to pair."),
    correspondence: Path | None = typer.Option(None, help="Official SMPL-H->SMPL-X correspondence (.npz, 10475x6890)."),
    poses: int = typer.Option(256, help="Random poses for the error figure."),
    out: Path | None = typer.Option(None, help="Write the derived SMPL-X marker set here (.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Derive SMPL-X marker ids from a SMPL-H set and report the marker-to-marker error."""
    root = body_models or params_or_exit(params_path).body_models.root
    try:
        h = body_layer(root, "smplh", gender, num_betas=16, dtype=torch.float64)
        x = body_layer(root, "smplx", gender, num_betas=16, dtype=torch.float64)
    except BodyModelError as err:
        fail(str(err))
    try:
        source = load_marker_set(smplh_set, root)
    except ValueError as err:
        fail(str(err))
    matrix = load_correspondence(correspondence) if correspondence else None
    report = correspond(h, x, source.ids, correspondence=matrix, n_poses=poses)
    console.print(f"marker-to-marker error over {poses} poses: mean {report.mean_error * 1000:.2f} mm, "
                  f"max {report.max_error * 1000:.2f} mm")
    if out:
        doc = {"family": "smplx", "description": f"derived from {smplh_set} by `interact markers correspond`",
               "ids": report.smplx_ids.tolist(), "names": list(source.names),
               "roles": {k: v.tolist() for k, v in source.roles.items()}}
        out.write_text(json.dumps(doc, indent=1) + "\n")
        console.print(f"wrote {out}")
