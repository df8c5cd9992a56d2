"""OMOMO as released: two joblib files of sequences, scaled non-centred object meshes, z-up.

Layout under the release root (``shared/reference/sources.md``):

- ``train_diffusion_manip_seq_joints24.p``, ``test_diffusion_manip_seq_joints24.p``: joblib
  dumps of ``{int: seq}``, read through the restricted unpickler. ``seq``: ``seq_name``
  ('sub3_largetable_012'), ``gender``, ``betas`` (1,16), ``trans``, ``root_orient`` (T,3),
  ``pose_body`` (T,63), ``obj_trans`` (T,3,1), ``obj_rot`` (T,3,3), ``obj_scale`` (T,), ...
- ``captured_objects/<obj>_cleaned_simplified.obj``: templates, not centred, posed as
  ``v = obj_scale * obj_rot @ v + obj_trans``. Mop and vacuum come in two parts,
  ``..._top.obj`` posed by ``obj_*`` and ``..._bottom.obj`` by ``obj_bottom_*``.
- ``omomo_text_anno_json_data/<seq_name>.json``: ``{"<seq_name>": "<sentence>"}``.

Bodies are gendered SMPL-X with 16 betas and no hand pose, posed by human_body_prior
(which adds no hand mean, so zero is the flat hand; ``trans`` is smplx's ``transl``);
30 fps; the world is z-up. Items are ``<file>#<key>``.

The scale is applied per frame, as the official loader does (lijiaman/omomo_release
``manip/data/hand_foot_dataset.py``, ``apply_transformation_to_obj_geometry``:
``obj_scale[t] * obj_rot[t] @ v + obj_trans[t]``). Each object's template is its raw mesh
scaled by the object's reference scale (the median over its sequences of their median
``obj_scale``) and centred at the raw mean ``m``; a frame's ``object/scale`` is
``obj_scale[t]`` over that reference, so ``v = s_t R_t (v_raw - m) + (t_t + obj_scale[t] R_t m)``
holds in every frame (the ingest column ``object_scale_spread`` records how far a sequence's
``object/scale`` strays from 1). A two-part object is
one template of both parts; a sequence whose bottom part moves relative to the top is
rejected (`Options.two_part`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache, partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from pipeline.sources.base import (
    BodyModels,
    NativeSequence,
    ObjectTemplate,
    SourceError,
    check_array,
    check_frames,
)
from pipeline.sources.common import (
    Z_UP_TO_Y_UP,
    AdapterBase,
    AdapterOptions,
    check_gender,
    check_rotations,
    file_version,
    matrices_to_axis_angle,
    need,
    read_json,
    read_mesh,
    read_pickle,
    read_templates,
    sequence_betas,
    text,
)
from schemas.shards import OBJECT_SCALE

FPS = 30.0
GENDERS = ("male", "female", "neutral")
SEQUENCE_FILES = "*_diffusion_manip_seq_joints24.p"
MESHES = "captured_objects"
MESH_SUFFIX = "_cleaned_simplified"
TEXTS = "omomo_text_anno_json_data"


class Options(AdapterOptions):
    """OMOMO reading choices (``sources.omomo.options``)."""

    two_part: Literal["merge", "reject"] = "merge"
    """Mop and vacuum: ``merge`` keeps a sequence as one rigid object of both parts while
    its bottom part stays within ``two_part_tolerance`` of where the top's pose puts it;
    ``reject`` rejects every two-part sequence."""
    two_part_tolerance: float = Field(0.005, gt=0)
    """Largest distance (m) of a bottom-part vertex from its place fixed to the top."""


@dataclass
class OMOMOAdapter(AdapterBase):
    """Reads an OMOMO release; see the module docstring."""

    options: Options = field(default_factory=Options)
    name: str = "omomo"
    world_to_yup: np.ndarray = field(default_factory=lambda: Z_UP_TO_Y_UP.copy())

    def items(self, root: Path) -> list[str]:
        out = []
        for path in sorted(Path(root).glob(SEQUENCE_FILES)):
            try:
                out += [f"{path.name}#{key}" for key in _sequences(path)]
            except SourceError:
                out.append(path.name)  # unreadable: read() rejects it as one item
        return sorted(out)

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root = Path(root)
        file, _, key = item.partition("#")
        path = root / file
        sequences = _sequences(path)
        if key not in sequences:
            raise SourceError(path, f"[{key}]", "a key of the file's sequence dict",
                              "missing" if key else "no '#<key>' in the item")
        seq, where = sequences[key], f"{path}#{key}"
        name = text(where, "seq_name", need(where, seq, "seq_name"))
        tokens = name.split("_")
        if len(tokens) < 2 or not tokens[0] or not tokens[1]:
            raise SourceError(where, "seq_name", "'sub<k>_<object>_<n>'", name)
        obj = tokens[1]
        body, betas, gender = _body(where, seq)
        n = body["body/transl"].shape[0]
        top = _part_pose(where, seq, "obj", n)
        reference = _references(Path(root)).get(obj)
        if isinstance(reference, SourceError):  # its mesh is unreadable
            raise SourceError(reference.path, reference.field, reference.expected, reference.found)
        if reference is None:
            raise SourceError(where, "object", f"a mesh {MESHES}/<object>{MESH_SUFFIX}.obj (or its "
                              "_top / _bottom parts)", obj)
        mean, template_scale = reference
        relative = _check_scale(where, top[2]) / template_scale
        extra: dict[str, Any] = {"template_scale": template_scale}
        if any(str(k).startswith("obj_bottom_") for k in seq):
            extra["two_part_offset"] = self._two_part_offset(root, where, seq, obj, top)
        # v = s R v_raw + t = (s / s_ref) R (s_ref (v_raw - m)) + (t + s R m); template s_ref (v_raw - m)
        rotation, translation = matrices_to_axis_angle(top[0]), top[1] + top[2][:, None] * (top[0] @ mean)
        return [NativeSequence(
            name=name, subject=tokens[0], object=obj, gender=gender, body_model="smplx", fps=FPS,
            frames={**body, "object/rotation": rotation, "object/translation": translation,
                    OBJECT_SCALE: relative},
            betas=betas, file=where, text=_text(root, name), extra=extra,
        )]

    def _two_part_offset(self, root: Path, where: str, seq: Mapping, obj: str, top: tuple) -> float:
        if self.options.two_part == "reject":
            raise SourceError(where, "obj_bottom_rot", "one rigid object (sources.omomo.options.two_part: "
                              "reject)", f"{obj} has a second part")
        raw = _mesh(Path(root), obj)
        if raw is None or raw[2] is None:
            raise SourceError(where, "obj_bottom_rot", f"part meshes {MESHES}/{obj}{MESH_SUFFIX}_top.obj "
                              "and _bottom.obj", "no part meshes")
        bottom = _part_pose(where, seq, "obj_bottom", top[0].shape[0])
        offset = part_offset(raw[0][raw[2]:], top, bottom)
        if offset > self.options.two_part_tolerance:
            raise SourceError(where, "obj_bottom_rot", f"the bottom part fixed to the top within "
                              f"{self.options.two_part_tolerance:g} m (one rigid object)",
                              f"it moves up to {offset:.3g} m")
        return offset

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        def template(obj: str, reference: tuple[np.ndarray, float] | SourceError) -> ObjectTemplate:
            if isinstance(reference, SourceError):
                raise reference
            vertices, faces, _ = _mesh(Path(root), obj)
            return ObjectTemplate(vertices=reference[1] * (vertices - reference[0]), faces=faces)

        return read_templates({obj: partial(template, obj, ref) for obj, ref in _references(Path(root)).items()},
                              failed)


def part_offset(vertices: np.ndarray, pose_a: tuple, pose_b: tuple, chunk: int = 256) -> float:
    """Largest distance between ``vertices`` (V,3) posed ``s R v + t`` by pose a and by pose b.

    A pose is (R (T,3,3), t (T,3), s (T,)); the difference is ``A v + c`` with
    ``A = s_a R_a - s_b R_b`` and ``c = t_a - t_b``, evaluated a chunk of frames at a time.
    """
    (ra, ta, sa), (rb, tb, sb) = pose_a, pose_b
    worst = 0.0
    for i in range(0, ra.shape[0], chunk):
        sl = slice(i, i + chunk)
        a = sa[sl, None, None] * ra[sl] - sb[sl, None, None] * rb[sl]
        d = np.einsum("tij,vj->tvi", a, vertices) + (ta[sl] - tb[sl])[:, None]
        worst = max(worst, float(np.linalg.norm(d, axis=-1).max()))
    return worst


def _per_frame(value: Any) -> np.ndarray:
    """Drop a trailing unit axis: (T,1) -> (T,), (T,3,1) -> (T,3)."""
    arr = np.asarray(value)
    return arr[..., 0] if arr.ndim >= 2 and arr.shape[-1] == 1 else arr


def _part_pose(where: str, seq: Mapping, prefix: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rotation (T,3,3), translation (T,3), scale (T,)) of ``<prefix>_rot / _trans / _scale``."""
    rotation = check_rotations(where, f"{prefix}_rot", need(where, seq, f"{prefix}_rot"), n)
    translation = check_array(where, f"{prefix}_trans", _per_frame(need(where, seq, f"{prefix}_trans")), (n, 3))
    scale = check_array(where, f"{prefix}_scale", _per_frame(need(where, seq, f"{prefix}_scale")), (n,))
    return rotation, translation, scale


