"""`interact render <seq_id>`: an MP4 or GIF of one clip from any stage's shards;
`interact render --predictions FILE`: one sample of a predictions file (`interact sample`'s)."""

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
    seq_id: str | None = typer.Argument(None, help="The clip, e.g. grab/s1_mug_drink_1_0 (see `interact "
                                        "inspect`); leave it out with --predictions."),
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
    predictions: Path | None = typer.Option(None, "--predictions", help="Draw a predictions file's sample "
                                            "instead (its 77 markers and its object), e.g. `interact sample`'s."),
    sample: int = typer.Option(0, "--sample", min=0, help="With --predictions: which of its samples."),
    release: Path | None = typer.Option(None, "--release", help="With --predictions: the release its samples "
                                        "were cut from (default: data/release/<train.release>)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Render one clip (body mesh + object over a ground plane, camera following the person)
    to MP4 or GIF; or, with --predictions, a generated sample (markers + object). Software
    rendering: needs no display and no GPU."""
    if fps is not None and not fps > 0:  # `not >` also refuses nan
        fail(f"--fps {fps:g}: expected frames per second above 0 (leave it out for the clip's own rate)", 2)
    params = params_or_exit(params_path)
    if predictions is not None:
        if seq_id is not None or in_dir is not None or stage or source:
            fail("--predictions draws the clip its file names, from --release: give no seq_id, --in, --stage "
                 "or --source with it", 2)
        _render_sample(params, predictions, sample, release, out, fps, size, frames, every, supersample)
        return
    if seq_id is None:
        fail("give the clip to render (a seq_id, see `interact inspect`) or --predictions FILE", 2)
    if release is not None or sample:
        fail("--release and --sample go with --predictions", 2)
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
    written = _write(geometry, View(width=width, height=height, supersample=supersample), None, out, rate,
                     f"render {seq_id}")
    console.print(f"render {seq_id}: {written} frames, {width}x{height} at {rate:g} fps -> {out}")


def _render_sample(params, predictions: Path, sample: int, release: Path | None, out: Path | None,
                   fps: float | None, size: str, frames: str | None, every: int, supersample: int) -> None:
    from pipeline.bench.scoring.predictions import PredictionsError  # here: these load torch
    from pipeline.render.predicted import read_sample, sample_caption, sample_geometry

    release = release or stage_dir(params, "release", params.train.release)
    width, height = _size(size)
    out = out or predictions.with_name(f"{predictions.stem}-{sample}.mp4")
    if out.suffix.lower() not in (".mp4", ".gif"):
        fail(f"--out {out}: expected a .mp4 or .gif file name")
    try:
        drawn = read_sample(predictions, release, sample)
    except (PredictionsError, FileNotFoundError, OSError) as err:
        fail(str(err))
    name = f"{drawn.seq_id}@{drawn.start}"
    idx = np.arange(*_window(frames, len(drawn.markers)))[::every]
    if idx.size == 0:
        fail(f"--frames {frames}: selects no frame of sample {sample} ({name}, {len(drawn.markers)} frames)")
    rate = fps or drawn.fps / every
    written = _write(sample_geometry(drawn, idx), View(width=width, height=height, supersample=supersample),
                     sample_caption(drawn), out, rate, f"render {name}")
    console.print(f"render {predictions} sample {sample} ({drawn.task} {name}, predicted "
                  f"{' and '.join(drawn.predicted)}): {written} frames, {width}x{height} at {rate:g} fps -> {out}",
                  highlight=False)


def _write(geometry, view: View, caption: str | None, out: Path, rate: float, label: str) -> int:
    """Draw ``geometry``'s frames into the video ``out`` under a progress bar; the frames written."""
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=console, transient=True) as bar:
        task = bar.add_task(label, total=len(geometry.frames))

        def counted():
            for image in render_clip(geometry, view, caption):
                bar.advance(task)
                yield image

        return write_video(counted(), out, rate)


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
