"""HODome (NeuralDome) as released: SMPL-X bodies (2026) or SMPL-H (legacy), object matrices.

Layout under the release root (``shared/reference/sources.md``):

- ``smplx/<subjectNN_obj>.npz`` (2026): ``frame_ids`` (T,), ``betas`` (T,10), ``global_orient``,
  ``transl``, ``jaw_pose``, ``leye_pose``, ``reye_pose`` (T,3), ``body_pose`` (T,63),
  ``left_hand_pose`` / ``right_hand_pose`` (T,45) full axis-angle, ``expression``, ``gender``
  (neutral). The NeuralDome tools pose them with ``smplx.create(use_pca=False,
  flat_hand_mean=True)`` (`Options.flat_hand_mean`). Jaw, eyes and expression have no
  place in the data contract and are not read.
- ``smplh/<seq>.npz`` (legacy): ``betas`` (T,1,16), ``poses`` (T,1,W), ``Rh``, ``Th`` (T,1,3),
  SMPL-H neutral in EasyMocap's convention ``v = R(Rh) @ lbs(poses) + Th``: the root
  rotation ``Rh`` turns about the model origin, not the pelvis. ``W`` is unconfirmed:
  156 (full hands, used as they are) or 66 + 2k (k hand PCA components per hand).
- ``object/<seq>.npz``: ``object_R`` (T,3,3), ``object_T`` (T,1,3), ``mocap_frame_rate`` (60).
- ``scaned_object/<obj>/<obj>_face1000.obj`` (or inside ``scaned_object/<obj>.tar``): the
  template; ``v = object_R @ (v_template - mean) + object_T`` with the mean of its vertices.

The world is ground-aligned and y-up (metres): ``world_to_yup`` is the identity. The
subject is the first ``_`` token of the sequence name, the object the last.
"""

from __future__ import annotations

import io
import tarfile
from collections.abc import Mapping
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
    AdapterOptions,
    centred_template,
    check_gender,
    check_rotations,
    hands_from_pca,
    matrices_to_axis_angle,
    parse_options,
    positive_number,
    read_mesh,
    read_npz,
    rotation_matrices,
    sequence_betas,
)

FPS = 60.0
GENDERS = ("male", "female", "neutral")


class Options(AdapterOptions):
    """HODome reading choices where the release is not documented (``sources.hodome.options``)."""

    layout: Literal["auto", "smplx", "smplh"] = "auto"
    """Body files to read: ``auto`` takes ``smplx/<seq>.npz`` where a sequence has one and
    the legacy ``smplh/<seq>.npz`` otherwise; ``smplx`` / ``smplh`` read only that folder."""
    flat_hand_mean: bool = True
    """``smplx/`` hand poses are relative to the flat hand (True, as the NeuralDome tools
    pose them with ``flat_hand_mean=True``); False: relative to the model's hand mean."""
    legacy_pca_flat_hand_mean: bool = False
    """EasyMocap's ``use_flat_mean`` for legacy ``smplh/`` files with PCA hands; the
    NeuralDome toolbox sets it False (the MANO hand mean is added to the PCA pose)."""
    object_frames: Literal["auto", "frame_ids", "rows"] = "auto"
    """How ``object/<seq>.npz`` rows match body rows: by the body's ``frame_ids`` (the
    NeuralDome viewer indexes ``object_R[frame]``), row by row, or ``auto``: rows when the
    object has exactly one row per body row, else ``frame_ids``."""


