"""Reading and checking native input: the helpers the source adapters share.

Files are read without running pickled code (`pipeline.io.safe_pickle`) and meshes with
their vertices exactly as listed; every failure is a `SourceError` naming the file, the
field and what was expected. Also here: the fixed world rotations more than one source
uses, and the few conversions every adapter applies on the way to the contract layout
(hand PCA, rotation matrices, poses of a re-centred template).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import fields
from functools import lru_cache
from pathlib import Path
from typing import Any, BinaryIO, Self

import numpy as np
import torch
import trimesh
from pydantic import BaseModel, ConfigDict, ValidationError

from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from pipeline.io.safe_pickle import UnsafePickleError, load_npz, load_pickle
from pipeline.sources.base import ObjectTemplate, SourceError, check_array

# z-up -> y-up: +z goes to +y, +y to -z (a -90 deg turn about x).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
# OpenCV camera (y down, z forward) -> y-up: a half turn about x. The camera's tilt is
# left for the align stage, which measures it from the data.
Y_DOWN_TO_Y_UP = np.diag([1.0, -1.0, -1.0])
# How far from orthonormal a rotation matrix stored in float32 may be.
ORTHONORMAL_TOLERANCE = 1e-3


# -- options -------------------------------------------------------------------------------


class AdapterOptions(BaseModel):
    """Base of each adapter's ``Options`` (``sources.<name>.options`` in params.yaml)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def parse_options(model: type[AdapterOptions], source: str, raw: dict[str, Any] | None) -> AdapterOptions:
    """``raw`` validated by ``model``; ValueError naming each bad ``sources.<source>.options`` key."""
    try:
        return model.model_validate(dict(raw or {}))
    except ValidationError as err:
        lines = [f"sources.{source}.options.{'.'.join(map(str, e['loc']))}: {e['msg']} "
                 f"(allowed: {', '.join(model.model_fields)})" for e in err.errors()]
        raise ValueError("\n".join(lines)) from None


class AdapterBase:
    """What every adapter dataclass shares beyond its fields, ``options`` (defaulting to
    the module's ``Options``), ``name`` and ``world_to_yup``."""

    @classmethod
    def with_options(cls, raw: dict[str, Any] | None) -> Self:
        """The adapter with ``raw`` as its ``sources.<name>.options``, validated by the
        model its ``options`` field defaults to."""
        defaults = {f.name: f for f in fields(cls)}
        return cls(parse_options(defaults["options"].default_factory, defaults["name"].default, raw))

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        """None: only GRAB releases per-subject rest meshes (it overrides this)."""
        return {}


# -- files ---------------------------------------------------------------------------------


def require_file(path: Path) -> None:
    """`SourceError` naming ``path`` unless it is a file."""
    if not path.is_file():
        raise SourceError(path, "file", "an existing file", "missing")


def file_version(path: str | os.PathLike) -> tuple[int, int]:
    """(mtime in ns, size in bytes) of a file: a cache key that changes when the file does."""
    stat = os.stat(path)
    return stat.st_mtime_ns, stat.st_size


def refused_pickle(path: Path, err: UnsafePickleError) -> SourceError:
    """The `SourceError` of a pickle the restricted unpickler refused (nothing in it ran)."""
    return SourceError(path, "pickle", "only numpy arrays, dtypes and builtin containers",
                       f"the global '{err.module}.{err.name}' (refused; nothing in the file ran)")


def read_file(path: Path, what: str, load: Callable[[Path], Any]) -> Any:
    """``load(path)``, with every failure a `SourceError` naming ``path``: missing, a pickle
    the restricted unpickler refused, or a damaged file (``what`` names the format)."""
    require_file(path)
    try:
        return load(path)
    except UnsafePickleError as err:
        raise refused_pickle(path, err) from None
    except Exception as exc:  # zip, zlib, header and pickle errors of a damaged file
        raise SourceError(path, "file", f"a readable {what}", f"{type(exc).__name__}: {exc}") from None