def _body(where: str, seq: Mapping) -> tuple[dict[str, np.ndarray], np.ndarray, str]:
    transl = check_array(where, "trans", need(where, seq, "trans"), (-1, 3))
    n = transl.shape[0]
    check_frames(where, "trans", n)
    orient = check_array(where, "root_orient", need(where, seq, "root_orient"), (n, 3))
    pose = np.asarray(need(where, seq, "pose_body"))
    pose = check_array(where, "pose_body", pose.reshape(n, 63) if pose.size == n * 63 else pose, (n, 63))
    betas, _ = sequence_betas(where, "betas", need(where, seq, "betas"), 16, 1)
    gender = check_gender(where, "gender", need(where, seq, "gender"), GENDERS)
    flat = np.zeros((n, 15, 3))
    body = {"body/transl": transl, "body/global_orient": orient, "body/body_pose": pose.reshape(n, 21, 3),
            "body/left_hand_pose": flat, "body/right_hand_pose": flat.copy()}
    return body, betas, gender


def _check_scale(where: str, scale: np.ndarray) -> np.ndarray:
    """The per-frame ``obj_scale`` (T,), which must be positive."""
    if np.any(scale <= 0):
        bad = int(np.argmax(scale <= 0))
        raise SourceError(where, "obj_scale", "positive scales", f"{scale[bad]:.6g} at frame {bad}")
    return scale


