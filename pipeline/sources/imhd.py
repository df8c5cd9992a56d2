"""IMHD (IMHD^2) as released: SMPL-H pickles per capture part, centred object templates.

Layout under the release root (``shared/reference/sources.md``):

- ``ground_truth/<date>/<segment>/<sequence>/gt_<part>_<start>_<end>.pkl``: plain pickles
  (read through the restricted unpickler) of ``smplPose`` (T,>=66: root [:3], body
  [3:66]), ``smplHandPose`` (T,90: left [:45], right [45:], relative to the flat hand),
  ``smplShape`` (T,16), ``smplTrans`` (T,3), ``objectRot`` (T,3) axis-angle,
  ``objectTrans`` (T,3). Each file is one sequence. ``segment`` is
  ``<date>_<subject>_<object>`` (the official viewer's example: ``20230910_af_skateboard``):
  the object is its third ``_`` token, the subject its first token that is not the date.
- ``object_templates/<obj>/<obj>_simplified_transformed.obj``: posed as
  ``(v - mean) @ R.T + t`` with the mean of its vertices. The release names the bat's
  template ``baseball`` while its segments say ``bat``.

SMPL-H neutral, 16 betas, 60 fps. Each capture date has its own calibrated world whose up
axis is unconfirmed: with ``up_axis: auto`` (the default) it is found per sequence from
the body (the pelvis's up direction averaged over the frames, snapped to the nearest
signed axis) and recorded in ``extra`` (``up_axis``, ``up_cosine``, ``world_to_yup``);
``world_to_yup`` of the adapter is then the identity and the per-sequence one applies.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from pydantic import Field

from pipeline.geometry.frames import rotation_between_vectors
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
    mesh_template,
    read_pickle,
    read_templates,
    rotation_matrices,
    sequence_betas,
)

FPS = 60.0
GT_DIR = "ground_truth"
TEMPLATE_DIR = "object_templates"
TEMPLATE_SUFFIX = "_simplified_transformed.obj"
OBJECT_ALIASES = {"bat": "baseball"}
AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


class Options(AdapterOptions):
    """IMHD reading choices (``sources.imhd.options``)."""

    up_axis: Literal["auto", "+x", "-x", "+y", "-y", "+z", "-z"] = "auto"
    """The world's up axis in the ground-truth files: ``auto`` finds it per sequence from
    the body's orientation; a fixed axis applies to every sequence."""
    min_up_cosine: float = Field(0.8, ge=0.0, le=1.0)
    """With ``auto``: the averaged body up direction must lie within this cosine of a
    signed axis, else the sequence is rejected (set ``up_axis`` for such releases)."""


def up_to_yup(axis: str) -> np.ndarray:
    """The smallest rotation (3,3) taking the signed axis ``axis`` ('+z', ...) onto +y."""
    source = torch.tensor(AXES[axis], dtype=torch.float64)
    rot = rotation_between_vectors(source, torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64)).numpy()
    return np.round(rot, 12) + 0.0  # entries are 0 and +-1: drop float noise


def body_up_axis(global_orient: np.ndarray) -> tuple[str, float]:
    """Signed axis nearest the body's mean up direction, and their cosine.

    global_orient (T,3) axis-angle; the body's up is the rest model's +y turned by the
    root rotation, ``R(global_orient) @ (0, 1, 0)``, averaged over frames.
    """
    up = rotation_matrices(global_orient)[:, :, 1].mean(axis=0)
    norm = float(np.linalg.norm(up))
    if norm == 0.0:
        return "+y", 0.0
    up = up / norm
    best = max(AXES, key=lambda a: float(np.dot(AXES[a], up)))
    return best, float(np.dot(AXES[best], up))


