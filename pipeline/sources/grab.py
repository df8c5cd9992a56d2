"""GRAB: ``grab/s<k>/<object>_<intent>[_<n>].npz`` plus ``tools/`` meshes, read as released.

Every npz key is a 0-d pickled object array (read through the restricted unpickler).
120 fps, z-up world, SMPL-X with the subject's own rest mesh
``tools/subject_meshes/<gender>/s<k>.ply`` as ``v_template`` (no betas) and 24 PCA hand
coefficients for a ``flat_hand_mean=False`` layer (the official ``smplx.create`` call).
Objects are the raw ``tools/object_meshes/contact_meshes/<object>.ply`` posed by the
official ``ObjectModel`` as ``verts = v @ rodrigues(global_orient) + transl`` (row vectors):
the rotation acting on column vectors is the transpose.

This module also holds the reading helpers the BEHAVE, InterCap and CHAIRS adapters share
(safe file loading that raises `SourceError`, hand PCA, template centring).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import torch
import trimesh
from pydantic import BaseModel, ConfigDict, ValidationError

from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from pipeline.io.safe_pickle import UnsafePickleError, load_npz, load_pickle
from pipeline.sources.base import (
    HandPCAProvider,
    NativeSequence,
    ObjectTemplate,
    SourceError,
    check_array,
    check_frames,
)

# z-up -> y-up: +z goes to +y, +y to -z (a -90 deg turn about x).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
GENDERS = ("male", "female")
SEQUENCES = "grab"
OBJECT_MESHES = Path("tools/object_meshes/contact_meshes")
SUBJECT_MESHES = Path("tools/subject_meshes")
_SUBJECT_MESH = re.compile(r"^s\d+\.ply$")


# -- reading helpers shared by the adapters ----------------------------------------------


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


def read_npz(path: Path) -> dict[str, Any]:
    """Every array of an .npz (object arrays through the restricted unpickler); else `SourceError`."""
    require_file(path)
    try:
        return load_npz(path)
    except UnsafePickleError as err:
        raise refused_pickle(path, err) from None
    except Exception as exc:  # zip, zlib, npy-header and pickle errors of a damaged file
        raise SourceError(path, "file", "a readable .npz archive", f"{type(exc).__name__}: {exc}") from None


def read_pickle(path: Path) -> Any:
    """A pickle file through the restricted unpickler; else `SourceError`."""
    require_file(path)
    try:
        return load_pickle(path)
    except UnsafePickleError as err:
        raise refused_pickle(path, err) from None
    except Exception as exc:
        raise SourceError(path, "file", "a readable pickle", f"{type(exc).__name__}: {exc}") from None


def require_file(path: Path) -> None:
    """`SourceError` naming ``path`` unless it is a file."""
    if not path.is_file():
        raise SourceError(path, "file", "an existing file", "missing")


def refused_pickle(path: Path, err: UnsafePickleError) -> SourceError:
    """The `SourceError` of a pickle the restricted unpickler refused (nothing in it ran)."""
    return SourceError(path, "pickle", "only numpy arrays, dtypes and builtin containers",
                       f"the global '{err.module}.{err.name}' (refused; nothing in the file ran)")


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V,3) float64 and faces (F,3) int64 of a .ply/.obj, in file order; else `SourceError`."""
    require_file(path)
    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:
        raise SourceError(path, "mesh", "a readable triangle mesh", f"{type(exc).__name__}: {exc}") from None
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[0] < 3 or faces.shape[0] < 1:
        raise SourceError(path, "mesh", "at least 3 vertices and 1 face", f"{len(vertices)} vertices, {len(faces)} faces")
    check_array(path, "vertices", vertices, (-1, 3))
    return vertices, faces


def template_mean(path: Path) -> np.ndarray:
    """Vertex mean (3,) of a mesh file, cached per file version (several sequences share one)."""
    stat = path.stat()
    return _template_mean(str(path), stat.st_mtime_ns, stat.st_size).copy()


