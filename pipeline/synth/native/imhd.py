"""IMHD layout: ``ground_truth/<date>/<segment>/<sequence>/gt_<part>_<start>_<end>.pkl``
and templates ``object_templates/<obj>/<obj>_simplified_transformed.obj``.

Each pkl is a plain pickle of a dict of arrays: SMPL-H neutral with 16 betas and full
flat-relative hands (``smplPose`` root [:3], body [3:66]; ``smplHandPose`` (T,90)), the
object as ``objectRot`` axis-angle / ``objectTrans`` applied as ``(v - mean) @ R.T + t``.
60 fps, in a world calibrated per capture date (its up axis differs between dates).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import trimesh

from pipeline.synth.clip import SynthClip
from pipeline.synth.native.frames import Y_UP_TO_Z_UP, axis_angles, euler_frame
from pipeline.synth.native.layout import (
    WrittenClip,
    check_clip,
    export_mesh,
    raw_templates,
    save_pickle,
    seed_for,
    stored_betas,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose, own_mean_shift

SOURCE = "IMHD"
FPS = 60.0
N_BETAS = 16
DATES = ("20230825", "20230827", "20230912", "20231016")
# Longer sequences are cut into parts of at most this many frames.
PART_FRAMES = 240

NOTES = """\
IMHD (SYNTHETIC): `ground_truth/<date>/<segment>/<sequence>/gt_<part>_<start>_<end>.pkl`
(plain pickles; a sequence longer than 240 frames is cut into consecutive parts,
start / end are inclusive frame indices), each a dict of float32 arrays smplPose (T,156)
(root [:3], body [3:66], hands [66:156] repeating smplHandPose), smplHandPose (T,90),
smplShape (T,16), smplTrans (T,3), objectRot (T,3) axis-angle, objectTrans (T,3).
segment = `<subject>_<nn>_<object>` (the object is its third `_` token), sequence = `<nn>`;
subjects are spread over the capture dates in name order.
SMPL-H neutral, 16 betas, full hands relative to the flat hand (flat_hand_mean=True).
Objects `object_templates/<obj>/<obj>_simplified_transformed.obj` (the file is not
centred; poses apply to it centred at its vertex mean, `(v - mean) @ R.T + t`). 60 fps.
Each capture date has its own calibrated world: a turn about the vertical, and for half
the dates (e.g. 20230827, 20231016) z-up instead of y-up; ground through the origin.
"""


def date_frame(date: str) -> tuple[np.ndarray, np.ndarray]:
    """World -> calibrated frame of a capture date: rotation (3,3), offset (3,)."""
    index = DATES.index(date) if date in DATES else seed_for("imhd-date", date)
    rng = np.random.default_rng(seed_for("imhd-calibration", date))
    rotation = euler_frame((0.0, rng.uniform(-np.pi, np.pi), 0.0))
    if index % 2 == 1:
        rotation = Y_UP_TO_Z_UP @ rotation
    offset = rotation @ np.array([rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1)])
    return rotation, offset


def part_ranges(n_frames: int) -> list[tuple[int, int]]:
    """Inclusive (start, end) frame ranges of a sequence's parts."""
    return [(s, min(s + PART_FRAMES, n_frames) - 1) for s in range(0, n_frames, PART_FRAMES)]


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-H neutral, 60 fps) in the IMHD layout under ``out_root``."""
    for clip in clips:
        check_clip(clip, SOURCE, "smplh", ("neutral",), FPS)
    for name, mesh in raw_templates(clips, objects).items():
        export_mesh(mesh, out_root / "object_templates" / name / f"{name}_simplified_transformed.obj")

    # Subjects are named in the segment; a name that is one alphanumeric token is kept.
    ordered = sorted({c.subject for c in clips})
    subjects = {s: s if s.isalnum() else f"sub{i + 1:02d}" for i, s in enumerate(ordered)}
    counters: dict[tuple[str, str], int] = {}
    written = []
    for clip in clips:
        sub = subjects[clip.subject]
        # A clip named `<yyyymmdd>/...` keeps its capture date.
        dated = re.match(r"(\d{8})/", clip.name)
        date = dated.group(1) if dated else DATES[ordered.index(clip.subject) % len(DATES)]
        k = counters.get((sub, clip.object_name), 0) + 1
        counters[(sub, clip.object_name)] = k
        folder = Path("ground_truth") / date / f"{sub}_{k:02d}_{clip.object_name}" / f"{k:02d}"
        rotation, offset = date_frame(date)
        files = _write_parts(clip, objects[clip.object_name], rotation, offset, body_models_root, out_root, folder)
        written.append(written_clip(clip, str(folder.relative_to("ground_truth")), files, rotation, offset))
    return written


def _write_parts(clip, template_mesh, rotation, offset, root, out_root: Path, folder: Path) -> list[str]:
    t = clip.n_frames
    body = native_body(clip, root, stored_betas(clip, SOURCE, N_BETAS), rotation, offset)
    hands = np.concatenate([clip.left_hand_pose.reshape(t, 45), clip.right_hand_pose.reshape(t, 45)], axis=1)
    pose = np.concatenate([body.global_orient, clip.body_pose.reshape(t, 63), hands], axis=1)
    rot_n, trans_n = native_object_pose(clip, own_mean_shift(template_mesh), rotation, offset)
    object_rot = axis_angles(rot_n)
    f32 = np.float32
    files = []
    for part, (start, end) in enumerate(part_ranges(t)):
        rows = slice(start, end + 1)
        n = end + 1 - start
        rel = folder / f"gt_{part}_{start}_{end}.pkl"
        save_pickle(
            out_root / rel,
            {
                "smplPose": pose[rows].astype(f32),
                "smplHandPose": hands[rows].astype(f32),
                "smplShape": np.tile(body.betas, (n, 1)).astype(f32),
                "smplTrans": body.transl[rows].astype(f32),
                "objectRot": object_rot[rows].astype(f32),
                "objectTrans": trans_n[rows].astype(f32),
            },
        )
        files.append(str(rel))
    return files