@dataclass
class IMHDAdapter(AdapterBase):
    """Reads an IMHD release; see the module docstring."""

    options: Options = field(default_factory=Options)
    name: str = "imhd"
    world_to_yup: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        axis = self.options.up_axis
        self.world_to_yup = np.eye(3) if axis == "auto" else up_to_yup(axis)

    def items(self, root: Path) -> list[str]:
        root = Path(root)
        return sorted(p.relative_to(root).as_posix() for p in (root / GT_DIR).rglob("gt_*.pkl"))

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root = Path(root)
        path = root / item
        subject, obj, name = _names(root, path)
        data = read_pickle(path)
        if not isinstance(data, dict):
            raise SourceError(path, "file", "a dict of arrays", type(data).__name__)
        pose = check_array(path, "smplPose", data.get("smplPose"), (-1, -1))
        n = pose.shape[0]
        check_frames(path, "smplPose", n)
        if pose.shape[1] < 66:
            raise SourceError(path, "smplPose", "at least 66 values per frame (root + 21 body joints)", pose.shape[1])
        hand = check_array(path, "smplHandPose", data.get("smplHandPose"), (n, 90))
        transl = check_array(path, "smplTrans", data.get("smplTrans"), (n, 3))
        betas, spread = sequence_betas(path, "smplShape", data.get("smplShape"), 16, n)
        rotation = check_array(path, "objectRot", data.get("objectRot"), (n, 3))
        translation = check_array(path, "objectTrans", data.get("objectTrans"), (n, 3))
        frames = {
            "body/transl": transl, "body/global_orient": pose[:, :3],
            "body/body_pose": pose[:, 3:66].reshape(n, 21, 3),
            "body/left_hand_pose": hand[:, :45].reshape(n, 15, 3),
            "body/right_hand_pose": hand[:, 45:].reshape(n, 15, 3),
            "object/rotation": rotation, "object/translation": translation,
        }
        extra = {"betas_spread": spread, "start_time": _start_frame(path) / FPS, **self._up(path, pose[:, :3])}
        return [NativeSequence(
            name=name, subject=subject, object=obj, gender="neutral", body_model="smplh", fps=FPS,
            frames=frames, betas=betas, file=str(path), extra=extra,
        )]

    def _up(self, path: Path, global_orient: np.ndarray) -> dict[str, Any]:
        if self.options.up_axis != "auto":
            axis, cosine = self.options.up_axis, float("nan")
        else:
            axis, cosine = body_up_axis(global_orient)
            if cosine < self.options.min_up_cosine:
                raise SourceError(path, "smplPose", f"a body whose mean up direction is within cosine "
                                  f"{self.options.min_up_cosine:g} of an axis (to find the world's up "
                                  "axis; else set sources.imhd.options.up_axis)", f"cosine {cosine:.3f}")
        return {"up_axis": axis, "up_cosine": cosine, "world_to_yup": up_to_yup(axis).tolist()}

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        folders = sorted(p for p in (Path(root) / TEMPLATE_DIR).glob("*") if p.is_dir())
        return read_templates({f.name: partial(mesh_template, f / f"{f.name}{TEMPLATE_SUFFIX}") for f in folders},
                              failed)


def _names(root: Path, path: Path) -> tuple[str, str, str]:
    """(subject, object, native name) from ``ground_truth/<date>/<segment>/<sequence>/gt_*.pkl``."""
    rel = path.relative_to(root / GT_DIR)
    if len(rel.parts) != 4:
        raise SourceError(path, "path", f"{GT_DIR}/<date>/<segment>/<sequence>/gt_<part>_<start>_<end>.pkl",
                          str(rel))
    date, segment = rel.parts[0], rel.parts[1]
    tokens = segment.split("_")
    if len(tokens) < 3 or not all(tokens):
        raise SourceError(path, "segment name", "'<date>_<subject>_<object>' (three '_' tokens or more)", segment)
    subject = next(t for t in tokens if t != date)
    templates = root / TEMPLATE_DIR
    candidates = ["_".join(tokens[2:]), tokens[2], OBJECT_ALIASES.get(tokens[2], tokens[2])]
    obj = next((c for c in candidates if (templates / c).is_dir()), tokens[2])
    return subject, obj, str(rel.with_suffix(""))


ADAPTER = IMHDAdapter()


def _start_frame(path: Path) -> int:
    """First frame of a part file ``gt_<part>_<start>_<end>.pkl`` in its sequence (0 if unnamed)."""
    parts = path.stem.split("_")
    return int(parts[2]) if len(parts) == 4 and parts[2].isdigit() else 0
