"""BEHAVE 30 fps parameter release layout (``behave-30fps-params-v1``).

``sequences/<DateXX_SubYY_<object>_<action>>/{smpl_fit_all,object_fit_all}.npz`` in the
Kinect k1 colour camera frame (OpenCV: y down, z forward; one fixed camera per date),
SMPL-H with 10 betas and full flat-relative hands, ``frame_times`` with gaps where frames
were dropped, ``info.json`` for some sequences only. Objects
``objects/<name>/<name>.obj`` and a simplified ``<name>_f1000.ply`` (other counts for a
few objects), both uncentred; the poses apply to the template centred at the mean of the
simplified mesh.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import trimesh

from pipeline.synth.clip import SynthClip
from pipeline.synth.native.frames import axis_angles, look_at_camera
from pipeline.synth.native.layout import (
    WrittenClip,
    assign_ids,
    check_clip,
    export_mesh,
    raw_templates,
    save_npz,
    seed_for,
    stored_betas,
    unique_name,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose, own_mean_shift

SOURCE = "BEHAVE"
FPS = 30.0
N_BETAS = 10
DATES = tuple(f"Date{d:02d}" for d in range(1, 8))
SUBJECT_POOLS = {
    "male": tuple(f"Sub{k:02d}" for k in range(1, 6)),
    "female": tuple(f"Sub{k:02d}" for k in range(6, 9)),
}
SIMPLIFIED = {
    "chairblack": "chairblack_f2500.ply",
    "chairwood": "chairwood_f2500.ply",
    "tablesquare": "tablesquare_f2000.ply",
    "monitor": "monitor_closed_f1000.ply",
}
SMPL_SAVE_NAME = "fit03"
OBJECT_SAVE_NAME = "fit01-smooth"
CAMERA_DISTANCE = 2.8
CAMERA_HEIGHT = 1.4
CAMERA_TARGET = np.array([0.0, 0.9, 0.0])
FIRST_TIME_S = 3.0

NOTES = """\
BEHAVE 30 fps parameters (SYNTHETIC): `sequences/<DateXX_SubYY_object_action>/` with
`smpl_fit_all.npz` (poses (T,156) f32, betas (T,10) f32, trans (T,3) f32, save_name,
frame_times (T,) like `t0003.033`) and `object_fit_all.npz` (angles, trans (T,3) f64).
Parameters are in a Kinect colour camera frame (OpenCV, y down, z forward), one fixed
camera per date. SMPL-H, 10 betas, full hands relative to the flat hand. Some frames are
dropped (gaps in frame_times; SYNTHETIC.json lists the kept clip frames); `info.json`
exists for every other sequence only. Subjects Sub01-05 are male, Sub06-08 female.
Objects: `objects/<name>/<name>.obj` (a subdivision of the simplified mesh) and the
simplified `<name>_f1000.ply` (`_f2500`/`_f2000`/`monitor_closed_f1000` where BEHAVE
names them so), uncentred; poses apply to the simplified mesh centred at its mean.
"""


def simplified_name(name: str) -> str:
    """File name of an object's simplified mesh in BEHAVE."""
    return SIMPLIFIED.get(name, f"{name}_f1000.ply")


def date_camera(date: str) -> tuple[np.ndarray, np.ndarray]:
    """The fixed k1 camera of a capture date: world -> camera rotation (3,3), offset (3,)."""
    rng = np.random.default_rng(seed_for("behave-camera", date))
    azimuth = rng.uniform(0, 2 * np.pi)
    eye = np.array(
        [CAMERA_DISTANCE * np.sin(azimuth), CAMERA_HEIGHT + rng.uniform(-0.2, 0.2), CAMERA_DISTANCE * np.cos(azimuth)]
    )
    return look_at_camera(eye, CAMERA_TARGET + rng.uniform(-0.2, 0.2, 3))


