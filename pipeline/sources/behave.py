"""BEHAVE (30 fps parameter release): ``sequences/<seq>/{smpl,object}_fit_all.npz``, read as released.

SMPL-H with 10 betas and full 45-dim hands that the official layer uses as they are (no
hand mean added: already relative to the flat hand). Body and object are in the Kinect
k1 colour camera frame (OpenCV: x right, y down, z forward). The object pose
``angles`` (aa) / ``trans`` applies to the template centred at the mean of its simplified
mesh ``objects/<name>/<name>_f1000.ply`` (``_f2500`` for the two chairs, ``_f2000`` for
tablesquare, ``monitor_closed_f1000.ply``). ``frame_times`` (``'t0003.033'``) give each
fitted frame's time; frames without a fit are missing, so times can jump.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.sources.base import (
    BodyModels,
    NativeSequence,
    ObjectTemplate,
    SourceError,
    check_array,
    check_frames,
)
from pipeline.sources.common import (
    Y_DOWN_TO_Y_UP,
    AdapterBase,
    AdapterOptions,
    mesh_template,
    read_json,
    read_npz,
    read_templates,
    sequence_betas,
)

FPS = 30.0
BODY_FILE = "smpl_fit_all.npz"
OBJECT_FILE = "object_fit_all.npz"
SUBJECT_GENDERS = {**{f"Sub0{k}": "male" for k in range(1, 6)}, **{f"Sub0{k}": "female" for k in range(6, 9)}}
SIMPLIFIED_MESHES = {
    "chairblack": "chairblack_f2500.ply",
    "chairwood": "chairwood_f2500.ply",
    "tablesquare": "tablesquare_f2000.ply",
    "monitor": "monitor_closed_f1000.ply",
}
_NAME = re.compile(r"^(?P<date>Date\d+)_(?P<subject>Sub\d+)_(?P<object>[^_]+)(?:_(?P<action>.+))?$")
_TIME = re.compile(r"^t(\d+(?:\.\d*)?)$")
# Times are printed to the millisecond; within this of the 30 fps grid they are grid frames.
_GRID_TOLERANCE_S = 2e-3


class Options(AdapterOptions):
    snap_frame_times: bool = True
    """Round ``frame_times`` to the 30 fps frame grid when every time lies within 2 ms of
    it (the strings are k/30 s printed to the millisecond); False keeps them as printed."""


def simplified_mesh(objects_dir: Path, name: str) -> Path:
    """The simplified mesh of object ``name`` whose mean centres BEHAVE's object poses."""
    return objects_dir / name / SIMPLIFIED_MESHES.get(name, f"{name}_f1000.ply")


def parse_frame_times(path: Path, name: str, value: Any) -> np.ndarray:
    """``frame_times`` strings (T,) like ``'t0003.033'`` -> seconds (T,) float64."""
    arr = np.asarray(value) if value is not None else None
    if arr is None or arr.ndim != 1:
        raise SourceError(path, name, "a (T,) array of strings like 't0003.033'",
                          "nothing (missing key)" if arr is None else arr.shape)
    out = np.empty(arr.shape[0])
    for i, raw in enumerate(arr.tolist()):
        s = raw.decode() if isinstance(raw, bytes) else str(raw)
        match = _TIME.match(s)
        if not match:
            raise SourceError(path, name, "strings like 't0003.033'", f"{s!r} at index {i}")
        out[i] = float(match.group(1))
    return out


def snap_to_grid(times: np.ndarray, fps: float, tolerance: float) -> np.ndarray | None:
    """Times (T,) moved onto the ``fps`` grid when all lie within ``tolerance`` s of it, else None."""
    grid = np.round(times * fps) / fps
    return grid if np.all(np.abs(grid - times) <= tolerance) else None


