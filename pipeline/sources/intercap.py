"""InterCap: ``Res/<subject 01-10>/<object 01-10>/Seg_<k>/res.pkl``, read as released.

SMPL-X with 10 betas and 12 PCA hand coefficients for a ``flat_hand_mean=False`` layer
(InterAct's ``process/process_intercap.py`` builds ``smplx.create(num_pca_comps=12)``),
30 fps, body and object in the camera-1 colour frame (OpenCV: y down).

Objects: the release has no template folder. Each segment holds its posed object meshes,
``Mesh/%05d_second_obj.ply``, which InterCap's fitting code (``prox_second/prox/
fit_single_frame.py``) writes as ``ob_v @ Rodrigues(ob_pose[i]).T + ob_trans[i]``, i.e.
``v_i = R(ob_pose[i]) v + ob_trans[i]``. As InterAct's ``process_intercap.py`` does, the
template of an object id is the first-frame mesh of one segment taken back to the object
frame, ``v = R(ob_pose[0])^T (v_0 - ob_trans[0])``; here that segment is the first in
sorted order with a readable mesh and result (InterAct takes the first ``os.listdir``
gives). Every other segment's first-frame mesh is checked against that template posed by
its own first pose (``Options.template_tolerance_m``; the spread is in ``ObjectTemplate.
notes`` and each sequence's ``extra['template_gap_m']``). A template folder of your own
(``Options.templates``) replaces the built template after the same check. The contract's
template is then centred at its vertex mean and the poses re-centred with it.

Names follow InterAct (``process_intercap.py``): ``Sub<subject>_Object<object>_Seg_<k>_<object
name>``, object names from its ``obj_dic`` (08 is ``fantabottle``); genders from its
``gender_dic``.

Older releases hold ``res_2.pkl`` (a dict like res.pkl) and ``res_1.pkl`` (a list of
per-frame dicts) instead; both layouts are read, in that order of preference, and the file
used is recorded in ``NativeSequence.extra['file']``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from pipeline.geometry.frames import invert_transform, transform_points
from pipeline.geometry.nearest import nearest_points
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
    centred_template,
    file_version,
    hands_from_pca,
    need,
    read_mesh,
    read_pickle,
    recentre_pose,
    rotation_matrices,
    sequence_betas,
)

FPS = 30.0
# Every sequence is in the frame of the one calibrated camera 1 (the ground plane is shared).
SETUP = "camera 1"
RESULT_FILES = ("res.pkl", "res_2.pkl", "res_1.pkl")
# The posed object mesh of a segment's first frame (InterCap's fitting writes one per frame).
FIRST_MESH = "Mesh/00000_second_obj.ply"
# Files a template folder of your own may hold per object: the old `objs/<id>.ply`, or the
# `objects/<name>/<name>.obj` that InterAct's process_intercap.py writes.
TEMPLATE_FILES = ("{id}.ply", "{name}/{name}.obj")
OBJECTS = {
    "01": "suitcase", "02": "skateboard", "03": "soccerball", "04": "umbrella", "05": "racket",
    "06": "toolbox", "07": "chair", "08": "fantabottle", "09": "cup", "10": "stool",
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
    templates: str | None = None
    """A folder of raw object templates, where you have one (``<id>.ply`` or
    ``<name>/<name>.obj``, in the frame ``ob_pose``/``ob_trans`` pose); a relative path is
    taken from the source root. Each is checked against a first-frame mesh before use.
    None (default): built from the first-frame meshes, as the official processing does."""
    template_tolerance_m: float = 0.001
    """Largest gap (m) between a segment's first-frame mesh and the template posed by the
    segment's ``ob_pose[0]``/``ob_trans[0]`` (nearest-vertex distance, both ways); a
    segment farther off is rejected, a template folder farther off refused."""


@dataclass(frozen=True)
class RawTemplate:
    """An object's template in the frame ``ob_pose``/``ob_trans`` pose (not centred)."""

    vertices: np.ndarray  # (V,3)
    faces: np.ndarray  # (F,3)
    file: str  # the first-frame mesh it was built from, or the template file used
    checked: str  # the first-frame mesh it was checked against (its own source when built from one)


