"""HODome (NeuralDome) as released: SMPL-X bodies (2026) or SMPL-H (legacy), object matrices.

Layout under the release root (``shared/reference/sources.md``, "Corrections"), as the
NeuralDome toolbox (github.com/Juzezhang/NeuralDome_Toolbox) writes and reads it:

- ``smplx/<subjectNN_obj>.npz`` (2026): ``frame_ids`` (T,), ``betas`` (T,10), ``global_orient``,
  ``transl``, ``jaw_pose``, ``leye_pose``, ``reye_pose`` (T,3), ``body_pose`` (T,63),
  ``left_hand_pose`` / ``right_hand_pose`` (T,45) full axis-angle, ``expression``, ``gender``
  (neutral). The toolbox (``scripts/utils/pose_source.py``) poses them with
  ``smplx.create(use_pca=False, flat_hand_mean=True)`` (`Options.flat_hand_mean`). Jaw, eyes
  and expression have no place in the data contract and are not read.
- ``smplh/<seq>.npz`` (legacy): written by the toolbox's ``scripts/process_all_ground.py``
  from EasyMocap's per-frame JSON: ``betas`` (T,1,16) (EasyMocap ``shapes``), ``poses``
  (T,1,W), ``Rh``, ``Th`` (T,1,3), ``gender`` neutral, 60 fps, already ground-aligned.
  That script has already turned ``Th`` into the standard SMPL convention,
  ``Th = Th_easymocap - J0 + R(Rh) J0`` (``convert_to_standard_smpl_Th``), which is smplx's
  ``transl`` for ``global_orient = Rh * poses[:3]``: it is read as it is
  (`Options.legacy_translation` converts raw EasyMocap output instead). ``W`` is one of the
  layouts of the toolbox's EasyMocap SMPL-H models (``models/body_models_easymocap``), all
  with PCA-12 hands on MANO's (non-flat) hand mean (``cfg_hand``: ``use_pca``,
  ``use_flat_mean=False``, ``num_pca_comps=12``):
  156 = root, body and both hands as LBS takes them (``SMPLHModel.extend_poses`` returns
  them unchanged; the released files hold these); 63 = body only without the root
  (``SMPLHModel``: the root rotation is zero, the hands come from ``handl`` / ``handr``
  (T,1,12) PCA coefficients where the file has them, else the hand mean); 90 = root, body
  and 12 PCA coefficients per hand (``SMPLlayer.extend_pose``). Any other width is refused.
- ``object/<seq>.npz``: ``object_R`` (T,3,3), ``object_T`` (T,1,3), ``mocap_frame_rate`` (60).
  Downloads made before 30 June 2024 store ``object_R`` transposed (the toolbox README's
  update of that day): `Options.object_rotation_transposed`.
- ``scaned_object/<obj>/<obj>_face1000.obj`` (or inside ``scaned_object/<obj>.tar``): the
  template; ``v = object_R @ (v_template - mean) + object_T`` with the mean of its vertices
  (``process_all_ground.py``: ``T += mean_V @ R.T``).

The world is ground-aligned and y-up (metres): ``world_to_yup`` is the identity. The
subject is the first ``_`` token of the sequence name, the object the last.
"""

from __future__ import annotations

import io
import tarfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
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
    AdapterBase,
    AdapterOptions,
    centred_template,
    check_gender,
    check_rotations,
    hands_from_pca,
    matrices_to_axis_angle,
    mesh_template,
    positive_number,
    read_mesh,
    read_npz,
    read_templates,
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
    legacy_translation: Literal["standard", "easymocap"] = "standard"
    """What ``Th`` of legacy ``smplh/`` files means: ``standard`` (the released files: the
    toolbox's process_all_ground.py already wrote smplx's ``transl``, Th - J0 + R(Rh) J0);
    ``easymocap``: raw EasyMocap output, ``v = R(Rh) @ lbs(poses) + Th``, converted here."""
    object_rotation_transposed: bool = False
    """True for downloads made before 30 June 2024, whose ``object_R`` holds the transposed
    rotation (NeuralDome toolbox README, update of 30 June 2024): the matrix is transposed back."""
    object_frames: Literal["auto", "frame_ids", "rows"] = "auto"
    """How ``object/<seq>.npz`` rows match body rows: by the body's ``frame_ids`` (the
    NeuralDome viewer indexes ``object_R[frame]``), row by row, or ``auto``: rows when the
    object has exactly one row per body row, else ``frame_ids``."""


@dataclass
class HODomeAdapter(AdapterBase):
    """Reads a HODome release (either body layout); see the module docstring."""

    options: Options = field(default_factory=Options)
    name: str = "hodome"
    world_to_yup: np.ndarray = field(default_factory=lambda: np.eye(3))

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

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        folder = Path(root) / "scaned_object"
        readers = {e.stem: partial(_tar_template, e) for e in sorted(folder.glob("*.tar"))}
        # an unpacked folder wins over its archive
        readers.update({e.name: partial(mesh_template, e / f"{e.name}_face1000.obj")
                        for e in sorted(folder.glob("*")) if e.is_dir()})
        return read_templates(readers, failed)


