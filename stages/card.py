"""Stage ``card``: the data card of the releases (data/card/index.html and its PNG figures)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from pipeline.body.models import BodyModelError
from pipeline.render.card import CardConfig, write_card
from pipeline.store import StageRefused
from stages.common import (
    FORCE_OPTION,
    PARAMS_OPTION,
    console,
    elapsed,
    fail,
    params_or_exit,
    stage_dir,
)


def card(
    in_dir: Path | None = typer.Option(None, "--in", help="Folder with InterAct/ and InterAct-X/ (default: data/release)."),
    quality: Path | None = typer.Option(None, "--quality", help="Per-source quality figures <source>.json "
                                        "(default: release.quality_dir, metrics/quality)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Card folder (default: data/card)."),
    samples: int = typer.Option(8, min=0, help="Sample clips in the thumbnail strip."),
    thumb_size: int = typer.Option(160, min=32, max=1024, help="Pixels per thumbnail frame (square)."),
    force: bool = FORCE_OPTION,
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Write the data card: Table 1 per source and release, action and clip-length
    histograms, quality raw/corrected/augmented, sample clips rendered from the shards.
    Open <out>/index.html in a browser; card.json has the same numbers."""
    params = params_or_exit(params_path)
    release = in_dir or stage_dir(params, "release")
    release_params = getattr(params, "release", None)
    quality = quality or getattr(release_params, "quality_dir", Path("metrics/quality"))
    out = out_dir or stage_dir(params, "card")
    for name in ("InterAct", "InterAct-X"):
        if not (release / name / "manifest.json").is_file():
            fail(f"{release / name}: no release here (manifest.json missing); run `interact release` first")
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True, disable=not params.executor.progress) as bar:
        task = bar.add_task("card: sample clips", total=samples)
        try:
            result = write_card(release, quality, out, params.body_models.root,
                                CardConfig(seed=params.seed, samples=samples, thumb_size=thumb_size),
                                progress=lambda seq_id: bar.update(task, advance=1, description=f"card: {seq_id}"),
                                force=force)
        except (BodyModelError, StageRefused, ValueError, KeyError) as err:
            fail(str(err))
    totals = {r["dataset"]: r for r in result["table"] if r["kind"] == "release"}
    console.print(f"card: {totals['InterAct']['clips']} InterAct / {totals['InterAct-X']['clips']} InterAct-X "
                  f"clips, {len(result['samples'])} sample clips{', SYNTHETIC' if result['synthetic'] else ''}"
                  f" -> {out / 'index.html'} {elapsed()}")