@dataclass
class InterCapAdapter(AdapterBase):
    options: Options = field(default_factory=Options)
    name: str = "intercap"
    world_to_yup: np.ndarray = field(default_factory=lambda: Y_DOWN_TO_Y_UP.copy())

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
        path = result_file(folder)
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

        rotation = rotation_matrices(get("ob_pose", 3))
        translation = get("ob_trans", 3)
        template = self.template(root, obj_id)
        gap = float("nan")
        mesh = folder / FIRST_MESH
        if mesh.is_file():  # this segment's own first-frame mesh must agree with the template
            gap = template_gap(template, rotation[0], translation[0], mesh)
            check_gap(gap, self.options.template_tolerance_m, mesh, template)
        rotation, translation = recentre_pose(rotation, translation, template.vertices.mean(axis=0))
        return [NativeSequence(
            name=sequence_name(subject, obj_id, segment), subject=subject, object=OBJECTS[obj_id],
            gender=gender, body_model="smplx", fps=FPS, file=str(path), betas=betas,
            frames={
                "body/transl": transl, "body/global_orient": get("global_orient", 3),
                "body/body_pose": get("body_pose", 63).reshape(n, 21, 3),
                "body/left_hand_pose": left, "body/right_hand_pose": right,
                "object/rotation": rotation, "object/translation": translation,
            },
            extra={"file": path.name, "n_comps": n_comps, "flat_hand_mean": flat, "betas_spread": spread,
                   "object_id": obj_id, "setup": SETUP, "template": template.file, "template_gap_m": gap},
        )]

    def template(self, root: Path, obj_id: str) -> RawTemplate:
        """The raw template of object ``obj_id`` (see the module docstring); `SourceError`
        when no segment of the object has a readable first-frame mesh and result."""
        segments = object_segments(Path(root), obj_id)
        files = tuple(p for seg in segments for p in (seg / FIRST_MESH, result_file(seg)) if p is not None)
        return _template(str(root), obj_id, self.options.templates, self.options.template_tolerance_m,
                         tuple((str(p), *file_version(p)) for p in files))

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        """Centred templates of the objects with at least one first-frame mesh; ``notes``
        hold the template's file and how far the other segments' first-frame meshes lie
        from it (``template_spread_m``: the largest gap; unreadable segments are counted,
        their own read rejects them)."""
        out = {}
        for obj_id in sorted(OBJECTS):
            segments = [s for s in object_segments(Path(root), obj_id) if (s / FIRST_MESH).is_file()]
            if not segments:
                continue
            try:
                template = self.template(root, obj_id)
            except SourceError as err:
                if self.options.templates is not None:
                    raise  # a template folder of your own that fails its check stops the stage
                if failed is not None:
                    failed[OBJECTS[obj_id]] = err
                continue  # no usable first-frame mesh: each segment's read rejects it, saying so
            gaps, unread = {}, 0
            for seg in segments:
                try:
                    rotation, translation = first_pose(seg)
                    gaps[seg.relative_to(root).as_posix()] = template_gap(template, rotation, translation,
                                                                          seg / FIRST_MESH)
                except SourceError:
                    unread += 1
            worst = max(gaps, key=gaps.get) if gaps else ""
            tpl = centred_template(template.vertices, template.faces)
            tpl.notes.update({
                "template": _relative(template.file, root), "template_checked_against": _relative(template.checked, root),
                "template_segments": len(gaps), "template_segments_unread": unread,
                "template_spread_m": float(gaps[worst]) if gaps else None, "template_worst_segment": worst,
            })
            out[OBJECTS[obj_id]] = tpl
        return out


def sequence_name(subject: str, obj_id: str, segment: str) -> str:
    """InterAct's name of a segment: ``Sub01_Object01_Seg_0_suitcase`` (process_intercap.py)."""
    return f"Sub{subject}_Object{obj_id}_{segment}_{OBJECTS[obj_id]}"


def result_file(folder: Path) -> Path | None:
    """The segment's result file, by `RESULT_FILES` preference; None when it has none."""
    return next((folder / f for f in RESULT_FILES if (folder / f).is_file()), None)


def object_segments(root: Path, obj_id: str) -> list[Path]:
    """Every segment folder of object ``obj_id``, sorted (subject, segment)."""
    return sorted(p for p in (root / "Res").glob(f"*/{obj_id}/*") if p.is_dir())


