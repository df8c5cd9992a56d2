"""Stages ``synth-bodies`` and ``synth-sources``: the built-in SYNTHETIC fixture build.

They stand in for licensed material (SMPL-H/SMPL-X model files, the seven datasets): the
body models are written in smplx's file format, the sources in each release's native
layout, so that every later stage runs its real loading code on them.
"""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.store.atomic import atomic_dir
from stages.common import PARAMS_OPTION, console, params_or_exit


def synth_bodies(
    out_dir: Path | None = typer.Option(None, "--out", help="Output folder (default: synth.bodies_dir)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Write SYNTHETIC SMPL-H and SMPL-X body models (smplx layout, male/female/neutral)."""
    params = params_or_exit(params_path)
    out = out_dir or params.synth.bodies_dir
    with atomic_dir(out) as tmp:
        written = synth_write_bodies(tmp, params.synth.seed)
    console.print(f"synth-bodies: {len(written) - 1} SYNTHETIC body models -> {out}")


def synth_write_bodies(root: Path, seed: int) -> dict[str, Path]:
    from pipeline.synth.bodies import write_body_models

    return write_body_models(root, seed=seed)
