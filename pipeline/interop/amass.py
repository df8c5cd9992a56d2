"""A clip as an AMASS-style body-parameter .npz (what the SMPL-X Blender add-on's "Add
Animation" and most SMPL-family tools read).

SMPL-X clips get AMASS's SMPL-X layout: ``poses`` (T,165) = root (3), body (63), jaw (3),
eyes (6), left hand (45), right hand (45), and the same split as ``root_orient``,
``pose_body``, ``pose_jaw``, ``pose_eye``, ``pose_hand``; ``trans`` (T,3); ``betas`` (16,);
``gender``; ``surface_model_type`` ``smplx``; ``mocap_frame_rate`` and
``mocap_time_length``. SMPL-H clips get AMASS's SMPL+H layout: ``poses`` (T,156) (no jaw, no
eyes) and ``mocap_framerate`` (that release's spelling; both spellings are written). Hands are
full 45-dim axis-angle relative to the flat hand (smplx ``flat_hand_mean=True``), as in AMASS.

Our world is y-up; AMASS is z-up. ``up="z"`` turns the clip into AMASS's frame (the root
orientation and translation change, about the rest pelvis as smplx rotates).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pipeline.interop.clip import ExportClip, change_world
from pipeline.release.files import write_npz
from pipeline.sources.common import Z_UP_TO_Y_UP

UP_AXES = ("y", "z")


def amass_arrays(clip: ExportClip, up: str = "y") -> dict[str, np.ndarray]:
    """The npz arrays of ``clip`` with the world's ``up`` axis (y: ours; z: AMASS's)."""
    if up not in UP_AXES:
        raise ValueError(f"up axis {up!r}: expected one of {UP_AXES}")
    if up == "z":
        clip = change_world(clip, Z_UP_TO_Y_UP.T)
    motion, family = clip.motion, clip.rig.family
    n = motion.rotations.shape[0]
    poses = motion.rotations.reshape(n, -1)
    betas = np.zeros(16)
    betas[: min(16, motion.betas.shape[0])] = motion.betas[:16]
    out = {
        "poses": poses, "trans": motion.transl, "betas": betas, "gender": np.asarray(clip.rig.gender),
        "surface_model_type": np.asarray(family), "mocap_frame_rate": np.asarray(motion.fps),
        "mocap_framerate": np.asarray(motion.fps), "mocap_time_length": np.asarray(n / motion.fps),
        "root_orient": poses[:, :3], "pose_body": poses[:, 3:66],
        "pose_hand": poses[:, -90:], "up_axis": np.asarray(up), "seq_id": np.asarray(clip.seq_id),
        "synthetic": np.asarray(clip.synthetic),
    }
    if family == "smplx":
        out["pose_jaw"], out["pose_eye"] = poses[:, 66:69], poses[:, 69:75]
    return out


def write_amass_npz(clip: ExportClip, path: str | os.PathLike, up: str = "y") -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write_npz(tmp, amass_arrays(clip, up))
    os.replace(tmp, path)
    return path
