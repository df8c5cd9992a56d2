"""Stage ``hand-limits``: the hand step's range-of-motion prior, estimated from the aligned
sources with captured hands (``hand_limits.sources``; GRAB in a real build, as the paper
does), written where ``correct.hand_limits`` reads it."""

from __future__ import annotations

import os
from pathlib import Path

import typer

from pipeline.optim.hand_limits import hand_limits_from_stages, save_hand_limits
from stages.common import PARAMS_OPTION, console, elapsed, fail, params_or_exit, stage_dir


def hand_limits(
    out: Path | None = typer.Option(None, "--out", help="Limits file (default: hand_limits.out)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Estimate per-joint finger limits from data/align/<source> of each of hand_limits.sources.

    Per axis-angle component of each hand joint: the hand_limits.percentile and
    100 - percentile percentiles over every frame, widened by hand_limits.margin
    radians. The file names its sources (SYNTHETIC when they are).
    """
    params = params_or_exit(params_path)
    cfg = params.hand_limits
    unknown = [s for s in cfg.sources if s not in params.sources]
    if unknown:
        fail(f"{params_path}: hand_limits.sources names {unknown}, which are not enabled sources "
             f"({sorted(params.sources)}); list sources with captured hands (GRAB)")
    folders = [stage_dir(params, "align", s) for s in cfg.sources]
    missing = [str(f) for f in folders if not f.is_dir()]
    if missing:
        fail(f"hand-limits: no aligned output in {missing}; run `interact align --source <source>` first")
    try:
        limits = hand_limits_from_stages(folders, cfg.percentile, cfg.margin)
    except (FileNotFoundError, KeyError, ValueError) as err:
        fail(f"hand-limits: {err}")
    path = out or cfg.out
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    save_hand_limits(limits, tmp)
    os.replace(tmp, path)  # a killed run leaves the previous file or none, never half of one
    console.print(f"hand-limits: {limits.n_frames} frames of {', '.join(cfg.sources)} -> {path} {elapsed()}")
