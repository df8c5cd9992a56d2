"""CHAIRS: per-image arrays in one folder plus ``object_info.npy``, read as released.

One row per annotated image ``<seq>/<view>/rgb_<seq>_<view>_<frame>.jpg``: SMPL-X body
(``human_orient`` / ``human_pose`` / ``human_transl``, 10 betas, no hand pose) and the
chair pose relative to the pelvis. The release lays the arrays out as
``AHOI_Data/DATA_FOLDER/<name>.npy`` and the part meshes as
``AHOI_Data/AHOI_ROOT/Metas/object_info.npy``; the folder holding the arrays may also be
given as the root itself (the layout found is recorded in ``extra['layout']``).

Only rigid chairs are kept (as InterAct does): the whole chair follows the root pose,
``M_world = [R(orient) | joint0] @ R_y(pi) @ [Euler_xyz(root_rot) | root_loc] @ [I | init_shift[p]]``
on each part's vertices, with ``joint0`` the posed pelvis joint (the official
``visualize.py`` of github.com/thusiyuan/chairs). A chair whose per-part poses leave the
root pose is articulated and is refused.

Time. A row's time is the frame number in its image name over the video rate
(`Options.video_fps`, 30 fps); the rows are the sampled, annotated frames, so the sequence
rate is ``video_fps / step`` (``extra['frame_step']``, ``extra['row_fps']``) and gaps show
as longer steps. Evidence for the rates: InterAct (wzyabcas/InterAct
``process/process_text.py``) multiplies CHAIRS annotation frame indices by 3 to index its
30 fps sequences, i.e. it takes the released rows as 10 fps; 10 fps rows of a 30 fps video
step by 3 frame numbers. The video rate itself is **unconfirmed** by the CHAIRS code (its
README lists sampled images ``0000, 0005, 0010``), hence the option and the recorded step.

World. ``metas.json`` (``AHOI_Data/AHOI_ROOT/Metas/``, or beside the arrays) carries a world
matrix per sequence and view (``shared/reference/sources.md``, "Corrections"); its layout
is **unconfirmed**, so ``{"<seq>": {"<view>": M}}`` is read with ``M`` a 4x4 or 3x4 matrix
(nested or flat) or ``{"R": 3x3, "T": 3}``, taken from camera to world
(`Options.metas_matrix`) with ``metas_up`` up. Where it names a sequence's view, that
rotation is the sequence's ``world_to_yup`` and the row is marked ``levelled`` (align fits
no tilt to it); elsewhere align estimates the tilt from the ground contacts of the view's
sequences (one ground plane per view, ``extra['setup']``).

Gender and hands: the release has neither; the official loaders build the male SMPL-X
with smplx's default ``flat_hand_mean=False`` (hands at the mean), which are the defaults.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from pydantic import Field

from pipeline.geometry.rotations import euler_to_matrix
from pipeline.io.safe_pickle import loads
from pipeline.sources.base import (
    BodyModels,
    NativeSequence,
    ObjectTemplate,
    SourceError,
    check_array,
)
from pipeline.sources.common import (
    Z_UP_TO_Y_UP,
    AdapterBase,
    AdapterOptions,
    centred_template,
    file_version,
    hands_from_pca,
    need,
    read_file,
    read_json,
    recentre_pose,
    require_file,
    rotation_matrices,
    sequence_betas,
)

PARTS = ("head", "back", "arm_left", "arm_right", "seat", "base", "footrest")
ARRAY_FOLDERS = (Path("AHOI_Data/DATA_FOLDER"), Path("DATA_FOLDER"), Path("."))
OBJECT_INFO_FILES = (Path("AHOI_Data/AHOI_ROOT/Metas/object_info.npy"), Path("AHOI_ROOT/Metas/object_info.npy"),
                     Path("Metas/object_info.npy"), Path("object_info.npy"))
IMAGE_NAMES = "img_name.npy"
METAS = "metas.json"
R_Y_PI = np.diag([-1.0, 1.0, -1.0])
_IMAGE = re.compile(r"^(?:.*/)?(?P<seq>[^/]+)/(?P<view>[^/]+)/rgb_(?P=seq)_(?P=view)_(?P<frame>\d+)\.\w+$")
_UP = {"+y": np.eye(3), "-y": np.diag([1.0, -1.0, -1.0])}
_METAS_UP = {"+y": np.eye(3), "+z": Z_UP_TO_Y_UP}


class Options(AdapterOptions):
    video_fps: float = Field(30.0, gt=0)
    """Rate of the frame numbers in the image names (module docstring: InterAct's x3 makes
    the rows 10 fps, i.e. every third frame of 30 fps video; unconfirmed by CHAIRS)."""
    gender: Literal["male", "female", "neutral"] = "male"
    """The release has no gender; the official CHAIRS loaders build the male SMPL-X."""
    flat_hand_mean: bool = False
    """The release has no hand pose; False: the hands rest at the model's mean hand (what
    the official loaders' smplx default, flat_hand_mean=False, shows); True: flat hands."""
    up: Literal["+y", "-y"] = "+y"
    """Which camera axis points up, roughly (the tilt is measured later by align):
    +y as the official visualiser renders it, -y for an OpenCV (y down) camera."""
    view: str | None = None
    """Which camera view's rows to read per sequence; None: the lowest view present."""
    rigid_tolerance_m: float | None = 0.01
    """Largest distance (m) a part may leave the root pose before the chair counts as
    articulated and is refused; None: keep every chair."""
    metas_matrix: Literal["camera_to_world", "world_to_camera"] = "camera_to_world"
    """Which way the ``metas.json`` matrices map (unconfirmed in the release)."""
    metas_up: Literal["+y", "+z"] = "+y"
    """The up axis of the ``metas.json`` world (unconfirmed in the release)."""
    metas_max_tilt_deg: float = Field(60.0, gt=0, le=180)
    """A metas world in which the body's mean up direction leans further than this from
    ``metas_up`` is refused: the matrix (or the two options above) cannot be right."""


