"""``interact export-sim <seq_id>``: one released clip as the MJCF scene and reference motion a
physics-based imitation trainer starts from (layout in pipeline/sim/export.py)."""

from __future__ import annotations

from pathlib import Path

import typer

from stages.common import PARAMS_OPTION, console, fail, params_or_exit, stage_dir


def export_sim(
    seq_id: str = typer.Argument(..., help="The clip's seq_id, e.g. omomo/sub5_trashcan_001_0."),
    release: Path | None = typer.Option(None, "--release", help="A release folder (default "
                                        "data/release/<imitate.release>)."),
    max_frames: int | None = typer.Option(None, "--max-frames", help="Frames exported from the start (default all)."),
    body_models: Path | None = typer.Option(None, "--body-models", help="Body model folder (default "
                                            "body_models.root)."),
    out: Path | None = typer.Option(None, "--out", help="Folder written (default data/export-sim/<seq_id>)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Write a clip's MuJoCo scene (scene.xml) and reference motion (reference.npz, meta.json)."""
    from pipeline.body.models import BodyModelError
    from pipeline.sim.clips import prepare, read_clip
    from pipeline.sim.export import export_clip
    from pipeline.sim.mjcf import SimModelError
    from pipeline.sim.reference import ReferenceError
    from pipeline.store import StageReader

    p = params_or_exit(params_path)
    section = p.imitate
    release = release or stage_dir(p, "release", section.release)
    out = out or p.data_dir / "export-sim" / seq_id
    try:
        clip = read_clip(StageReader(release), seq_id, max_frames)
        scene, ref = prepare(clip, body_models or p.body_models.root, section.scene, section.mpc.contact_distance)
    except KeyError as err:
        fail(str(err.args[0]))
    except (SimModelError, ReferenceError, BodyModelError, FileNotFoundError) as err:
        fail(str(err))
    export_clip(out, clip, scene, ref)
    console.print(f"export-sim {seq_id}: {ref.n_frames} frames, scene.xml + reference.npz -> {out}", highlight=False)
