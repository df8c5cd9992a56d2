"""``interact imitate``: track the clips named in params (imitate.clips) in MuJoCo, on the raw
data (data/markers/<source>, before correction) and on the corrected release, with each tracker
(open-loop PD, sampling MPC); write the PD-target sequences, per-clip results, a rendering of
every rollout next to its reference, and the imitation metrics (success rate raw vs corrected,
per-frame accuracy, mean body / object errors in mm) as a DVC metrics file.

A clip whose scene does not compile or whose reference cannot be read is reported with the
reason; a simulation that diverges is stopped and reported; the other clips go on.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

from stages.common import (
    PARAMS_OPTION,
    console,
    elapsed,
    fail,
    params_or_exit,
    stage_dir,
    write_metrics,
)

VARIANTS = ("raw", "corrected")


def imitate(
    release: Path | None = typer.Option(None, "--release", help="Corrected clips: a release folder (default "
                                        "data/release/<imitate.release>)."),
    raw: Path | None = typer.Option(None, "--raw", help="Raw clips: a folder of <source>/ stage outputs "
                                    "before correction (default imitate.raw, data/markers)."),
    clips: list[str] | None = typer.Option(None, "--clip", help="A seq_id to track (repeatable; default "
                                           "imitate.clips)."),
    max_frames: int | None = typer.Option(None, "--max-frames", help="Frames tracked per clip (default "
                                          "imitate.max_frames)."),
    body_models: Path | None = typer.Option(None, "--body-models", help="Body model folder (default "
                                            "body_models.root)."),
    out: Path | None = typer.Option(None, "--out", help="Output folder (default imitate.out)."),
    metrics: Path | None = typer.Option(None, "--metrics", help="Metrics JSON (default imitate.metrics)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Track clips in MuJoCo on raw and corrected data; write PD targets, renders and metrics."""
    import mujoco

    from pipeline.body.models import BodyModelError
    from pipeline.release.files import write_npz
    from pipeline.sim.clips import prepare, read_clip
    from pipeline.sim.figure import rollout_figure
    from pipeline.sim.imitate import Outcome, outcome, success_table, summary, track
    from pipeline.sim.mjcf import SimModelError
    from pipeline.sim.reference import ReferenceError
    from pipeline.store import StageReader
    from pipeline.store.atomic import atomic_dir
    from pipeline.store.errors import StageRefused

    p = params_or_exit(params_path)
    section = p.imitate
    release = release or stage_dir(p, "release", section.release)
    raw = raw or section.raw
    clips = clips or section.clips
    n = max_frames or section.max_frames
    body_models = body_models or p.body_models.root
    out = out or section.out
    metrics = metrics or section.metrics
    if not Path(release).is_dir():
        fail(f"--release {release}: no such folder; build it with `dvc repro release`")
    readers: dict[str, StageReader] = {}

    def reader(folder: Path) -> StageReader:
        if str(folder) not in readers:
            readers[str(folder)] = StageReader(folder)
        return readers[str(folder)]

    outcomes: list[Outcome] = []
    try:
        with atomic_dir(out, stage="imitate", inputs=[release, raw]) as tmp:
            for variant in VARIANTS:
                for seq_id in clips:
                    folder = Path(release) if variant == "corrected" else Path(raw) / seq_id.split("/")[0]
                    try:
                        clip = read_clip(reader(folder), seq_id, n)
                        scene, ref = prepare(clip, body_models, section.scene, section.mpc.contact_distance)
                    except (SimModelError, ReferenceError, BodyModelError, KeyError, FileNotFoundError) as err:
                        reason = str(err.args[0]) if isinstance(err, KeyError) else str(err)
                        console.print(f"imitate {variant} {seq_id}: not simulated: {reason}", highlight=False)
                        outcomes += [Outcome(variant, seq_id, c, failure=reason) for c in section.controllers]
                        continue
                    name = seq_id.replace("/", "__")
                    for controller in section.controllers:
                        start = time.perf_counter()
                        try:
                            episode = track(scene.model, ref, controller, section)
                        except (ValueError, mujoco.FatalError) as err:  # MuJoCo refused a state or size
                            reason = f"simulation failed: {err}"
                            console.print(f"imitate {variant} {seq_id} {controller}: {reason}", highlight=False)
                            outcomes.append(Outcome(variant, seq_id, controller, failure=reason))
                            continue
                        o = outcome(variant, seq_id, controller, episode, ref, section, time.perf_counter() - start)
                        outcomes.append(o)
                        (tmp / variant / controller).mkdir(parents=True, exist_ok=True)
                        write_npz(tmp / variant / controller / f"{name}.npz", {
                            "pd_targets": episode.targets.astype("float32"),
                            "positions": episode.positions.astype("float32"),
                            "actuators": [scene.model.actuator(i).name for i in range(scene.model.nu)],
                            "fps": ref.fps,
                        })
                        rollout_figure(tmp / "renders" / variant / controller / f"{name}.png", episode.positions,
                                       ref.positions, f"{seq_id} ({variant}, {controller})", clip.synthetic)
                        s = o.score
                        console.print(
                            f"imitate {variant} {seq_id} {controller}: {'success' if s.success else 'failed'} "
                            f"({s.frames}/{s.n_frames} frames), accuracy {s.accuracy:.2f}, body "
                            f"{s.body_error_mm:.0f} mm, object {s.object_error_mm:.0f} mm"
                            + (f", unstable: {o.unstable}" if o.unstable else "") + f", {o.seconds:.1f} s",  # "[x s]" ends only the stage's last line (.ci/run sums those)
                            highlight=False)
            report = summary(outcomes)
            (tmp / "results.json").write_text(json.dumps([o.row() for o in outcomes], indent=2,
                                                         sort_keys=True) + "\n")
            (tmp / "success.md").write_text(success_table(report) + "\n")
    except StageRefused as err:
        fail(str(err))
    write_metrics(Path(metrics), {"imitation": report, "max_frames": n,
                                  "synthetic": any(r.synthetic for r in readers.values())})
    console.print(success_table(report), highlight=False)
    console.print(f"imitate: {len(clips)} clips x {len(VARIANTS)} variants -> {out}, {metrics} {elapsed()}",
                  highlight=False)
