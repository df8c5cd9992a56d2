"""`interact export interact|gltf|bvh|smplx-npz`: a release (or any stage folder) in other
tools' formats: the official InterAct layout, a skinned animated glTF, the skeleton as BVH,
the body as an AMASS-style SMPL-X npz."""

from __future__ import annotations

import difflib
from pathlib import Path

import typer

from pipeline.body.models import BodyModelError
from pipeline.interop.amass import UP_AXES, write_amass_npz
from pipeline.interop.bvh import write_bvh
from pipeline.interop.clip import ExportClip, read_clip
from pipeline.interop.gltf import write_glb
from pipeline.interop.interact_layout import write_interact_layout
from pipeline.store import StageReader
from stages.common import PARAMS_OPTION, console, fail, params_or_exit, stage_dir

app = typer.Typer(help="Write a release in other tools' formats: the official InterAct layout, glTF "
                  "(skinned body, object, ground), BVH (skeleton), AMASS-style SMPL-X npz.",
                  no_args_is_help=True)

RELEASE_DEFAULT = "InterAct-X"
RELEASE_OPTION = typer.Option(RELEASE_DEFAULT, "--release", help="The release under data/release/: "
                              "InterAct or InterAct-X.")
IN_OPTION = typer.Option(None, "--in", help="Read this stage folder instead of the release.")
SEQ_ARGUMENT = typer.Argument(..., help="The clip, e.g. grab/s1_mug_drink_1_0 (see `interact inspect`).")


def _reader(params_path: Path, release: str, in_dir: Path | None):
    params = params_or_exit(params_path)
    folder = in_dir if in_dir is not None else stage_dir(params, "release", release)
    try:
        return params, StageReader(folder)
    except FileNotFoundError as err:
        fail(str(err))


def _clip(params_path: Path, seq_id: str, release: str, in_dir: Path | None) -> ExportClip:
    params, reader = _reader(params_path, release, in_dir)
    if seq_id not in set(reader.seq_ids):
        close = difflib.get_close_matches(seq_id, reader.seq_ids, n=5, cutoff=0.3) or reader.seq_ids[:5]
        fail(f"{reader.path}: no clip {seq_id!r} among its {len(reader.seq_ids)} clips; close ids: "
             f"{', '.join(close) or '(the folder is empty)'}")
    try:
        return read_clip(reader, seq_id, params.body_models.root)
    except BodyModelError as err:
        fail(str(err))


def _out(out: Path | None, seq_id: str, synthetic: bool, suffix: str) -> Path:
    """The output file: ``out``, else ``<clip>[.SYNTHETIC]<suffix>`` here; its suffix checked."""
    out = out or Path(seq_id.replace("/", "_") + (".SYNTHETIC" if synthetic else "") + suffix)
    if out.suffix.lower() != suffix:
        fail(f"--out {out}: expected a {suffix} file name", 2)
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def _done(what: str, seq_id: str, out: Path, clip: ExportClip) -> None:
    label = " (SYNTHETIC data and body model)" if clip.synthetic else ""
    console.print(f"export {what} {seq_id}: {clip.motion.rotations.shape[0]} frames at {clip.motion.fps:g} fps"
                  f"{label} -> {out}", highlight=False)


@app.command("gltf")
def export_gltf(seq_id: str = SEQ_ARGUMENT,
                out: Path | None = typer.Option(None, "--out", help="The .glb to write (default: <clip>.glb here)."),
                release: str = RELEASE_OPTION, in_dir: Path | None = IN_OPTION,
                params_path: Path = PARAMS_OPTION) -> None:
    """One clip as binary glTF: the body model's skeleton with skin weights and joint
    rotations as animation channels, the object as an animated node, the ground. Skinned
    without pose correctives (no glTF viewer applies them)."""
    clip = _clip(params_path, seq_id, release, in_dir)
    path = write_glb(clip, _out(out, seq_id, clip.synthetic, ".glb"))
    _done("gltf", seq_id, path, clip)


@app.command("bvh")
def export_bvh(seq_id: str = SEQ_ARGUMENT,
               out: Path | None = typer.Option(None, "--out", help="The .bvh to write (default: <clip>.bvh here)."),
               release: str = RELEASE_OPTION, in_dir: Path | None = IN_OPTION,
               params_path: Path = PARAMS_OPTION) -> None:
    """One clip's skeleton as BVH (metres, y-up, ZYX Euler degrees; the clip's shape)."""
    clip = _clip(params_path, seq_id, release, in_dir)
    path = write_bvh(clip.rig, clip.motion, _out(out, seq_id, clip.synthetic, ".bvh"))
    _done("bvh", seq_id, path, clip)


@app.command("smplx-npz")
def export_smplx_npz(seq_id: str = SEQ_ARGUMENT,
                     out: Path | None = typer.Option(None, "--out", help="The .npz to write (default: <clip>.npz)."),
                     up: str = typer.Option("y", "--up", help="The up axis of the file's world: y (ours) or z "
                                            "(AMASS's)."),
                     release: str = RELEASE_OPTION, in_dir: Path | None = IN_OPTION,
                     params_path: Path = PARAMS_OPTION) -> None:
    """One clip's body parameters as an AMASS-style npz (poses, trans, betas, gender,
    mocap_frame_rate), as the SMPL-X Blender add-on imports it."""
    if up not in UP_AXES:
        fail(f"--up {up!r}: expected one of {', '.join(UP_AXES)}", 2)
    clip = _clip(params_path, seq_id, release, in_dir)
    path = write_amass_npz(clip, _out(out, seq_id, clip.synthetic, ".npz"), up)
    _done("smplx-npz", seq_id, path, clip)


@app.command("interact")
def export_interact(out: Path = typer.Option(..., "--out", help="The folder to write <dataset>/sequences/... "
                                             "and <dataset>/objects/... into (empty or new)."),
                    release: str = RELEASE_OPTION, in_dir: Path | None = IN_OPTION,
                    params_path: Path = PARAMS_OPTION) -> None:
    """The release in the official InterAct processed layout (data/<dataset>/sequences/<id>/
    human.npz, object.npz, text.txt, action.txt; objects/<name>/<name>.obj), each source in
    its official dataset's convention, so that code written for the official files reads it."""
    params, reader = _reader(params_path, release, in_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        fail(f"--out {out}: expected an empty or new folder (it holds files; choose another)")
    try:
        report = write_interact_layout(reader.path, out, params.body_models.root)
    except BodyModelError as err:
        fail(str(err))
    datasets = sorted({p.split("/")[0] for p in report.written.values()})
    label = " (SYNTHETIC data)" if reader.synthetic else ""
    console.print(f"export interact: {len(report.written)} of {len(reader.seq_ids)} clips{label} -> {out} "
                  f"({', '.join(datasets) or 'nothing'})", highlight=False)
    for seq_id, why in sorted(report.refused.items()):
        console.print(f"  not written: {seq_id}: {why}", highlight=False)
    if report.hand_loss_rad:
        worst = max(report.hand_loss_rad, key=report.hand_loss_rad.get)
        console.print(f"  hands as PCA coefficients (InterCap 12, GRAB 24) in {len(report.hand_loss_rad)} clips; "
                      f"largest loss {report.hand_loss_rad[worst]:.3g} rad ({worst})", highlight=False)
    if report.betas_dropped:
        worst = max(report.betas_dropped, key=report.betas_dropped.get)
        console.print(f"  betas beyond the dataset's count cut in {len(report.betas_dropped)} clips; largest "
                      f"{report.betas_dropped[worst]:.3g} ({worst})", highlight=False)