@dataclass
class ChairsAdapter(AdapterBase):
    options: Options = field(default_factory=Options)
    name: str = "chairs"

    @property
    def world_to_yup(self) -> np.ndarray:
        return _UP[self.options.up].copy()

    def items(self, root: Path) -> list[str]:
        folder = _array_folder(Path(root))
        if folder is None:
            return []
        index = _image_index(str(folder / IMAGE_NAMES), *file_version(folder / IMAGE_NAMES))
        rel = (folder / IMAGE_NAMES).relative_to(root).as_posix()
        return [f"{rel}#{seq}" for seq in sorted(index)]

    def read(self, root: Path, item: str, models: BodyModels) -> list[NativeSequence]:
        root = Path(root)
        file, _, seq = item.partition("#")
        names_path = root / file
        folder = names_path.parent
        require_file(names_path)
        index = _image_index(str(names_path), *file_version(names_path))
        if seq not in index:
            raise SourceError(names_path, "img_name", f"images of sequence {seq!r}", "none")
        views = index[seq]
        view = self.options.view if self.options.view is not None else sorted(views, key=_natural)[0]
        if view not in views:
            raise SourceError(names_path, "img_name", f"images of view {view!r} of sequence {seq!r}", sorted(views))
        frame_numbers, rows = views[view]
        n = rows.shape[0]
        if n < 2:
            raise SourceError(names_path, "img_name", f"at least 2 frames (images of {seq}/{view})", n)
        n_rows = _n_rows(names_path)

        def get(name: str, shape: tuple) -> np.ndarray:
            path = folder / f"{name}.npy"
            arr = read_npy(path)
            if not isinstance(arr, np.ndarray) or arr.shape[:1] != (n_rows,):
                raise SourceError(path, name, f"an array with {n_rows} rows (one per img_name)",
                                  getattr(arr, "shape", type(arr).__name__))
            return check_array(path, name, np.asarray(arr[rows]), (n, *shape), finite=name not in PART_FIELDS)

        orient, transl = get("human_orient", (3,)), get("human_transl", (3,))
        pose = get("human_pose", (63,))
        betas, spread = sequence_betas(folder / "human_betas.npy", "human_betas", get("human_betas", (10,)), 10, n)
        ids = get("object_id", ())
        if np.any(ids != ids[0]):
            raise SourceError(folder / "object_id.npy", "object_id", f"one chair over sequence {seq}",
                              sorted(set(ids.astype(int).tolist())))
        object_id = int(ids[0])
        chair = _chair(root, folder, object_id)
        root_rot, root_loc = get("object_root_rotation", (3,)), get("object_root_location", (3,))

        deviation = _part_deviation(chair, _euler(root_rot), root_loc,
                                    get("object_rotation", (7, 3)), get("object_location", (7, 3)))
        tol = self.options.rigid_tolerance_m
        if tol is not None and deviation > tol:
            raise SourceError(folder / "object_rotation.npy", "object_rotation",
                              f"a rigid chair (every part within {tol} m of the root pose; InterAct "
                              f"keeps only rigid objects)", f"chair {object_id} articulated: a part "
                              f"{deviation:.3f} m off in sequence {seq}")

        gender = self.options.gender
        pelvis = models.rest_pelvis("smplx", gender, betas) + transl
        rotation, translation = recentre_pose(*chair_pose(orient, pelvis, root_rot, root_loc), chair.mean)
        comps_l, mean_l, comps_r, mean_r = models.hand_pca("smplx", gender)
        no_hand = np.zeros((n, 0))
        flat = self.options.flat_hand_mean
        step = float(np.median(np.diff(frame_numbers)))
        extra = {"view": view, "views": sorted(views, key=_natural), "frame_step": step,
                 "row_fps": self.options.video_fps / step, "frame_numbers": frame_numbers,
                 "part_deviation_m": deviation, "betas_spread": spread,
                 "layout": folder.relative_to(root).as_posix(),
                 "gender_from": "option (the release has none)", "up": self.options.up,
                 # the camera view the rows were annotated in: one ground plane per view
                 "setup": f"view {view}"}
        extra.update(self._world(root, folder, seq, view, orient))
        return [NativeSequence(
            name=seq, subject="unknown", object=str(object_id), gender=gender, body_model="smplx",
            fps=self.options.video_fps / step, file=str(names_path), betas=betas,
            frames={
                "body/transl": transl, "body/global_orient": orient,
                "body/body_pose": pose.reshape(n, 21, 3),
                "body/left_hand_pose": hands_from_pca(no_hand, comps_l, mean_l, flat),
                "body/right_hand_pose": hands_from_pca(no_hand, comps_r, mean_r, flat),
                "object/rotation": rotation, "object/translation": translation,
            },
            frame_times=frame_numbers / self.options.video_fps,
            extra=extra,
        )]

    def _world(self, root: Path, folder: Path, seq: str, view: str, orient: np.ndarray) -> dict[str, Any]:
        """The sequence's world from ``metas.json`` (``world_to_yup``, ``levelled``), where it
        has the view; else nothing (align estimates the tilt)."""
        path = _metas_path(root, folder)
        if path is None:
            return {"metas": "absent: tilt estimated by align"}
        metas = _metas(str(path), *file_version(path))
        entry = metas.get(seq, {}).get(view) if isinstance(metas.get(seq), dict) else None
        if entry is None:
            return {"metas": f"{path.name} has no {seq}/{view}: tilt estimated by align"}
        rotation = metas_rotation(path, f"{seq}/{view}", entry)
        if self.options.metas_matrix == "world_to_camera":
            rotation = rotation.T
        to_yup = _METAS_UP[self.options.metas_up] @ rotation
        # SMPL-X stands along its +y: the mean body up must come out near the world's up
        body_up = (to_yup @ rotation_matrices(orient) @ np.array([0.0, 1.0, 0.0])).mean(axis=0)
        tilt = float(np.degrees(np.arccos(np.clip(body_up[1] / np.linalg.norm(body_up), -1.0, 1.0))))
        if tilt > self.options.metas_max_tilt_deg:
            raise SourceError(path, f"{seq}/{view}", f"a {self.options.metas_matrix.replace('_', '-')} matrix "
                              f"into a {self.options.metas_up}-up world (sources.chairs.options.metas_matrix, "
                              "metas_up)", f"the body leans {tilt:.0f} deg from up in that world")
        return {"metas": path.relative_to(root).as_posix(), "world_to_yup": to_yup, "levelled": True,
                "metas_body_tilt_deg": tilt}

    def objects(self, root: Path, failed: dict[str, SourceError] | None = None) -> dict[str, ObjectTemplate]:
        # every object comes from one file (an index of the release): unreadable, it stops
        # the stage, so nothing goes to ``failed``
        folder = _array_folder(Path(root)) or Path(root)
        info_path = _object_info_path(Path(root), folder)
        info = _object_info(str(info_path), *file_version(info_path))
        return {str(object_id): centred_template(info[object_id].vertices, info[object_id].faces)
                for object_id in sorted(info)}