def read_npz(path: Path) -> dict[str, Any]:
    """Every array of an .npz (object arrays through the restricted unpickler); else `SourceError`."""
    return read_file(path, ".npz archive", load_npz)


def read_pickle(path: Path) -> Any:
    """A pickle file through the restricted unpickler; else `SourceError`."""
    return read_file(path, "pickle", load_pickle)


def read_json(path: Path, what: str = "readable JSON") -> Any:
    """A UTF-8 JSON file; else `SourceError` expecting ``what``."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SourceError(path, "file", what, f"{type(exc).__name__}: {exc}") from None


def read_mesh(path: Path, file_obj: BinaryIO | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V,3) float64 exactly as the file lists them and triangles (F,3) int64 of a
    .ply/.obj; else `SourceError`.

    Without ``maintain_order`` (OBJ) and ``fix_texture=False`` (PLY) trimesh splits vertices
    at texture seams, which moves the vertex mean the sources centre their templates by.
    ``file_obj`` reads the bytes from there (an archive member); ``path`` then only names
    the file and its format.
    """
    if file_obj is None:
        require_file(path)
    try:
        mesh = trimesh.load(file_obj if file_obj is not None else str(path), file_type=Path(path).suffix[1:],
                            force="mesh", process=False, maintain_order=True, fix_texture=False)
    except Exception as exc:  # any parser failure means an unreadable mesh
        raise SourceError(path, "mesh", "a readable triangle mesh", f"{type(exc).__name__}: {exc}") from None
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[0] < 3 or faces.shape[0] < 1:
        raise SourceError(path, "mesh", "at least 3 vertices and 1 face", f"{len(vertices)} vertices, {len(faces)} faces")
    check_array(path, "vertices", vertices, (-1, 3))
    return vertices, faces


def mesh_template(path: Path) -> ObjectTemplate:
    """The centred template of a .ply/.obj mesh file; else `SourceError` naming it."""
    return centred_template(*read_mesh(path))