def _tar_template(archive: Path) -> ObjectTemplate:
    return centred_template(*_mesh_from_tar(archive))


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
    So ``R_g = R_h R_0`` and ``t = R_h J0 + Th - J0`` (``root_pose`` = the LBS root
    rotation R_0 (T,3), J0 (3,) the rest pelvis) - the toolbox's ``convert_to_standard_smpl_Th``.
    """
    r_h = rotation_matrices(rh)
    orient = matrices_to_axis_angle(r_h @ rotation_matrices(root_pose))
    return orient, r_h @ pelvis + th - pelvis


LEGACY_PCA = 12  # the toolbox's cfg_hand.num_pca_comps
LEGACY_WIDTHS = {
    156: "root, body and full hands (SMPLHModel, as LBS takes them)",
    63: "body without root (SMPLHModel; hands from handl/handr or the hand mean)",
    66 + 2 * LEGACY_PCA: f"root, body and {LEGACY_PCA} hand PCA coefficients per hand (SMPLlayer)",
}


def _legacy_pose(path: Path, data: Mapping, poses: np.ndarray, models: BodyModels):
    """(root (T,3), body (T,21,3), left, right (T,15,3) relative to the flat hand, layout) of
    legacy ``poses`` (T,W), by its width (`LEGACY_WIDTHS`)."""
    n, width = poses.shape
    if width not in LEGACY_WIDTHS:
        raise SourceError(path, "poses", "a width of " + ", ".join(f"{w} ({what})" for w, what in
                                                                  LEGACY_WIDTHS.items()), width)
    if width == 156:
        return (poses[:, :3], poses[:, 3:66].reshape(n, 21, 3), poses[:, 66:111].reshape(n, 15, 3),
                poses[:, 111:156].reshape(n, 15, 3), "full")
    comps_l, mean_l, comps_r, mean_r = models.hand_pca("smplh", "neutral")
    if width == 63:
        coeffs = [_flat(data.get(k)) for k in ("handl", "handr")]
        if coeffs[0] is None and coeffs[1] is None:
            coeffs, held = [np.zeros((n, 0))] * 2, "mean"  # SMPLHModel: no handl/handr -> the mean hand
        else:
            coeffs = [check_array(path, k, c, (n, -1)) for k, c in zip(("handl", "handr"), coeffs, strict=True)]
            if coeffs[0].shape[1] != coeffs[1].shape[1] or not 1 <= coeffs[0].shape[1] <= 45:
                raise SourceError(path, "handr", f"as many PCA coefficients as handl ({coeffs[0].shape[1]}, "
                                  "1 to 45)", coeffs[1].shape[1])
            held = f"pca{coeffs[0].shape[1]}"
        root, body = np.zeros((n, 3)), poses
    else:
        coeffs = [poses[:, 66 : 66 + LEGACY_PCA], poses[:, 66 + LEGACY_PCA :]]
        root, body, held = poses[:, :3], poses[:, 3:66], f"pca{LEGACY_PCA}"
    left = hands_from_pca(coeffs[0], comps_l, mean_l, False)
    right = hands_from_pca(coeffs[1], comps_r, mean_r, False)
    return root, body.reshape(n, 21, 3), left, right, held


def _legacy_body(path: Path, data: Mapping, models: BodyModels, options: Options):
    poses = check_array(path, "poses", _flat(data.get("poses")), (-1, -1))
    n = poses.shape[0]
    check_frames(path, "poses", n)
    rh = check_array(path, "Rh", _flat(data.get("Rh")), (n, 3))
    th = check_array(path, "Th", _flat(data.get("Th")), (n, 3))
    betas, spread = sequence_betas(path, "betas", _flat(data.get("betas")), 16, n)
    root, body_pose, left, right, held = _legacy_pose(path, data, poses, models)
    if options.legacy_translation == "easymocap":
        orient, transl = legacy_root(rh, th, root, models.rest_pelvis("smplh", "neutral", betas))
    else:  # process_all_ground.py wrote Th = Th - J0 + R(Rh) J0: smplx's transl for R(Rh) R_0
        orient, transl = matrices_to_axis_angle(rotation_matrices(rh) @ rotation_matrices(root)), th
    body = {
        "body/transl": transl, "body/global_orient": orient, "body/body_pose": body_pose,
        "body/left_hand_pose": left, "body/right_hand_pose": right,
    }
    return body, betas, "neutral", {"layout": "smplh-legacy", "hands": held, "betas_spread": spread,
                                    "legacy_translation": options.legacy_translation}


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
    if options.object_rotation_transposed:
        rotation = np.swapaxes(rotation, -1, -2)
    extra["object_rotation_transposed"] = options.object_rotation_transposed
    translation = check_array(path, "object_T", _flat(data.get("object_T")), (n_obj, 3))[rows]
    extra["object_frames"] = mode
    if "mocap_frame_rate" in data:
        fps = positive_number(path, "mocap_frame_rate", data["mocap_frame_rate"])
    else:
        fps = FPS
        extra["mocap_frame_rate"] = f"absent: {FPS:g} assumed"
    return matrices_to_axis_angle(rotation), translation, fps


ADAPTER = HODomeAdapter()