@dataclass
class HODomeAdapter:
    """Reads a HODome release (either body layout); see the module docstring."""

    options: Options = field(default_factory=Options)
    name: str = "hodome"
    world_to_yup: np.ndarray = field(default_factory=lambda: np.eye(3))

    @classmethod
    def with_options(cls, raw: dict[str, Any] | None) -> HODomeAdapter:
        return cls(parse_options(Options, "hodome", raw))

    def items(self, root: Path) -> list[str]:
        root = Path(root)
        found = {layout: {p.stem: p for p in (root / layout).glob("*.npz")} for layout in ("smplx", "smplh")}
        chosen = {**found["smplh"], **found["smplx"]} if self.options.layout == "auto" else found[self.options.layout]
        return sorted(p.relative_to(root).as_posix() for p in chosen.values())

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root = Path(root)
        path = root / item
        name = path.stem
        tokens = name.split("_")
        if len(tokens) < 2 or not all(tokens):
            raise SourceError(path, "sequence name", "'<subject>_<object>' (e.g. subject01_baseball)", name)
        data = read_npz(path)
        if path.parent.name == "smplx":
            body, betas, gender, extra = _smplx_body(path, data, models, self.options)
        else:
            body, betas, gender, extra = _legacy_body(path, data, models, self.options)
        frame_ids = _frame_ids(path, data, body["body/transl"].shape[0], extra)
        rotation, translation, fps = _object_pose(root / "object" / f"{name}.npz", frame_ids, self.options, extra)
        gaps = bool(np.any(np.diff(frame_ids) != 1))
        return [NativeSequence(
            name=name, subject=tokens[0], object=tokens[-1], gender=gender,
            body_model="smplx" if extra["layout"] == "smplx" else "smplh", fps=fps,
            frames={**body, "object/rotation": rotation, "object/translation": translation},
            betas=betas, file=str(path), frame_times=frame_ids / fps if gaps else None, extra=extra,
        )]

    def objects(self, root: Path) -> dict[str, ObjectTemplate]:
        out: dict[str, ObjectTemplate] = {}
        for entry in sorted((Path(root) / "scaned_object").glob("*")):
            if entry.is_dir():
                out[entry.name] = centred_template(*read_mesh(entry / f"{entry.name}_face1000.obj"))
        for entry in sorted((Path(root) / "scaned_object").glob("*.tar")):
            if entry.stem not in out:
                out[entry.stem] = centred_template(*_mesh_from_tar(entry))
        return out

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        return {}


def _mesh_from_tar(archive: Path) -> tuple[np.ndarray, np.ndarray]:
    wanted = f"{archive.stem}_face1000.obj"
    try:
        with tarfile.open(archive) as tar:
            member = next((m for m in tar.getmembers() if m.isfile() and Path(m.name).name == wanted), None)
            if member is None:
                raise SourceError(archive, wanted, f"a member named {wanted} in the archive", "none")
            data = tar.extractfile(member).read()
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise SourceError(archive, "file", "a readable tar archive", f"{type(exc).__name__}: {exc}") from None
    return read_mesh(archive.with_name(wanted), io.BytesIO(data))


def _flat(value: Any) -> Any:
    """(T,J,3) joint rotations -> (T,J*3); (T,1,D) (EasyMocap's one person a frame) -> (T,D)."""
    if value is not None and np.ndim(value) == 3:
        arr = np.asarray(value)
        return arr[:, 0] if arr.shape[1] == 1 else arr.reshape(arr.shape[0], -1)
    return value


def _gender(path: Path, data: Mapping) -> str:
    if "gender" not in data:
        return "neutral"  # the release is neutral throughout
    return check_gender(path, "gender", data["gender"], GENDERS)


def _smplx_body(path: Path, data: Mapping, models: BodyModels, options: Options):
    transl = check_array(path, "transl", data.get("transl"), (-1, 3))
    n = transl.shape[0]
    check_frames(path, "transl", n)

    def pose(key: str, width: int) -> np.ndarray:
        return check_array(path, key, _flat(data.get(key)), (n, width))

    gender = _gender(path, data)
    left, right = pose("left_hand_pose", 45), pose("right_hand_pose", 45)
    if not options.flat_hand_mean:
        _, mean_l, _, mean_r = models.hand_pca("smplx", gender)
        left, right = left + mean_l, right + mean_r
    betas, spread = sequence_betas(path, "betas", data.get("betas"), 10, n)
    body = {
        "body/transl": transl, "body/global_orient": pose("global_orient", 3),
        "body/body_pose": pose("body_pose", 63).reshape(n, 21, 3),
        "body/left_hand_pose": left.reshape(n, 15, 3), "body/right_hand_pose": right.reshape(n, 15, 3),
    }
    return body, betas, gender, {"layout": "smplx", "flat_hand_mean": options.flat_hand_mean,
                                 "betas_spread": spread}


def legacy_root(rh: np.ndarray, th: np.ndarray, root_pose: np.ndarray, pelvis: np.ndarray):
    """EasyMocap root (``Rh`` about the origin, ``Th``) -> smplx (global_orient, transl) (T,3).

    EasyMocap: ``v = R_h (R_0 (x - J0) + J0) + Th``; smplx: ``v = R_g (x - J0) + J0 + t``.
    So ``R_g = R_h R_0`` and ``t = R_h J0 + Th - J0`` (``root_pose`` = ``poses[:, :3]``,
    J0 (3,) the rest pelvis).
    """
    r_h = rotation_matrices(rh)
    orient = matrices_to_axis_angle(r_h @ rotation_matrices(root_pose))
    return orient, r_h @ pelvis + th - pelvis


