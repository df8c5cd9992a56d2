"""HODome / NeuralDome 2026 release layout.

``smplx/<subjectNN_obj>.npz`` (SMPL-X neutral, 10 betas, 45-dim full hands per side),
``object/<subjectNN_obj>.npz`` (``object_R`` (T,3,3), ``object_T`` (T,1,3),
``mocap_frame_rate`` 60) and ``scaned_object/<obj>/<obj>_face1000.obj``, whose pose applies
to the mesh centred at its vertex mean. The world is ground-aligned and y-up.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import trimesh

from pipeline.synth.clip import SynthClip
from pipeline.synth.native.layout import (
    WrittenClip,
    check_clip,
    export_mesh,
    raw_templates,
    save_npz,
    stored_betas,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose, own_mean_shift

SOURCE = "HODome"
FPS = 60.0
N_BETAS = 10
# Ground-aligned and y-up: the toolkit world itself.
WORLD_ROTATION = np.eye(3)
WORLD_OFFSET = np.zeros(3)

NOTES = """\
HODome / NeuralDome, 2026 release (SYNTHETIC): `smplx/<subjectNN_obj>.npz` with
frame_ids (T,) int64, betas / expression (T,10), global_orient, transl, jaw_pose,
leye_pose, reye_pose (T,3), body_pose (T,63), left/right_hand_pose (T,45) full axis-angle
relative to the flat hand (smplx use_pca=False, flat_hand_mean=True), gender 'neutral';
`object/<subjectNN_obj>.npz` with object_R (T,3,3), object_T (T,1,3), mocap_frame_rate 60,
posing `object_R @ v + object_T` on `scaned_object/<obj>/<obj>_face1000.obj` centred at
its vertex mean (the file itself is not centred). 60 fps, ground-aligned y-up world.
"""


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-X neutral, 60 fps) in the HODome 2026 layout under ``out_root``."""
    for clip in clips:
        check_clip(clip, SOURCE, "smplx", ("neutral",), FPS)
    for name, mesh in raw_templates(clips, objects).items():
        export_mesh(mesh, out_root / "scaned_object" / name / f"{name}_face1000.obj")

    numbers: dict[str, int] = {}
    taken: set[str] = set()
    written = []
    for clip in clips:
        if clip.subject not in numbers:
            native = re.fullmatch(r"subject(\d+)", clip.subject)
            keep = native is not None and int(native.group(1)) not in numbers.values()
            numbers[clip.subject] = int(native.group(1)) if keep else _fresh(numbers, taken)
        seq = f"subject{numbers[clip.subject]:02d}_{clip.object_name}"
        if seq in taken:
            # One sequence per subject and object: a repeat goes under a subject number of its own.
            seq = f"subject{_fresh(numbers, taken):02d}_{clip.object_name}"
        taken.add(seq)
        _write_sequence(clip, objects[clip.object_name], seq, body_models_root, out_root)
        files = (f"smplx/{seq}.npz", f"object/{seq}.npz")
        written.append(written_clip(clip, seq, files, WORLD_ROTATION, WORLD_OFFSET))
    return written


def _fresh(numbers: dict[str, int], taken: set[str]) -> int:
    """A subject number no subject and no written sequence uses yet."""
    used = set(numbers.values()) | {int(seq.split("_")[0].removeprefix("subject")) for seq in taken}
    return max(used, default=0) + 1


def _write_sequence(clip: SynthClip, template_mesh, seq: str, root, out_root: Path) -> None:
    t = clip.n_frames
    body = native_body(clip, root, stored_betas(clip, SOURCE, N_BETAS), WORLD_ROTATION, WORLD_OFFSET)
    f32 = np.float32
    zeros3 = np.zeros((t, 3), dtype=f32)
    save_npz(
        out_root / "smplx" / f"{seq}.npz",
        {
            "frame_ids": np.arange(t, dtype=np.int64),
            "betas": np.tile(body.betas, (t, 1)).astype(f32),
            "expression": np.zeros((t, 10), dtype=f32),
            "global_orient": body.global_orient.astype(f32),
            "transl": body.transl.astype(f32),
            "jaw_pose": zeros3,
            "leye_pose": zeros3,
            "reye_pose": zeros3,
            "body_pose": clip.body_pose.reshape(t, 63).astype(f32),
            "left_hand_pose": clip.left_hand_pose.reshape(t, 45).astype(f32),
            "right_hand_pose": clip.right_hand_pose.reshape(t, 45).astype(f32),
            "gender": np.array("neutral"),
        },
    )
    rot_n, trans_n = native_object_pose(clip, own_mean_shift(template_mesh), WORLD_ROTATION, WORLD_OFFSET)
    save_npz(
        out_root / "object" / f"{seq}.npz",
        {
            "object_R": rot_n.astype(f32),
            "object_T": trans_n[:, None, :].astype(f32),
            "mocap_frame_rate": np.array(FPS),
        },
    )
