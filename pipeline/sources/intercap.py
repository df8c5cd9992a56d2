"""InterCap: ``Res/<subject 01-10>/<object 01-10>/Seg_<k>/res.pkl``, read as released.

SMPL-X with 10 betas and 12 PCA hand coefficients for a ``flat_hand_mean=False`` layer
(InterAct's own processing builds ``smplx.create(num_pca_comps=12)``), 30 fps, body and
object in the camera-1 colour frame (OpenCV: y down). The object pose ``ob_pose`` (aa) /
``ob_trans`` applies to the raw, uncentred template ``objs/<object id>.ply``.

Older releases hold ``res_2.pkl`` (a dict like res.pkl) and ``res_1.pkl`` (a list of
per-frame dicts) instead; both layouts are read, in that order of preference, and the file
used is recorded in ``NativeSequence.extra['file']``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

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
    AdapterOptions,
    centred_template,
    hands_from_pca,
    need,
    parse_options,
    read_mesh,
    read_pickle,
    recentre_pose,
    rotation_matrices,
    sequence_betas,
    template_mean,
)

FPS = 30.0
# Every sequence is in the frame of the one calibrated camera 1 (the ground plane is shared).
SETUP = "camera 1"
RESULT_FILES = ("res.pkl", "res_2.pkl", "res_1.pkl")
OBJECTS = {
    "01": "suitcase", "02": "skateboard", "03": "soccerball", "04": "umbrella", "05": "racket",
    "06": "toolbox", "07": "chair", "08": "bottle", "09": "cup", "10": "stool",
}
SUBJECT_GENDERS = {
    "01": "male", "02": "male", "03": "female", "04": "male", "05": "male",
    "06": "female", "07": "female", "08": "female", "09": "female", "10": "male",
}


class Options(AdapterOptions):
    flat_hand_mean: bool = False
    """False: the PCA hand coefficients are relative to the model's mean hand (smplx's
    default, which InterCap's fits and InterAct's processing use); True: to the flat hand."""
    subject_09_gender: Literal["female", "male"] = "female"
    """Subject 09's gender is disputed; InterAct's processing uses female."""


@dataclass
class InterCapAdapter:
    options: Options = field(default_factory=Options)
    name: str = "intercap"
    world_to_yup: np.ndarray = field(default_factory=lambda: Y_DOWN_TO_Y_UP.copy())

    @classmethod
    def with_options(cls, raw: dict[str, Any] | None) -> InterCapAdapter:
        return cls(parse_options(Options, "intercap", raw))

    def items(self, root: Path) -> list[str]:
        return sorted(p.relative_to(root).as_posix() for p in (Path(root) / "Res").glob("*/*/*") if p.is_dir())

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root, folder = Path(root), Path(root) / item
        subject, obj_id, segment = Path(item).parts[-3:]
        if subject not in SUBJECT_GENDERS:
            raise SourceError(folder, "subject", f"an InterCap subject folder {sorted(SUBJECT_GENDERS)}", subject)
        if obj_id not in OBJECTS:
            raise SourceError(folder, "object", f"an InterCap object folder {sorted(OBJECTS)}", obj_id)
        gender = SUBJECT_GENDERS[subject] if subject != "09" else self.options.subject_09_gender
        path = next((folder / f for f in RESULT_FILES if (folder / f).is_file()), None)
        if path is None:
            raise SourceError(folder, "file", f"one of {', '.join(RESULT_FILES)}", "none present")
        data = per_key(path, read_pickle(path))

        transl = frames_of(path, "transl", need(path, data, "transl"), 3)
        n = transl.shape[0]
        check_frames(path, "transl", n)

        def get(key: str, width: int) -> np.ndarray:
            return frames_of(path, key, need(path, data, key), width, n)

        betas, spread = sequence_betas(path, "betas", need(path, data, "betas"), 10, n)
        # the PCA width is the release's (12); smplx takes the first n_comps components
        hand = need(path, data, "left_hand_pose")
        n_comps = int(np.shape(hand)[-1]) if np.ndim(hand) == 2 and 0 < np.shape(hand)[-1] <= 45 else 12
        comps_l, mean_l, comps_r, mean_r = models.hand_pca("smplx", gender)
        flat = self.options.flat_hand_mean
        left = hands_from_pca(get("left_hand_pose", n_comps), comps_l, mean_l, flat)
        right = hands_from_pca(get("right_hand_pose", n_comps), comps_r, mean_r, flat)

        mesh = root / "objs" / f"{obj_id}.ply"
        if not mesh.is_file():
            raise SourceError(path, "object", f"an object with a mesh objs/{obj_id}.ply", obj_id)
        rotation, translation = recentre_pose(rotation_matrices(get("ob_pose", 3)), get("ob_trans", 3),
                                              template_mean(mesh))
        return [NativeSequence(
            name=f"Sub{subject}_Object{obj_id}_{segment}", subject=subject, object=OBJECTS[obj_id],
            gender=gender, body_model="smplx", fps=FPS, file=str(path), betas=betas,
            frames={
                "body/transl": transl, "body/global_orient": get("global_orient", 3),
                "body/body_pose": get("body_pose", 63).reshape(n, 21, 3),
                "body/left_hand_pose": left, "body/right_hand_pose": right,
                "object/rotation": rotation, "object/translation": translation,
            },
            extra={"file": path.name, "n_comps": n_comps, "flat_hand_mean": flat, "betas_spread": spread,
                   "object_id": obj_id, "setup": SETUP},
        )]

    def objects(self, root: Path) -> dict[str, ObjectTemplate]:
        base = Path(root) / "objs"
        return {OBJECTS[obj_id]: centred_template(*read_mesh(base / f"{obj_id}.ply"))
                for obj_id in sorted(OBJECTS) if (base / f"{obj_id}.ply").is_file()}

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        return {}


def per_key(path: Path, data: Any) -> dict[str, Any]:
    """The result as one dict of per-sequence arrays: res.pkl / res_2.pkl already are;
    res_1.pkl is a list of per-frame dicts, stacked here key by key."""
    if isinstance(data, dict):
        return data
    if isinstance(data, (list, tuple)) and data and all(isinstance(d, dict) for d in data):
        keys = set(data[0])
        for i, frame in enumerate(data):
            if set(frame) != keys:
                raise SourceError(path, f"[{i}]", f"the keys of frame 0 {sorted(keys)}", sorted(frame))
        return {k: _stacked([frame[k] for frame in data]) for k in keys}
    raise SourceError(path, "file", "a dict of arrays (or a list of per-frame dicts)", type(data).__name__)


def _stacked(values: list) -> Any:
    """Per-frame values -> (T, n) when numeric and of one size; else the list itself (the
    field's own check then names it)."""
    try:
        return np.stack([np.asarray(v, dtype=np.float64).reshape(-1) for v in values])
    except (TypeError, ValueError):
        return values


def frames_of(path: Path, name: str, value: Any, width: int, n_frames: int = -1) -> np.ndarray:
    """A per-frame field as (T, width): accepts (T, width), (T, 1, width), (T, width/3, 3) and
    a list of T arrays (how ``ob_pose`` / ``ob_trans`` are stored)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SourceError(path, name, f"a numeric (T, {width}) array", type(value).__name__) from None
    if arr.ndim >= 2 and int(np.prod(arr.shape[1:])) == width:
        arr = arr.reshape(arr.shape[0], width)
    return check_array(path, name, arr, (n_frames, width))


ADAPTER = InterCapAdapter()