def first_pose(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """(R(ob_pose[0]) (3,3), ob_trans[0] (3,)) of a segment; `SourceError` when unreadable."""
    path = result_file(folder)
    if path is None:
        raise SourceError(folder, "file", f"one of {', '.join(RESULT_FILES)}", "none present")
    data = per_key(path, read_pickle(path))
    pose = frames_of(path, "ob_pose", need(path, data, "ob_pose"), 3)
    trans = frames_of(path, "ob_trans", need(path, data, "ob_trans"), 3)
    if not len(pose) or not len(trans):
        raise SourceError(path, "ob_pose", "at least one frame", 0)
    return rotation_matrices(pose[0]), trans[0]


def unposed(vertices: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Vertices posed by ``v -> R v + t`` back to the object frame, ``R^T (v - t)``:
    vertices (V,3), rotation (3,3), translation (3,) -> (V,3)."""
    r, t = invert_transform(torch.as_tensor(rotation, dtype=torch.float64),
                            torch.as_tensor(translation, dtype=torch.float64))
    return transform_points(r, t, torch.as_tensor(vertices, dtype=torch.float64)).numpy()


def vertex_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from a vertex of ``a`` (N,3) to the nearest of ``b`` (M,3), or the
    other way round: 0 for the same vertex sets in any order."""
    ta, tb = torch.as_tensor(a, dtype=torch.float64), torch.as_tensor(b, dtype=torch.float64)
    return float(max(nearest_points(ta, tb)[2].max(), nearest_points(tb, ta)[2].max()))


def template_gap(template: RawTemplate, rotation: np.ndarray, translation: np.ndarray, mesh: Path) -> float:
    """`vertex_gap` between the first-frame ``mesh`` and the template posed by a segment's
    first pose (R (3,3), t (3,))."""
    posed = transform_points(torch.as_tensor(rotation, dtype=torch.float64),
                             torch.as_tensor(translation, dtype=torch.float64),
                             torch.as_tensor(template.vertices, dtype=torch.float64)).numpy()
    return vertex_gap(read_mesh(mesh)[0], posed)


def check_gap(gap: float, tolerance: float, mesh: Path, template: RawTemplate, file: Path | None = None) -> None:
    if not gap <= tolerance:
        raise SourceError(file or mesh, "vertices",
                          f"within {tolerance} m of the first-frame mesh {mesh} (template {template.file} posed "
                          "by ob_pose[0], ob_trans[0]; sources.intercap.options.template_tolerance_m)",
                          f"{gap:.6g} m")


def template_file(root: Path, folder: str, obj_id: str) -> Path:
    """The file of object ``obj_id`` in a template folder of your own (`TEMPLATE_FILES`)."""
    base = Path(folder) if Path(folder).is_absolute() else root / folder
    names = [base / f.format(id=obj_id, name=OBJECTS[obj_id]) for f in TEMPLATE_FILES]
    found = next((p for p in names if p.is_file()), None)
    if found is None:
        raise SourceError(base, "templates", f"a template of object {obj_id} ({OBJECTS[obj_id]}): one of "
                          f"{', '.join(p.relative_to(base).as_posix() for p in names)}", "none present")
    return found


@lru_cache(maxsize=32)
def _template(root: str, obj_id: str, folder: str | None, tolerance: float, files: tuple) -> RawTemplate:
    # ``files`` (path, mtime, size) of every candidate: a changed file rebuilds the template
    base = Path(root)
    candidates = [seg for seg in object_segments(base, obj_id) if (seg / FIRST_MESH).is_file()]
    for seg in candidates:
        try:
            rotation, translation = first_pose(seg)
            vertices, faces = read_mesh(seg / FIRST_MESH)
        except SourceError:
            continue  # a broken segment: its own read rejects it
        mesh = seg / FIRST_MESH
        if folder is None:
            return RawTemplate(unposed(vertices, rotation, translation), faces, str(mesh), str(mesh))
        file = template_file(base, folder, obj_id)
        own = RawTemplate(*read_mesh(file), str(file), str(mesh))
        check_gap(template_gap(own, rotation, translation, mesh), tolerance, mesh, own, file)
        return own
    raise SourceError(base / "Res" / "*" / obj_id, "object",
                      f"a segment of object {obj_id} ({OBJECTS[obj_id]}) with a readable first-frame mesh "
                      f"{FIRST_MESH} and result file (the release's object template)",
                      f"none of {len(candidates)} segments with a first-frame mesh")


def _relative(path: str, root: Path) -> str:
    try:
        return Path(path).relative_to(root).as_posix()
    except ValueError:
        return str(path)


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
    """A per-frame field as (T, width): accepts (T, width), (T, 1, width), (T, width/3, 3), a
    list of T arrays (how ``ob_pose`` / ``ob_trans`` are stored) and, with ``n_frames``
    given, (1, T * width): InterCap's fitting stores the VPoser-decoded ``body_pose`` so
    (``.view(1, -1)``), and InterAct's processing reads it with ``reshape(-1, 63)``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SourceError(path, name, f"a numeric (T, {width}) array", type(value).__name__) from None
    if arr.ndim >= 2 and int(np.prod(arr.shape[1:])) == width:
        arr = arr.reshape(arr.shape[0], width)
    elif n_frames > 1 and arr.shape == (1, n_frames * width):
        arr = arr.reshape(n_frames, width)
    return check_array(path, name, arr, (n_frames, width))


ADAPTER = InterCapAdapter()