@dataclass
class BehaveAdapter(AdapterBase):
    options: Options = field(default_factory=Options)
    name: str = "behave"
    world_to_yup: np.ndarray = field(default_factory=lambda: Y_DOWN_TO_Y_UP.copy())

    def _sequences_dir(self, root: Path) -> Path:
        # The release unpacks its sequence folders into sequences/; accept them at the root too.
        nested = Path(root) / "sequences"
        return nested if nested.is_dir() else Path(root)

    def items(self, root: Path) -> list[str]:
        # Every folder of sequences/ is a sequence: an empty one is an item that its read
        # rejects (as InterCap's are). At the root, only folders named like a sequence or
        # holding its files (not objects/, calibs/).
        base = self._sequences_dir(root)
        nested = base != Path(root)

        def is_sequence(p: Path) -> bool:
            return nested or bool(_NAME.match(p.name)) or (p / BODY_FILE).exists() or (p / OBJECT_FILE).exists()

        found = [p for p in base.iterdir() if p.is_dir() and is_sequence(p)] if base.is_dir() else []
        return sorted(p.relative_to(root).as_posix() for p in found)

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        folder = Path(root) / item
        name = folder.name
        body_path, obj_path = folder / BODY_FILE, folder / OBJECT_FILE
        if not body_path.exists() and not obj_path.exists():
            raise SourceError(folder, "file", f"{BODY_FILE} and {OBJECT_FILE} in a sequence folder", "neither")
        body, obj = read_npz(body_path), read_npz(obj_path)

        poses = check_array(body_path, "poses", body.get("poses"), (-1, 156))
        n = poses.shape[0]
        check_frames(body_path, "poses", n)
        trans = check_array(body_path, "trans", body.get("trans"), (n, 3))
        betas, spread = sequence_betas(body_path, "betas", body.get("betas"), 10, n)
        body_times = parse_frame_times(body_path, "frame_times", body.get("frame_times"))
        angles = check_array(obj_path, "angles", obj.get("angles"), (-1, 3))
        obj_trans = check_array(obj_path, "trans", obj.get("trans"), (angles.shape[0], 3))
        obj_times = parse_frame_times(obj_path, "frame_times", obj.get("frame_times"))
        if body_times.shape[0] != n:
            raise SourceError(body_path, "frame_times", f"{n} entries (one per row of poses)", body_times.shape[0])
        if obj_times.shape[0] != angles.shape[0]:
            raise SourceError(obj_path, "frame_times", f"{angles.shape[0]} entries (one per row of angles)",
                              obj_times.shape[0])

        # Body and object fits are kept at the times both have.
        times, body_rows, obj_rows = np.intersect1d(body_times, obj_times, return_indices=True)
        check_frames(folder, "frame_times (common to both fits)", times.shape[0])
        snapped = snap_to_grid(times, FPS, _GRID_TOLERANCE_S) if self.options.snap_frame_times else None

        info, gender_from, object_from = self._info(folder), "info.json", "info.json"
        match = _NAME.match(name)
        subject = match.group("subject") if match else None
        gender = info.get("gender")
        if gender is None:
            gender_from = "subject id"
            if subject not in SUBJECT_GENDERS:
                raise SourceError(folder, "subject", f"a BEHAVE subject {sorted(SUBJECT_GENDERS)} "
                                  "in a name Date<k>_Sub<k>_<object>_<action> (or gender in info.json)", name)
            gender = SUBJECT_GENDERS[subject]
        if gender not in ("male", "female"):
            raise SourceError(folder / "info.json", "gender", "'male' or 'female'", gender)
        obj_name = info.get("cat")
        if obj_name is None:
            object_from = "sequence name"
            if not match:
                raise SourceError(folder, "object", "a name Date<k>_Sub<k>_<object>_<action> (or cat in info.json)", name)
            obj_name = match.group("object")

        p = poses[body_rows]
        return [NativeSequence(
            name=name, subject=subject or "unknown", object=str(obj_name), gender=gender,
            body_model="smplh", fps=FPS, file=str(body_path), betas=betas,
            frames={
                "body/transl": trans[body_rows], "body/global_orient": p[:, 0:3],
                "body/body_pose": p[:, 3:66].reshape(-1, 21, 3),
                "body/left_hand_pose": p[:, 66:111].reshape(-1, 15, 3),
                "body/right_hand_pose": p[:, 111:156].reshape(-1, 15, 3),
                "object/rotation": angles[obj_rows], "object/translation": obj_trans[obj_rows],
            },
            frame_times=snapped if snapped is not None else times,
            extra={"gender_from": gender_from, "object_from": object_from, "betas_spread": spread,
                   "frame_times_snapped": snapped is not None, "layout": item.split("/")[0],
                   "dropped_body_frames": n - times.shape[0],
                   "dropped_object_frames": angles.shape[0] - times.shape[0],
                   "action": match.group("action") if match else None,
                   # one fixed Kinect set-up per capture date
                   "setup": match.group("date") if match else ""},
        )]

    def _info(self, folder: Path) -> dict[str, Any]:
        path = folder / "info.json"
        if not path.is_file():
            return {}
        info = read_json(path)
        if not isinstance(info, dict):
            raise SourceError(path, "file", "a JSON object", type(info).__name__)
        return info

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        base = Path(root) / "objects"
        folders = sorted(p for p in base.iterdir() if p.is_dir()) if base.is_dir() else []
        return read_templates({f.name: partial(mesh_template, simplified_mesh(base, f.name)) for f in folders},
                              failed)


ADAPTER = BehaveAdapter()