@lru_cache(maxsize=256)
def _template_mean(path: str, mtime_ns: int, size: int) -> np.ndarray:
    return read_mesh(Path(path))[0].mean(axis=0)


def centred_template(vertices: np.ndarray, faces: np.ndarray) -> ObjectTemplate:
    """The template with vertices (V,3) moved to their mean."""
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


def recentre_pose(rotation: np.ndarray, translation: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A pose of a raw template -> the same motion of the template centred at ``centre``.

    ``v = R @ (v_c + c) + t = R @ v_c + (t + R @ c)``: rotation (T,3,3), translation (T,3),
    centre (3,) -> (axis-angle (T,3), translation (T,3)).
    """
    axis_angle = matrix_to_axis_angle(torch.as_tensor(rotation, dtype=torch.float64)).numpy()
    return axis_angle, translation + rotation @ centre


def rotation_matrices(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle (...,3) -> rotation matrices (...,3,3), float64 numpy."""
    return axis_angle_to_matrix(torch.as_tensor(axis_angle, dtype=torch.float64)).numpy()


def sequence_betas(path: Path, name: str, value: Any, width: int, n_frames: int | None = None) -> tuple[np.ndarray, float]:
    """Per-sequence betas from (width,), (1,width) or per-frame (T,width) -> (betas (width,), spread).

    Per-frame betas are averaged; ``spread`` is their largest deviation from the mean (0 when
    constant), kept in ``NativeSequence.extra`` so a fit with drifting shape shows.
    """
    arr = check_array(path, name, value, (width,) if np.ndim(value) == 1 else (-1, width)).reshape(-1, width)
    if arr.shape[0] not in (1, n_frames or arr.shape[0]):
        raise SourceError(path, name, f"shape ({width},), (1, {width}) or ({n_frames}, {width})", arr.shape)
    mean = arr.mean(axis=0)
    return mean, float(np.abs(arr - mean).max())


def need(path: Path, mapping: Any, key: str, where: str = "") -> Any:
    """``mapping[key]``, else `SourceError` naming ``where.key``."""
    name = f"{where}.{key}" if where else key
    if not isinstance(mapping, dict):
        raise SourceError(path, where or "file", "a dict of arrays", type(mapping).__name__)
    if key not in mapping:
        raise SourceError(path, name, "present", "missing key")
    return mapping[key]


def text(path: Path, name: str, value: Any) -> str:
    """A string stored as str, bytes or a 0-d/1-element array."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, bytes):
        value = value.decode()
    if not isinstance(value, str):
        raise SourceError(path, name, "a string", type(value).__name__)
    return value


def positive_number(path: Path, name: str, value: Any) -> float:
    try:
        number = float(np.asarray(value).reshape(()))
    except (TypeError, ValueError):
        raise SourceError(path, name, "a positive number", repr(value)) from None
    if not np.isfinite(number) or number <= 0:
        raise SourceError(path, name, "a positive number", number)
    return number


# -- GRAB --------------------------------------------------------------------------------


class Options(AdapterOptions):
    flat_hand_mean: bool = False
    """False: the PCA coefficients are relative to the model's mean hand (the official
    GRAB loader builds smplx with the default flat_hand_mean=False); True: to the flat hand."""


@dataclass
class GrabAdapter:
    options: Options = field(default_factory=Options)
    name: str = "grab"
    world_to_yup: np.ndarray = field(default_factory=lambda: Z_UP_TO_Y_UP.copy())

    @classmethod
    def with_options(cls, raw: dict[str, Any] | None) -> GrabAdapter:
        return cls(parse_options(Options, "grab", raw))

    def items(self, root: Path) -> list[str]:
        base = Path(root) / SEQUENCES
        return sorted(p.relative_to(root).as_posix() for p in base.glob("*/*.npz"))

    def read(self, root: Path, item: str, hands: HandPCAProvider) -> list[NativeSequence]:
        root = Path(root)
        path = root / item
        data = read_npz(path)
        gender = text(path, "gender", need(path, data, "gender"))
        if gender not in GENDERS:
            raise SourceError(path, "gender", "'male' or 'female'", gender)
        subject = text(path, "sbj_id", need(path, data, "sbj_id"))
        if not (root / SUBJECT_MESHES / gender / f"{subject}.ply").is_file():
            raise SourceError(path, "sbj_id", f"a subject with a mesh {SUBJECT_MESHES}/{gender}/<sbj_id>.ply", subject)
        obj = text(path, "obj_name", need(path, data, "obj_name"))
        fps = positive_number(path, "framerate", need(path, data, "framerate"))
        n_comps = int(positive_number(path, "n_comps", need(path, data, "n_comps")))

        params = need(path, need(path, data, "body"), "params", "body")
        transl = check_array(path, "body.params.transl", need(path, params, "transl", "body.params"), (-1, 3))
        n = transl.shape[0]
        check_frames(path, "body.params.transl", n)
        if "n_frames" in data and int(np.asarray(data["n_frames"])) != n:
            raise SourceError(path, "n_frames", f"{n} (the frames of body.params.transl)", int(np.asarray(data["n_frames"])))

        def body(key: str, width: int) -> np.ndarray:
            return check_array(path, f"body.params.{key}", need(path, params, key, "body.params"), (n, width))

        comps_l, mean_l, comps_r, mean_r = hands("smplx", gender)
        flat = self.options.flat_hand_mean
        left = hands_from_pca(body("left_hand_pose", n_comps), comps_l, mean_l, flat)
        right = hands_from_pca(body("right_hand_pose", n_comps), comps_r, mean_r, flat)

        obj_params = need(path, need(path, data, "object"), "params", "object")
        obj_orient = check_array(path, "object.params.global_orient",
                                 need(path, obj_params, "global_orient", "object.params"), (n, 3))
        obj_transl = check_array(path, "object.params.transl", need(path, obj_params, "transl", "object.params"), (n, 3))
        mesh = root / OBJECT_MESHES / f"{obj}.ply"
        if not mesh.is_file():
            raise SourceError(path, "obj_name", f"an object with a mesh {OBJECT_MESHES}/<obj_name>.ply", obj)
        centre = template_mean(mesh)
        # row vectors: v @ R == R.T @ v, so the column-vector rotation is R transposed
        applied = np.swapaxes(rotation_matrices(obj_orient), -1, -2)
        rotation, translation = recentre_pose(applied, obj_transl, centre)

        folder = Path(item).parent.name
        return [NativeSequence(
            name=f"{folder}_{Path(item).stem}", subject=subject, object=obj, gender=gender,
            body_model="smplx", fps=fps, file=str(path), betas=np.zeros(0),
            frames={
                "body/transl": transl, "body/global_orient": body("global_orient", 3),
                "body/body_pose": body("body_pose", 63).reshape(n, 21, 3),
                "body/left_hand_pose": left, "body/right_hand_pose": right,
                "object/rotation": rotation, "object/translation": translation,
            },
            extra={"v_template": subject, "n_comps": n_comps, "flat_hand_mean": flat,
                   "vtemp": data["body"].get("vtemp"), "motion_intent": data.get("motion_intent"),
                   "object_mean": centre},
        )]

    def objects(self, root: Path) -> dict[str, ObjectTemplate]:
        return {p.stem: centred_template(*read_mesh(p))
                for p in sorted((Path(root) / OBJECT_MESHES).glob("*.ply"))}

    def subject_templates(self, root: Path) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for gender in GENDERS:
            for p in sorted((Path(root) / SUBJECT_MESHES / gender).glob("s*.ply")):
                if _SUBJECT_MESH.match(p.name):
                    out[p.stem] = read_mesh(p)[0]
        return out


ADAPTER = GrabAdapter()