def read_templates(readers: dict[str, Callable[[], ObjectTemplate]],
                   failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
    """Each object's template from its own reader, by name (sorted). An unreadable one
    raises its `SourceError`; where ``failed`` is given it is kept there instead and the
    other objects are read (ingest then rejects only the sequences that use it)."""
    out: dict[str, ObjectTemplate] = {}
    for name, read in sorted(readers.items()):
        try:
            out[name] = read()
        except SourceError as err:
            if failed is None:
                raise
            failed[name] = err
    return out


def template_mean(path: Path) -> np.ndarray:
    """Vertex mean (3,) of a mesh file, cached per file version (several sequences share one)."""
    return _template_mean(str(path), *file_version(path)).copy()


@lru_cache(maxsize=256)
def _template_mean(path: str, mtime_ns: int, size: int) -> np.ndarray:
    return read_mesh(Path(path))[0].mean(axis=0)


# -- fields --------------------------------------------------------------------------------


def need(path: Path | str, mapping: Any, key: str, where: str = "") -> Any:
    """``mapping[key]``, else `SourceError` naming ``where.key``."""
    name = f"{where}.{key}" if where else key
    if not isinstance(mapping, dict):
        raise SourceError(path, where or "file", "a dict of arrays", type(mapping).__name__)
    if key not in mapping:
        raise SourceError(path, name, "present", "missing key")
    return mapping[key]


def text(path: Path | str, name: str, value: Any) -> str:
    """A string stored as str, bytes or a 0-d/1-element array."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, bytes):
        value = value.decode()
    if not isinstance(value, str):
        raise SourceError(path, name, "a string", type(value).__name__)
    return value


def check_gender(path: Path | str, name: str, value: Any, allowed: tuple[str, ...]) -> str:
    """A gender string, stripped and lower-cased, that is one of ``allowed``; else `SourceError`."""
    gender = text(path, name, value).strip().lower()
    if gender not in allowed:
        raise SourceError(path, name, f"one of {allowed}", gender)
    return gender


def positive_number(path: Path | str, name: str, value: Any) -> float:
    """A finite number > 0 stored as a scalar or a 1-element array."""
    try:
        number = float(np.asarray(value).reshape(()))
    except (TypeError, ValueError):
        raise SourceError(path, name, "a positive number", repr(value)) from None
    if not np.isfinite(number) or number <= 0:
        raise SourceError(path, name, "a positive number", number)
    return number


def sequence_betas(path: Path | str, name: str, value: Any, width: int,
                   n_frames: int | None = None) -> tuple[np.ndarray, float]:
    """Per-sequence betas from (width,), (1,width) or per-frame (T,width) -> (betas (width,), spread).

    Per-frame betas are averaged; ``spread`` is their largest deviation from the mean (0 when
    constant), kept in ``NativeSequence.extra`` so a fit with drifting shape shows.
    """
    arr = check_array(path, name, value, (width,) if np.ndim(value) == 1 else (-1, width)).reshape(-1, width)
    if arr.shape[0] not in (1, n_frames or arr.shape[0]):
        raise SourceError(path, name, f"shape ({width},), (1, {width}) or ({n_frames}, {width})", arr.shape)
    mean = arr.mean(axis=0)
    return mean, float(np.abs(arr - mean).max())


def check_rotations(path: Path | str, name: str, value: Any, n_frames: int) -> np.ndarray:
    """(T,3,3) proper rotation matrices (orthonormal, determinant +1), else `SourceError`."""
    rot = check_array(path, name, value, (n_frames, 3, 3))
    error = np.abs(rot @ np.swapaxes(rot, -1, -2) - np.eye(3)).max(axis=(-1, -2))
    det = np.linalg.det(rot)
    bad = np.flatnonzero((error > ORTHONORMAL_TOLERANCE) | (det < 0))
    if bad.size:
        i = int(bad[0])
        raise SourceError(path, name, "rotation matrices (orthonormal, determinant +1)",
                          f"frame {i}: max |R R^T - I| = {error[i]:.3g}, det = {det[i]:.3g}")
    return rot


# -- into the contract layout -------------------------------------------------------------


def centred_template(vertices: np.ndarray, faces: np.ndarray) -> ObjectTemplate:
    """The template with vertices (V,3) moved to their mean; faces (F,3) as they are."""
    return ObjectTemplate(vertices - vertices.mean(axis=0), faces)


def hands_from_pca(coefficients: np.ndarray, components: np.ndarray, mean: np.ndarray,
                   flat_hand_mean: bool) -> np.ndarray:
    """PCA coefficients (T,k) -> full hand pose (T,15,3) relative to the flat hand.

    smplx uses the first k rows of the model's ``hands_components`` (45,45); a layer with
    ``flat_hand_mean=False`` adds ``hands_mean`` (45,) on top, which we keep in the pose.
    k = 0 gives the hand a zero-pose layer shows (the mean, or the flat hand).
    """
    k = coefficients.shape[1]
    full = coefficients @ components[:k]
    if not flat_hand_mean:
        full = full + mean
    return full.reshape(-1, 15, 3)


def rotation_matrices(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle (...,3) -> rotation matrices (...,3,3), float64 numpy."""
    return axis_angle_to_matrix(torch.as_tensor(axis_angle, dtype=torch.float64)).numpy()


def matrices_to_axis_angle(rotation: np.ndarray) -> np.ndarray:
    """Rotation matrices (...,3,3) -> axis-angle (...,3), float64 numpy."""
    return matrix_to_axis_angle(torch.as_tensor(rotation, dtype=torch.float64)).numpy()


def recentre_pose(rotation: np.ndarray, translation: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A pose of a raw template -> the same motion of the template centred at ``centre``.

    ``v = R @ (v_c + c) + t = R @ v_c + (t + R @ c)``: rotation (T,3,3), translation (T,3),
    centre (3,) -> (axis-angle (T,3), translation (T,3)).
    """
    return matrices_to_axis_angle(rotation), translation + rotation @ centre
