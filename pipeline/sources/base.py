"""What a source adapter gives the ingest stage, what it is given (`BodyModels`), and the
error it raises on bad input.

An adapter reads one release exactly as it lies on disk (``shared/reference/sources.md``)
and returns `NativeSequence`s: the source's own world frame and frame rate, but already
in the contract's field layout (full 15x3 axis-angle hands relative to the flat hand;
object axis-angle about the centred template).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from pipeline.body.forward import rest_pelvis
from pipeline.body.models import body_layer, hand_pca
from schemas.shards import FRAME_ARRAYS, OBJECT_SCALE

# what every adapter gives; ``object/scale`` only where the source scales the object per frame
BODY_OBJECT_ARRAYS = tuple(k for k in FRAME_ARRAYS if k not in ("markers", "time", OBJECT_SCALE))
NUM_BETAS = 16  # betas are stored zero-padded to 16; the row says how many are real


class SourceError(ValueError):
    """Bad input: names the file, the field and what was expected."""

    def __init__(self, path: str | os.PathLike, field: str, expected: str, found: Any = None):
        self.path, self.field, self.expected, self.found = str(path), field, expected, found
        msg = f"{path}: field '{field}': expected {expected}"
        if found is not None:
            msg += f", found {found}"
        super().__init__(msg)

    def __reduce__(self):  # rebuilt from its fields when it crosses a process boundary
        return (SourceError, (self.path, self.field, self.expected, self.found))


@dataclass
class NativeSequence:
    """One sequence as read, in the source's own frame and fps, contract field layout."""

    name: str  # native name; seq_id is '<source>/<name>'
    subject: str
    object: str
    gender: str  # male | female | neutral
    body_model: str  # smplx | smplh
    fps: float
    frames: dict[str, np.ndarray]  # the BODY_OBJECT_ARRAYS (+ object/scale), float, frame axis first
    betas: np.ndarray  # (num_betas,)
    file: str  # the file it came from (for messages and provenance)
    text: list[str] = field(default_factory=list)
    action: str = ""  # the action label the source ships for it (InterAct's action.txt); "" where none
    frame_times: np.ndarray | None = None  # (T,) seconds, where the source has gaps
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.frames["body/transl"].shape[0])


@dataclass
class ObjectTemplate:
    """A centred object template: ``v = R @ vertices + t`` in the source frame."""

    vertices: np.ndarray  # (V,3), centred at its vertex mean
    faces: np.ndarray  # (F,3) int
    # what the adapter measured about the template (JSON values); ingest keeps them as the
    # object group's attributes
    notes: dict[str, Any] = field(default_factory=dict)


class SourceAdapter(Protocol):
    """One per dataset, in ``pipeline/sources/<name>.py``."""

    name: str
    world_to_yup: np.ndarray  # (3,3) fixed rotation from the source frame to y-up

    def items(self, root: Path) -> list[str]:
        """The input items (files, relative to root), sorted; each is read on its own."""
        ...

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        """All sequences in one item; raises `SourceError` on bad input.

        ``models`` gives the body-model quantities a source's layout needs to reach the
        contract's (hand PCA bases, the rest pelvis).
        """
        ...

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        """Centred templates by object name, each read on its own (`common.read_templates`):
        an unreadable one raises its `SourceError`, or is put in ``failed`` where given."""
        ...

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        """Per-subject v_template (V,3) where the source has them (GRAB), else empty."""
        ...


@dataclass(frozen=True)
class BodyModels:
    """The body models under ``root`` (``body_models.root``), as an adapter asks for them.

    Only the path is held, so it pickles into a worker process; layers are built and
    cached there, once per process.
    """

    root: str

    def hand_pca(self, family: str, gender: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(components_left (45,45), mean_left (45,), components_right, mean_right)."""
        return hand_pca(self.root, family, gender)

    def rest_pelvis(self, family: str, gender: str, betas: np.ndarray,
                    v_template: np.ndarray | None = None) -> np.ndarray:
        """The pelvis joint J0 (3,) at rest for ``betas`` (k,) (and ``v_template`` (V,3)):
        what smplx rotates the body about, so where the pelvis sits at zero ``transl``."""
        betas = np.asarray(betas, dtype=np.float64)
        template = None if v_template is None else np.ascontiguousarray(v_template, dtype=np.float64)
        layer = _layer(self.root, family, gender, betas.shape[0],
                       None if template is None else template.tobytes(),
                       None if template is None else template.shape)
        return rest_pelvis(layer, betas)


@lru_cache(maxsize=8)
def _layer(root: str, family: str, gender: str, num_betas: int, template: bytes | None,
           template_shape: tuple[int, ...] | None):
    # the template travels as bytes so that it can be part of the cache key
    v_template = None if template is None else np.frombuffer(template).reshape(template_shape).copy()
    return body_layer(root, family, gender, num_betas=num_betas, v_template=v_template, dtype=torch.float64)


def check_array(path, name: str, value: Any, shape: tuple, *, finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (-1 = any length); else `SourceError`.

    Used by every adapter so that a missing key, a wrong shape and NaN/Inf values are
    reported the same way: file, field, expected.
    """
    if value is None:
        raise SourceError(path, name, f"an array of shape {_fmt(shape)}", "nothing (missing key)")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SourceError(path, name, f"a numeric array of shape {_fmt(shape)}",
                          type(value).__name__) from None
    if arr.ndim != len(shape) or any(s not in (-1, a) for s, a in zip(shape, arr.shape, strict=True)):
        raise SourceError(path, name, f"shape {_fmt(shape)}", tuple(arr.shape))
    if finite and not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise SourceError(path, name, "finite values", f"NaN/Inf at index {bad}")
    return arr


def check_frames(path, name: str, n_frames: int, minimum: int = 2) -> None:
    if n_frames < minimum:
        raise SourceError(path, name, f"at least {minimum} frames", n_frames)


def _fmt(shape: tuple) -> str:
    return "(" + ", ".join("T" if s == -1 else str(s) for s in shape) + ")"


def pad_betas(betas: np.ndarray) -> np.ndarray:
    out = np.zeros(NUM_BETAS)
    out[: min(NUM_BETAS, betas.shape[-1])] = betas[:NUM_BETAS]
    return out
