"""`interact render <seq_id>`: an MP4 or GIF of one clip from any stage's shards."""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np
import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from pipeline.body.models import BodyModelError
from pipeline.render import View, clip_geometry, render_clip, write_video
from pipeline.store import StageReader
from stages.common import PARAMS_OPTION, console, fail, params_or_exit, stage_dir

RELEASE_DEFAULT = "InterAct-X"   # captured + augmented: every released clip


def render(
    seq_id: str = typer.Argument(..., help="The clip, e.g. grab/s1_mug_drink_1_0 (see `interact inspect`)."),
    in_dir: Path | None = typer.Option(None, "--in", help="A stage output folder holding the clip "
                                       "(default: data/release/InterAct-X, or --stage/--source)."),
    stage: str | None = typer.Option(None, "--stage", help="Read data/<stage>/<source>/ instead, e.g. markers."),
    source: str | None = typer.Option(None, "--source", "-s", help="With --stage: the source folder "
                                      "(default: the seq_id's prefix; for --stage release, InterAct-X)."),
    out: Path | None = typer.Option(None, "--out", help="Video to write, .mp4 or .gif (default: <clip>.mp4 here)."),
    fps: float | None = typer.Option(None, help="Frames per second of the video (default: the clip's)."),
    size: str = typer.Option("480x360", help="WIDTHxHEIGHT in pixels."),
    frames: str | None = typer.Option(None, "--frames", help="Clip frames a:b (b excluded; either may be "
                                      "left out), e.g. 0:90. Default: all."),
    every: int = typer.Option(1, min=1, help="Draw every n-th frame (the video then plays at fps/n unless --fps)."),
    supersample: int = typer.Option(2, min=1, max=4, help="Anti-aliasing: draw at n times the size and "
                                    "shrink (1 is about 3x faster, with jagged edges)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Render one clip (body mesh + object over a ground plane, camera following the person)
    to MP4 or GIF. Software rendering: needs no display and no GPU."""
    if fps is not None and not fps > 0:  # `not >` also refuses nan
        fail(f"--fps {fps:g}: expected frames per second above 0 (leave it out for the clip's own rate)", 2)
    params = params_or_exit(params_path)
    folder = _folder(params, seq_id, in_dir, stage, source)
    try:
        reader = StageReader(folder)
    except FileNotFoundError as err:
        fail(str(err))
    if seq_id not in set(reader.seq_ids):
        close = difflib.get_close_matches(seq_id, reader.seq_ids, n=5, cutoff=0.3) or reader.seq_ids[:5]
        fail(f"{folder}: no clip {seq_id!r} among its {len(reader.seq_ids)} clips; close ids: "
             f"{', '.join(close) or '(the folder is empty)'}")
    width, height = _size(size)
    n_frames = int(reader.row(seq_id)["n_frames"])
    idx = np.arange(*_window(frames, n_frames))[::every]
    if idx.size == 0:
        fail(f"--frames {frames}: selects no frame of {seq_id} ({n_frames} frames)")
    out = out or Path(seq_id.replace("/", "_") + ".mp4")
    if out.suffix.lower() not in (".mp4", ".gif"):
        fail(f"--out {out}: expected a .mp4 or .gif file name")
    try:
        geometry = clip_geometry(reader, seq_id, params.body_models.root, idx)
    except BodyModelError as err:
        fail(str(err))
    rate = fps or geometry.fps / every
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=console, transient=True) as bar:
        task = bar.add_task(f"render {seq_id}", total=len(idx))

        def counted():
            for image in render_clip(geometry, View(width=width, height=height, supersample=supersample)):
                bar.advance(task)
                yield image

        written = write_video(counted(), out, rate)
    console.print(f"render {seq_id}: {written} frames, {width}x{height} at {rate:g} fps -> {out}")


def _folder(params, seq_id: str, in_dir: Path | None, stage: str | None, source: str | None) -> Path:
    if in_dir is not None:
        if stage or source:
            fail("give either --in DIR or --stage/--source, not both", 2)
        return in_dir
    if stage is None:
        if source:
            fail("--source needs --stage (e.g. --stage markers --source grab)", 2)
        return stage_dir(params, "release", RELEASE_DEFAULT)
    if source is None:
        source = RELEASE_DEFAULT if stage == "release" else seq_id.partition("/")[0]
    return stage_dir(params, stage, source)


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        fail(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 480x360", 2)
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        fail(f"--size {text!r}: width and height must be 16..4096 pixels", 2)
    return w, h


def _window(text: str | None, n: int) -> tuple[int, int]:
    """Frames a:b of ``text`` within a clip of ``n`` frames (negative counts from the end)."""
    if text is None:
        return 0, n
    a, sep, b = text.partition(":")
    try:
        start = int(a) if a.strip() else 0
        stop = int(b) if b.strip() else n
    except ValueError:
        start = stop = None
    if not sep or start is None:
        fail(f"--frames {text!r}: expected a:b, e.g. 0:90 (either end may be left out)", 2)
    start, stop = (v + n if v < 0 else v for v in (start, stop))
    return max(0, min(start, n)), max(0, min(stop, n))
