"""CHAIRS layout: per-image arrays in ``AHOI_Data/DATA_FOLDER/``, the part meshes in
``AHOI_Data/AHOI_ROOT/Metas/object_info.npy`` and the world matrices in ``.../Metas/metas.json``.

One row per annotated image ``<seq>/<view>/rgb_<seq>_<view>_<frame>.jpg`` (one view per
sequence here): rows at 10 fps, every third frame of a 30 fps video, so the frame numbers
step by 3 (InterAct multiplies CHAIRS annotation indices by 3). SMPL-X, 10 betas, no hands,
in a tilted camera world; ``metas.json`` maps each sequence's view from that camera to the
y-up world. Chairs are posed per part relative to the pelvis:
``M_world = [R(orient) | joint0] @ R_y(pi) @ [Euler_xyz(root_rot) | root_loc] @ [I | init_shift[p]]``
applied to the part's padded homogeneous vertices.

CHAIRS ships no gender and no hand pose; the fixture's bodies are neutral with flat hands,
which the root declares in ``SYNTHETIC_OPTIONS.json`` for the reader (a real release keeps
the readers' defaults: the official loaders' male model, hands at the mean).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.synth.clip import SynthClip
from pipeline.synth.native.frames import euler_frame, rotation_matrices
from pipeline.synth.native.layout import (
    WrittenClip,
    check_clip,
    raw_offset,
    stored_betas,
    unique_name,
    written_clip,
)
from pipeline.synth.native.posing import native_body, native_object_pose

SOURCE = "CHAIRS"
FPS = 10.0
VIDEO_FPS = 30.0  # the image frame numbers count video frames: a row every third
N_BETAS = 10
# CHAIRS ships no gender; its own loader builds a male model. The fixture writes neutral
# bodies (flat hands: the format carries none) and declares both in SYNTHETIC_OPTIONS.json.
GENDER = "neutral"
READING_OPTIONS = {"gender": GENDER, "flat_hand_mean": True}
PARTS = ("head", "back", "arm_left", "arm_right", "seat", "base", "footrest")
DATA_FOLDER = Path("AHOI_Data") / "DATA_FOLDER"
OBJECT_INFO = Path("AHOI_Data") / "AHOI_ROOT" / "Metas" / "object_info.npy"
METAS = OBJECT_INFO.with_name("metas.json")
FIRST_SEQUENCE = 101
# The camera world: tilted off the ground plane by a few degrees, turned, shifted.
WORLD_ROTATION = euler_frame((0.13, 0.55, -0.08))
WORLD_OFFSET = np.array([0.3, -0.45, 1.6])
R_Y_PI = np.diag([-1.0, 1.0, -1.0])

NOTES = """\
CHAIRS (SYNTHETIC): per-image arrays `AHOI_Data/DATA_FOLDER/<name>.npy` with N rows
(human_pose (N,63), human_betas (N,10), human_orient (N,3), human_transl (N,3) float32;
object_id (N,) int64; object_root_rotation / object_root_location (N,3); per-part
object_rotation / object_location (N,7,3), NaN where a part is absent; img_name (N,)
`<seq>/<view>/rgb_<seq>_<view>_<frame>.jpg`, frame = video frame at 30 fps, rows every
third frame (10 fps)). `AHOI_Data/AHOI_ROOT/Metas/metas.json`: {seq: {view: 4x4}} camera ->
y-up world matrices. `SYNTHETIC_OPTIONS.json`: the reading options of these conventions.
`AHOI_Data/AHOI_ROOT/Metas/object_info.npy` is a pickled dict: object_ids (n,),
vertices (n,7,Vmax,4) padded homogeneous, faces (n,7,Fmax,3), vertex_len / face_len
(n,7), init_shift (n,7,3). Parts: head, back, arm_left, arm_right, seat, base, footrest.
A part's world vertices are
`[R(orient) | joint0] @ R_y(pi) @ [Euler('xyz', root_rot) | root_loc] @ [I | init_shift[p]] @ v`
with joint0 the posed pelvis joint; per-part rows hold the same pose moved to the part
origin (`root_loc + Euler(root_rot) @ init_shift[p]`). SMPL-X neutral, 10 betas, no hand
pose. The world is a camera world tilted off the ground plane (correct it from the
ground normal); one view per sequence.
"""


def write(
    clips: Sequence[SynthClip],
    objects: Mapping[str, Mapping[str, trimesh.Trimesh] | trimesh.Trimesh],
    body_models_root: Path,
    out_root: Path,
) -> list[WrittenClip]:
    """Write ``clips`` (SMPL-X neutral, 10 fps) in the CHAIRS layout under ``out_root``.

    ``objects[name]`` is a dict part -> mesh in the clip's template frame (a single mesh
    is taken as the seat)."""
    for clip in clips:
        check_clip(clip, SOURCE, "smplx", (GENDER,), FPS, object_pattern=r"\d+")
    names = sorted({c.object_name for c in clips}, key=int)
    parts = {name: _parts(objects[name]) for name in names}
    info = _object_info(names, parts)
    path = out_root / OBJECT_INFO
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, info, allow_pickle=True)

    rows: dict[str, list[np.ndarray]] = {}
    metas: dict[str, dict[str, list]] = {}
    written, taken = [], set()
    for index, clip in enumerate(clips):
        # A clip already named as a four-digit CHAIRS sequence keeps its name.
        named = re.fullmatch(r"\d{4}", clip.name)
        seq = unique_name(clip.name if named else None, lambda n, index=index: f"{FIRST_SEQUENCE + index + n:04d}", taken)
        view = str(1 + index % 4)
        i = names.index(clip.object_name)
        block = _rows(clip, seq, view, info["init_shift"][i], info["vertex_len"][i] > 0, body_models_root)
        for key, value in block.items():
            rows.setdefault(key, []).append(value)
        metas.setdefault(seq, {})[view] = _camera_to_world()
        files = [str(DATA_FOLDER / f"{key}.npy") for key in sorted(block)]
        written.append(written_clip(clip, f"{seq}/{view}", files, WORLD_ROTATION, WORLD_OFFSET,
                                    notes={"hands": "not stored"}))
    folder = out_root / DATA_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    for key, blocks in sorted(rows.items()):
        np.save(folder / f"{key}.npy", np.concatenate(blocks), allow_pickle=False)
    (out_root / METAS).write_text(json.dumps(metas, indent=1, sort_keys=True) + "\n")
    (out_root / "SYNTHETIC_OPTIONS.json").write_text(json.dumps(
        {"options": READING_OPTIONS, "why": "CHAIRS ships no gender and no hand pose; these SYNTHETIC "
         "bodies are neutral with flat hands"}, indent=1) + "\n")
    return written


def _camera_to_world() -> list[list[float]]:
    """The 4x4 camera -> world matrix of the (one) fixture camera, as nested lists."""
    m = np.eye(4)
    m[:3, :3] = WORLD_ROTATION.T
    m[:3, 3] = -WORLD_ROTATION.T @ WORLD_OFFSET
    return m.round(12).tolist()


def _parts(value) -> dict[str, trimesh.Trimesh]:
    if isinstance(value, trimesh.Trimesh):
        return {"seat": value}
    unknown = set(value) - set(PARTS)
    if unknown:
        raise ValueError(f"CHAIRS parts {sorted(unknown)}: expected among {PARTS}")
    return dict(value)


def _object_info(names: list[str], parts: dict[str, dict[str, trimesh.Trimesh]]) -> dict[str, np.ndarray]:
    """object_info arrays; the chair frame is the template frame moved by a raw offset,
    and each part is stored about its own mean (``init_shift``)."""
    n = len(names)
    vmax = max(len(m.vertices) for p in parts.values() for m in p.values())
    fmax = max(len(m.faces) for p in parts.values() for m in p.values())
    vertices = np.zeros((n, len(PARTS), vmax, 4), dtype=np.float32)
    faces = np.zeros((n, len(PARTS), fmax, 3), dtype=np.int64)
    vertex_len = np.zeros((n, len(PARTS)), dtype=np.int64)
    face_len = np.zeros((n, len(PARTS)), dtype=np.int64)
    init_shift = np.zeros((n, len(PARTS), 3), dtype=np.float64)
    for i, name in enumerate(names):
        chair_frame = raw_offset(name)
        for p, part in enumerate(PARTS):
            if part not in parts[name]:
                continue
            mesh = parts[name][part]
            local = np.asarray(mesh.vertices, dtype=np.float64) + chair_frame
            init_shift[i, p] = local.mean(axis=0)
            nv, nf = len(mesh.vertices), len(mesh.faces)
            vertices[i, p, :nv, :3] = local - init_shift[i, p]
            vertices[i, p, :nv, 3] = 1.0
            faces[i, p, :nf] = mesh.faces
            vertex_len[i, p], face_len[i, p] = nv, nf
    return {
        "object_ids": np.array([int(name) for name in names], dtype=np.int64),
        "vertices": vertices,
        "faces": faces,
        "vertex_len": vertex_len,
        "face_len": face_len,
        "init_shift": init_shift,
    }


def _rows(
    clip: SynthClip, seq: str, view: str, shifts: np.ndarray, present: np.ndarray, root
) -> dict[str, np.ndarray]:
    t = clip.n_frames
    body = native_body(clip, root, stored_betas(clip, SOURCE, N_BETAS), WORLD_ROTATION, WORLD_OFFSET)
    orient, transl = body.global_orient, body.transl
    joint0 = transl + body.pelvis

    rot_n, trans_n = native_object_pose(clip, raw_offset(clip.object_name), WORLD_ROTATION, WORLD_OFFSET)
    # Undo the pelvis frame and the R_y(pi) turn: the root pose is relative to both.
    to_root = np.einsum("ij,tkj->tik", R_Y_PI.T, rotation_matrices(orient))
    root_rot = to_root @ rot_n
    root_loc = np.einsum("tij,tj->ti", to_root, trans_n - joint0)
    root_euler = Rotation.from_matrix(root_rot).as_euler("xyz")

    part_rot = np.full((t, len(PARTS), 3), np.nan)
    part_loc = np.full((t, len(PARTS), 3), np.nan)
    for p in range(len(PARTS)):
        if present[p]:
            part_rot[:, p] = root_euler
            part_loc[:, p] = root_loc + root_rot @ shifts[p]
    f32 = np.float32
    return {
        "human_pose": clip.body_pose.reshape(t, 63).astype(f32),
        "human_betas": np.tile(body.betas, (t, 1)).astype(f32),
        "human_orient": orient.astype(f32),
        "human_transl": transl.astype(f32),
        "object_id": np.full(t, int(clip.object_name), dtype=np.int64),
        "object_root_rotation": root_euler.astype(f32),
        "object_root_location": root_loc.astype(f32),
        "object_rotation": part_rot.astype(f32),
        "object_location": part_loc.astype(f32),
        "img_name": np.array([f"{seq}/{view}/rgb_{seq}_{view}_{round(k * VIDEO_FPS / FPS):04d}.jpg"
                              for k in range(t)]),
    }