PART_FIELDS = ("object_rotation", "object_location")  # NaN marks an absent part


@dataclass(frozen=True)
class Chair:
    """One chair of object_info: the union of its parts placed by ``init_shift``."""

    vertices: np.ndarray  # (V,3) in the root frame
    faces: np.ndarray  # (F,3) into vertices
    mean: np.ndarray  # (3,) vertex mean
    parts: tuple[tuple[int, np.ndarray, np.ndarray], ...]  # (part index, part vertices (v,3), init_shift (3,))


def chair_pose(orient: np.ndarray, pelvis: np.ndarray, root_rotation: np.ndarray,
               root_location: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The chair's root frame in the world: ``[R(orient) | pelvis] @ R_y(pi) @ [Euler_xyz(root_rotation) | root_location]``.

    orient (T,3) aa, pelvis (T,3) the posed pelvis joint, root_rotation (T,3) Euler 'xyz'
    (extrinsic), root_location (T,3) -> (rotation (T,3,3), translation (T,3)).
    """
    body = rotation_matrices(orient) @ R_Y_PI
    return body @ _euler(root_rotation), pelvis + np.einsum("tij,tj->ti", body, root_location)


def read_npy(path: Path) -> Any:
    """An .npy file: plain arrays memory-mapped, pickled (object) arrays through the
    restricted unpickler, a 0-d object array as its element; else `SourceError`."""
    return read_file(path, ".npy array", _load_npy)


def _load_npy(path: Path) -> Any:
    with open(path, "rb") as f:
        version = np.lib.format.read_magic(f)
        header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = header(f)
        if not dtype.hasobject:
            return np.load(path, mmap_mode="r", allow_pickle=False)
        value = loads(f.read(), str(path))
    return value.item() if shape == () and isinstance(value, np.ndarray) and value.shape == () else value


def _euler(angles: np.ndarray) -> np.ndarray:
    """Euler 'xyz' (scipy lowercase, extrinsic) angles (...,3) -> matrices (...,3,3)."""
    return euler_to_matrix(torch.as_tensor(angles, dtype=torch.float64), "xyz", "extrinsic").numpy()


def _part_deviation(chair: Chair, root_e: np.ndarray, root_loc: np.ndarray,
                    part_rot: np.ndarray, part_loc: np.ndarray) -> float:
    """Largest distance (m) between a part's vertices under its own pose (T,7,3) and under the
    root pose (T,3,3)/(T,3) carrying it by init_shift; frames where a part is NaN are skipped."""
    worst = 0.0
    for p, verts, shift in chair.parts:
        ok = np.all(np.isfinite(part_rot[:, p]), axis=1) & np.all(np.isfinite(part_loc[:, p]), axis=1)
        if not ok.any():
            continue
        own = np.einsum("tij,vj->tvi", _euler(part_rot[ok, p]), verts) + part_loc[ok, p][:, None]
        carried = np.einsum("tij,vj->tvi", root_e[ok], verts + shift) + root_loc[ok][:, None]
        worst = max(worst, float(np.linalg.norm(own - carried, axis=-1).max()))
    return worst


def metas_rotation(path: Path, field: str, entry: Any) -> np.ndarray:
    """The rotation (3,3) of one ``metas.json`` entry: a 4x4 / 3x4 matrix (nested or flat)
    or ``{"R": (3,3), "T": (3,)}``; else `SourceError` naming the entry."""
    value = entry.get("R") if isinstance(entry, dict) else entry
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.size in (9, 12, 16) and arr.ndim in (1, 2):
        arr = arr.reshape(-1, 3 if arr.size == 9 else 4)[:3, :3]
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise SourceError(path, field, "a 4x4 or 3x4 world matrix, or {'R': 3x3, 'T': 3}",
                          getattr(value, "shape", None) or type(value).__name__)
    error = float(np.abs(arr @ arr.T - np.eye(3)).max())
    if error > 1e-3 or np.linalg.det(arr) < 0:
        raise SourceError(path, field, "a rotation in the matrix (orthonormal, determinant +1)",
                          f"max |R R^T - I| = {error:.3g}, det = {np.linalg.det(arr):.3g}")
    return arr


def _metas_path(root: Path, folder: Path) -> Path | None:
    candidates = [folder / METAS, *(root / f.with_name(METAS) for f in OBJECT_INFO_FILES)]
    return next((p for p in candidates if p.is_file()), None)


@lru_cache(maxsize=2)
def _metas(path: str, mtime_ns: int, size: int) -> dict:
    data = read_json(Path(path), "a JSON file {sequence: {view: world matrix}}")
    if not isinstance(data, dict):
        raise SourceError(path, "file", "a JSON object {sequence: {view: world matrix}}", type(data).__name__)
    return data


def _natural(name: str) -> tuple:
    return (0, int(name), "") if name.isdigit() else (1, 0, name)


def _array_folder(root: Path) -> Path | None:
    return next((root / f for f in ARRAY_FOLDERS if (root / f / IMAGE_NAMES).is_file()), None)


def _object_info_path(root: Path, folder: Path) -> Path:
    candidates = [folder / "object_info.npy", *(root / f for f in OBJECT_INFO_FILES)]
    found = next((p for p in candidates if p.is_file()), None)
    if found is None:
        raise SourceError(root, "object_info.npy", "one of " + ", ".join(str(c.relative_to(root)) for c in candidates),
                          "none present")
    return found


def _n_rows(names_path: Path) -> int:
    return int(np.shape(read_npy(names_path))[0])


@lru_cache(maxsize=4)
def _image_index(path: str, mtime_ns: int, size: int) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """seq -> view -> (frame numbers (T,) sorted, row indices (T,)) from img_name.npy."""
    names = read_npy(Path(path))
    if not isinstance(names, np.ndarray) or names.ndim != 1:
        raise SourceError(path, "img_name", "a (N,) array of image names", getattr(names, "shape", type(names).__name__))
    groups: dict[str, dict[str, list[tuple[int, int]]]] = {}
    for row, raw in enumerate(names.tolist()):
        name = raw.decode() if isinstance(raw, bytes) else str(raw)
        match = _IMAGE.match(name)
        if not match:
            raise SourceError(path, "img_name", "names like '<seq>/<view>/rgb_<seq>_<view>_<frame>.jpg'",
                              f"{name!r} at row {row}")
        groups.setdefault(match["seq"], {}).setdefault(match["view"], []).append((int(match["frame"]), row))
    index: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    for seq, views in groups.items():
        index[seq] = {}
        for view, pairs in views.items():
            pairs.sort()
            frames = np.array([f for f, _ in pairs])
            if np.any(np.diff(frames) == 0):
                dup = int(frames[np.argmax(np.diff(frames) == 0)])
                raise SourceError(path, "img_name", f"one image per frame of {seq}/{view}", f"frame {dup} twice")
            index[seq][view] = (frames, np.array([r for _, r in pairs]))
    return index


def _chair(root: Path, folder: Path, object_id: int) -> Chair:
    info_path = _object_info_path(root, folder)
    info = _object_info(str(info_path), *file_version(info_path))
    if object_id not in info:
        raise SourceError(folder / "object_id.npy", "object_id", f"a chair of {info_path.name} {sorted(info)}", object_id)
    return info[object_id]


@lru_cache(maxsize=2)
def _object_info(path: str, mtime_ns: int, size: int) -> dict[int, Chair]:
    """object id -> `Chair` from object_info.npy (padded homogeneous part vertices)."""
    p = Path(path)
    info = read_npy(p)
    ids = check_array(p, "object_ids", need(p, info, "object_ids"), (-1,)).astype(int)
    vertex_len = check_array(p, "vertex_len", need(p, info, "vertex_len"), (ids.shape[0], len(PARTS))).astype(int)
    face_len = check_array(p, "face_len", need(p, info, "face_len"), (ids.shape[0], len(PARTS))).astype(int)
    shifts = check_array(p, "init_shift", need(p, info, "init_shift"), (ids.shape[0], len(PARTS), 3))
    all_vertices, all_faces = need(p, info, "vertices"), need(p, info, "faces")
    chairs = {}
    for i, object_id in enumerate(ids.tolist()):
        verts, faces, parts, offset = [], [], [], 0
        for part in range(len(PARTS)):
            nv, nf = vertex_len[i, part], face_len[i, part]
            if nf == 0 or nv == 0:
                continue
            v = check_array(p, f"vertices[{i}][{part}]", np.asarray(all_vertices[i][part])[:nv, :3], (nv, 3))
            f = np.asarray(all_faces[i][part])[:nf].astype(np.int64)
            if f.shape != (nf, 3) or f.min() < 0 or f.max() >= nv:
                raise SourceError(p, f"faces[{i}][{part}]", f"({nf}, 3) indices below {nv}", f.shape)
            parts.append((part, v, shifts[i, part]))
            verts.append(v + shifts[i, part])
            faces.append(f + offset)
            offset += nv
        if not verts:
            raise SourceError(p, f"vertices[{i}]", f"at least one part of chair {object_id}", "none")
        vertices = np.concatenate(verts)
        chairs[object_id] = Chair(vertices, np.concatenate(faces), vertices.mean(axis=0), tuple(parts))
    return chairs


ADAPTER = ChairsAdapter()