def _legacy_hands(path: Path, poses: np.ndarray, models: BodyModels, options: Options):
    """Full hands (T,15,3) x 2 relative to the flat hand, and what the file held."""
    width = poses.shape[1]
    if width == 156:
        return poses[:, 66:111].reshape(-1, 15, 3), poses[:, 111:156].reshape(-1, 15, 3), "full"
    k = (width - 66) // 2
    if (width - 66) % 2 or not 1 <= k <= 45:
        raise SourceError(path, "poses", "width 156 (full hands) or 66 + 2k (k hand PCA components)", width)
    comps_l, mean_l, comps_r, mean_r = models.hand_pca("smplh", "neutral")
    flat = options.legacy_pca_flat_hand_mean
    left = hands_from_pca(poses[:, 66 : 66 + k], comps_l, mean_l, flat)
    right = hands_from_pca(poses[:, 66 + k :], comps_r, mean_r, flat)
    return left, right, f"pca{k}"


def _legacy_body(path: Path, data: Mapping, models: BodyModels, options: Options):
    poses = check_array(path, "poses", _flat(data.get("poses")), (-1, -1))
    n = poses.shape[0]
    check_frames(path, "poses", n)
    if poses.shape[1] < 66:
        raise SourceError(path, "poses", "at least 66 values per frame (root + 21 body joints)", poses.shape[1])
    rh = check_array(path, "Rh", _flat(data.get("Rh")), (n, 3))
    th = check_array(path, "Th", _flat(data.get("Th")), (n, 3))
    betas, spread = sequence_betas(path, "betas", _flat(data.get("betas")), 16, n)
    left, right, held = _legacy_hands(path, poses, models, options)
    pelvis = models.rest_pelvis("smplh", "neutral", betas)
    orient, transl = legacy_root(rh, th, poses[:, :3], pelvis)
    body = {
        "body/transl": transl, "body/global_orient": orient,
        "body/body_pose": poses[:, 3:66].reshape(n, 21, 3),
        "body/left_hand_pose": left, "body/right_hand_pose": right,
    }
    return body, betas, "neutral", {"layout": "smplh-legacy", "hands": held, "betas_spread": spread}


def _frame_ids(path: Path, data: Mapping, n: int, extra: dict[str, Any]) -> np.ndarray:
    if "frame_ids" not in data:
        extra["frame_ids"] = "absent: consecutive from 0"
        return np.arange(n)
    ids = check_array(path, "frame_ids", np.asarray(data["frame_ids"]).reshape(-1), (n,))
    if np.any(ids < 0) or np.any(ids != np.round(ids)) or np.any(np.diff(ids) <= 0):
        raise SourceError(path, "frame_ids", "strictly increasing non-negative integers")
    return ids.astype(np.int64)


def _object_pose(path: Path, frame_ids: np.ndarray, options: Options, extra: dict[str, Any]):
    """(axis-angle (T,3), translation (T,3), fps) of the object at the body's frames."""
    data = read_npz(path)
    raw = data.get("object_R")
    n_obj = int(np.shape(raw)[0]) if raw is not None and np.ndim(raw) else 0
    n = frame_ids.shape[0]
    mode = options.object_frames
    if mode == "auto":
        mode = "rows" if n_obj == n else "frame_ids"
    if mode == "rows" and n_obj != n:
        raise SourceError(path, "object_R", f"{n} frames (one per body row)", n_obj)
    if mode == "frame_ids" and n_obj <= frame_ids[-1]:
        raise SourceError(path, "object_R", f"{n} frames (one per body row) or more than "
                          f"{int(frame_ids[-1])} (indexed by the body's frame_ids)", n_obj)
    rows = np.arange(n) if mode == "rows" else frame_ids
    rotation = check_rotations(path, "object_R", raw, n_obj)[rows]
    translation = check_array(path, "object_T", _flat(data.get("object_T")), (n_obj, 3))[rows]
    extra["object_frames"] = mode
    if "mocap_frame_rate" in data:
        fps = positive_number(path, "mocap_frame_rate", data["mocap_frame_rate"])
    else:
        fps = FPS
        extra["mocap_frame_rate"] = f"absent: {FPS:g} assumed"
    return matrices_to_axis_angle(rotation), translation, fps


ADAPTER = HODomeAdapter()
