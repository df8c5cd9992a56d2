"""Stages ``synth-bodies`` and ``synth-sources``: the built-in SYNTHETIC fixture build.

They stand in for licensed material (SMPL-H/SMPL-X model files, the seven datasets): the
body models are written in smplx's file format, the sources in each release's native
layout, so that every later stage runs its real loading code on them.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path

import typer

from pipeline.store.atomic import atomic_dir
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    console,
    elapsed,
    fail,
    params_or_exit,
    refusals,
)


def _require_generator() -> None:
    """Stop with the install command where the fixture generator's extra is absent (an
    install for the real dataset: ``pip install -e .``)."""
    from pipeline.synth import missing_modules

    missing = missing_modules()
    if missing:
        fail(f"the SYNTHETIC fixture generator needs the 'synth' extra ({', '.join(missing)} not "
             "installed): pip install -e '.[synth]'")


def synth_bodies(
    out_dir: Path | None = typer.Option(None, "--out", help="Output folder (default: synth.bodies_dir)."),
    force: bool = FORCE_OPTION,
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Write SYNTHETIC SMPL-H and SMPL-X body models (smplx layout, male/female/neutral) and
    their 77-marker sets (synthetic_smplh.json, synthetic_smplx.json beside them)."""
    params = params_or_exit(params_path)
    _require_generator()
    from pipeline.synth.bodies import write_body_models

    out = out_dir or params.synth.bodies_dir
    with refusals(), atomic_dir(out, stage="synth-bodies", force=force) as tmp:
        written = write_body_models(tmp, seed=params.synth.seed)
    models = [k for k in written if "/" in k]
    sets = [k for k in written if k.startswith("synthetic_")]
    console.print(f"synth-bodies: {len(models)} SYNTHETIC body models, marker sets {', '.join(sets)} -> {out} {elapsed()}")


def synth_sources(
    out_dir: Path | None = typer.Option(None, "--out", help="Output folder (default: synth.sources_dir)."),
    force: bool = FORCE_OPTION,
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Write SYNTHETIC clips of every enabled source in that source's native layout.

    Each source gets <out>/<source>/ exactly as its release lies on disk (artifacts of the
    source's kind injected, magnitudes recorded), and <out>/truth/<source>/ holds the clean
    clips at 30 fps in the data contract, to score later stages against.
    """
    params = params_or_exit(params_path)
    _require_generator()
    import json

    import numpy as np

    from pipeline.store import StageWriter
    from pipeline.synth.artifacts import ARTIFACT_PROFILES, inject_artifacts
    from pipeline.synth.motions import fixture_clips
    from pipeline.synth.native import carried, write_source
    from pipeline.synth.objects import chair_parts, object_mesh

    bodies, cfg = params.synth.bodies_dir, params.synth
    if not (bodies / "smplx").is_dir():
        fail(f"{bodies}: no synthetic body models; run `interact synth-bodies` first")
    out = out_dir or cfg.sources_dir
    with refusals(), atomic_dir(out, stage="synth-sources", inputs=[bodies], force=force) as tmp:
        for source in sorted(params.sources):
            fps = import_module(f"pipeline.synth.native.{source}").FPS
            specs = fixture_clips(source, scale=cfg.scale, seed=cfg.seed)
            scenes = [spec.sample_scene(fps, bodies) for spec in specs]
            captured = [
                carried(source, inject_artifacts(s.clip, ARTIFACT_PROFILES[source], seed=cfg.seed + i, contacts=s)
                        if cfg.artifacts else s.clip, bodies)
                for i, s in enumerate(scenes)
            ]
            names = sorted({c.object_name for c in captured})
            objects = {n: chair_parts(n) if source == "chairs" else object_mesh(source, n) for n in names}
            written = write_source(source, captured, objects, bodies, tmp / source)
            native = {w.clip: w for w in written}
            with StageWriter(tmp / "truth" / source, "synth-truth", source, synthetic=True) as truth:
                truth.n_input = len(specs)
                for spec, clip in zip(specs, captured, strict=True):
                    clean = carried(source, spec.sample(30.0, bodies), bodies)
                    w = native[clip.name]
                    row = dict(seq_id=f"{source}/{w.native_name}", source=source, subject=clean.subject,
                               object=clean.object_name, gender=clean.gender, body_model=clean.body_model,
                               fps=30.0, n_frames=clean.n_frames, clip_name=clean.name, text=[clean.text],
                               action=clean.action, artifacts=json.dumps(clip.artifacts, sort_keys=True),
                               files=list(w.files))
                    frames = {
                        "body/transl": clean.transl, "body/global_orient": clean.global_orient,
                        "body/body_pose": clean.body_pose, "body/left_hand_pose": clean.left_hand_pose,
                        "body/right_hand_pose": clean.right_hand_pose,
                        "object/rotation": clean.object_rotation, "object/translation": clean.object_translation,
                        "time": np.arange(clean.n_frames) / 30.0,
                    }
                    truth.add_sequence(row, frames, {"betas": np.asarray(clean.betas, dtype=np.float32)})
                for n in names:
                    mesh = object_mesh(source, n)
                    truth.add_object(n, {"vertices": np.asarray(mesh.vertices, np.float32),
                                         "faces": np.asarray(mesh.faces, np.int64)})
            console.print(f"synth-sources {source}: {len(captured)} SYNTHETIC clips at {fps:g} fps")
    console.print(f"synth-sources -> {out} {elapsed()}")


def synth_preview(
    out: Path = typer.Option(Path("synthetic_preview.png"), "--out", help="PNG to write."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Draw one SYNTHETIC clip per source (body and object at a few frames) to a PNG."""
    params = params_or_exit(params_path)
    _require_generator()
    from pipeline.synth.preview import render_fixture_preview

    bodies = params.synth.bodies_dir
    if not (bodies / "smplx").is_dir():
        fail(f"{bodies}: no synthetic body models; run `interact synth-bodies` first")
    path = render_fixture_preview(bodies, out, seed=params.synth.seed)
    console.print(f"synth-preview -> {path}")