def kept_frames(clip: SynthClip) -> np.ndarray:
    """Clip frame indices that keep a fit: one or two interior runs of 1-3 frames dropped."""
    t = clip.n_frames
    keep = np.ones(t, dtype=bool)
    if t >= 12:
        rng = np.random.default_rng(seed_for("behave-gaps", clip.name))
        for _ in range(int(rng.integers(1, 3))):
            start = int(rng.integers(2, t - 5))
            keep[start : start + int(rng.integers(1, 4))] = False
    return np.flatnonzero(keep)


def frame_times(indices: np.ndarray) -> np.ndarray:
    """BEHAVE time stamps (N,) like ``t0003.033`` for 30 fps frame indices (N,)."""
    return np.array([f"t{FIRST_TIME_S + i / FPS:08.3f}" for i in indices])


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-H, male/female, 30 fps) in the BEHAVE layout under ``out_root``."""
    for clip in clips:
        check_clip(clip, SOURCE, "smplh", ("male", "female"), FPS)
    subjects = assign_ids(clips, SUBJECT_POOLS)
    order = sorted(SUBJECT_POOLS["male"] + SUBJECT_POOLS["female"])
    for name, raw in raw_templates(clips, objects).items():
        folder = out_root / "objects" / name
        export_mesh(raw, folder / simplified_name(name))
        export_mesh(raw.subdivide(), folder / f"{name}.obj")

    written, taken = [], set()
    for index, clip in enumerate(clips):
        sub = subjects[clip.subject]
        # A clip already named `DateXX_<its subject>_<its object>_<action>` keeps its name.
        named = re.fullmatch(rf"({'|'.join(DATES)})_{sub}_{re.escape(clip.object_name)}_[A-Za-z0-9]+", clip.name)
        base = f"{DATES[order.index(sub) % len(DATES)]}_{sub}_{clip.object_name}_"
        base += re.sub(r"[^A-Za-z0-9]", "", clip.action).lower() or "play"
        seq = unique_name(clip.name if named else None,
                          lambda n, base=base: base if n == 0 else f"{base}{n + 1}", taken)
        date = seq.split("_")[0]
        folder = out_root / "sequences" / seq
        rotation, offset = date_camera(date)
        keep = kept_frames(clip)
        _write_fits(clip, objects[clip.object_name], keep, rotation, offset, body_models_root, folder)
        files = [f"sequences/{seq}/smpl_fit_all.npz", f"sequences/{seq}/object_fit_all.npz"]
        if index % 2 == 0:
            betas = stored_betas(clip, SOURCE, N_BETAS).tolist()
            info = {"gender": clip.gender, "cat": clip.object_name, "beta": betas, "kinects": [0, 1, 2, 3]}
            (folder / "info.json").write_text(json.dumps(info, indent=1) + "\n")
            files.append(f"sequences/{seq}/info.json")
        written.append(written_clip(clip, seq, files, rotation, offset, frames=keep,
                                    notes={"dropped_frames": float(clip.n_frames - keep.size)}))
    return written


def _write_fits(clip, template_mesh, keep, rotation, offset, root, folder: Path) -> None:
    body = native_body(clip, root, stored_betas(clip, SOURCE, N_BETAS), rotation, offset)
    t = clip.n_frames
    poses = np.concatenate(
        [body.global_orient, clip.body_pose.reshape(t, 63), clip.left_hand_pose.reshape(t, 45), clip.right_hand_pose.reshape(t, 45)],
        axis=1,
    )
    times = frame_times(keep)
    save_npz(
        folder / "smpl_fit_all.npz",
        {
            "poses": poses[keep].astype(np.float32),
            "betas": np.tile(body.betas, (keep.size, 1)).astype(np.float32),
            "trans": body.transl[keep].astype(np.float32),
            "save_name": np.array(SMPL_SAVE_NAME),
            "frame_times": times,
        },
    )
    # The poses apply to the simplified mesh centred at its own mean.
    rot_n, trans_n = native_object_pose(clip, own_mean_shift(template_mesh), rotation, offset)
    save_npz(
        folder / "object_fit_all.npz",
        {
            "angles": axis_angles(rot_n)[keep].astype(np.float64),
            "trans": trans_n[keep].astype(np.float64),
            "save_name": np.array(OBJECT_SAVE_NAME),
            "frame_times": times,
        },
    )