@lru_cache(maxsize=2)
def _load(path: str, mtime_ns: int, size: int) -> dict[str, Mapping]:
    data = read_pickle(Path(path))
    if not isinstance(data, Mapping):
        raise SourceError(path, "file", "a dict {key: sequence dict}", type(data).__name__)
    out = {}
    for key, seq in data.items():
        if not isinstance(seq, Mapping):
            raise SourceError(path, f"[{key!r}]", "a dict of sequence arrays", type(seq).__name__)
        out[str(key)] = seq
    return out


def _sequences(path: Path) -> dict[str, Mapping]:
    """The file's sequences by key (as text), loaded once per process and file version."""
    if not path.is_file():
        raise SourceError(path, "file", "an existing joblib file", "missing")
    return _load(str(path), *file_version(path))


def _stamp(paths) -> tuple:
    """(name, mtime, size) of each existing file: cache keys that change with the files."""
    out = []
    for path in paths:
        if path.is_file():
            out.append((path.name, *file_version(path)))
    return tuple(out)


def _mesh_files(root: Path, obj: str) -> tuple[Path, Path, Path]:
    folder = root / MESHES
    return (folder / f"{obj}{MESH_SUFFIX}.obj", folder / f"{obj}{MESH_SUFFIX}_top.obj",
            folder / f"{obj}{MESH_SUFFIX}_bottom.obj")


def _mesh(root: Path, obj: str) -> tuple[np.ndarray, np.ndarray, int | None] | None:
    """Raw vertices (V,3), faces (F,3) and, for a two-part object, the number of top-part
    vertices (the bottom's follow); None when the object has no mesh file."""
    return _mesh_cached(str(root), obj, _stamp(_mesh_files(root, obj)))


@lru_cache(maxsize=64)
def _mesh_cached(root: str, obj: str, stamp: tuple) -> tuple[np.ndarray, np.ndarray, int | None] | None:
    single, top, bottom = _mesh_files(Path(root), obj)
    if top.is_file() and bottom.is_file():
        vt, ft = read_mesh(top)
        vb, fb = read_mesh(bottom)
        return np.concatenate([vt, vb]), np.concatenate([ft, fb + vt.shape[0]]), vt.shape[0]
    if single.is_file():
        return (*read_mesh(single), None)
    return None


def _references(root: Path) -> dict[str, tuple[np.ndarray, float] | SourceError]:
    """Per object with a mesh: (raw vertex mean (3,), reference scale), or the `SourceError`
    of its unreadable mesh (which rejects that object's sequences only).

    The reference scale is the median over the object's sequences of their median
    ``obj_scale``. Unreadable files and malformed sequences are skipped here; their items
    are rejected when read.
    """
    files = sorted(Path(root).glob(SEQUENCE_FILES))
    meshes = sorted((Path(root) / MESHES).glob("*.obj"))
    return _references_cached(str(root), _stamp(files), _stamp(meshes))


@lru_cache(maxsize=4)
def _references_cached(root: str, files: tuple, meshes: tuple) -> dict[str, tuple[np.ndarray, float] | SourceError]:
    scales: dict[str, list[float]] = {}
    for name, _, _ in files:
        try:
            sequences = _sequences(Path(root) / name)
        except SourceError:
            continue
        for seq in sequences.values():
            try:
                obj = str(np.asarray(seq["seq_name"]).reshape(()).item()).split("_")[1]
                s = float(np.median(np.asarray(seq["obj_scale"], dtype=np.float64)))
            except (KeyError, IndexError, TypeError, ValueError):
                continue
            if np.isfinite(s) and s > 0:
                scales.setdefault(obj, []).append(s)
    out = {}
    for obj, values in sorted(scales.items()):
        try:
            raw = _mesh(Path(root), obj)
        except SourceError as err:
            out[obj] = err
            continue
        if raw is not None:
            out[obj] = (raw[0].mean(axis=0), float(np.median(values)))
    return out


def _text(root: Path, name: str) -> list[str]:
    path = root / TEXTS / f"{name}.json"
    if not path.is_file():
        return []
    data = read_json(path, "a JSON file {seq_name: sentence}")
    value = data.get(name) if isinstance(data, dict) else None
    values = value if isinstance(value, list) else [value]
    if value is None or not all(isinstance(v, str) for v in values):
        raise SourceError(path, name, "the sequence's sentence (or list of sentences) under its name",
                          "missing" if value is None else type(value).__name__)
    return [v.strip() for v in values if v.strip()]


ADAPTER = OMOMOAdapter()
