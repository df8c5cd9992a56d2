"""Helpers for the native-layout writer tests: hand-made clips and the reader-side truth
(smplx forward passes, frame maps), all built with smplx / numpy directly and never with
the writers' own helpers. The body layer and the motion library's releases are shared with
the reader tests (tests/native_release.py); ``body_models_root`` is the session's
(tests/conftest.py)."""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from pipeline.synth.clip import SynthClip

# library: the shared fixture; the rest for the tests
from tests.native_release import (  # noqa: F401
    TOLERANCE_M,
    forward,
    layer,
    library,
    make_clip,
    report,
    template_vertices,
)


def clip_vertices(root: Path, clip: SynthClip, frames=None, flat_hands: bool = False) -> np.ndarray:
    """Truth: the clip's own body vertices (T,V,3) in the toolkit world at clip ``frames``
    (all by default). ``flat_hands`` zeroes the hands, for layouts that carry none."""
    idx = np.arange(clip.n_frames) if frames is None else np.asarray(frames)
    model = layer(root, clip.body_model, clip.gender, num_betas=clip.betas.shape[0])
    t = len(idx)
    hands = {
        "left_hand_pose": clip.left_hand_pose[idx].reshape(t, 45),
        "right_hand_pose": clip.right_hand_pose[idx].reshape(t, 45),
    }
    if flat_hands:
        hands = {k: np.zeros_like(v) for k, v in hands.items()}
    return forward(
        model,
        betas=np.tile(clip.betas, (t, 1)),
        global_orient=clip.global_orient[idx],
        body_pose=clip.body_pose[idx].reshape(t, 63),
        transl=clip.transl[idx],
        **hands,
    )


def clip_object_vertices(clip: SynthClip, template: np.ndarray, frames=None) -> np.ndarray:
    """Truth: the centred template (N,3) posed by the clip at ``frames`` -> (T,N,3)."""
    idx = np.arange(clip.n_frames) if frames is None else np.asarray(frames)
    rot = Rotation.from_rotvec(clip.object_rotation[idx]).as_matrix()
    return np.einsum("tij,nj->tni", rot, template) + clip.object_translation[idx][:, None]


def box(extents=(0.32, 0.22, 0.41)) -> trimesh.Trimesh:
    """A centred (vertex mean at 0) subdivided box, so the mesh has more than 8 vertices."""
    mesh = trimesh.creation.box(extents=extents).subdivide()
    mesh.apply_translation(-mesh.vertices.mean(axis=0))
    return mesh


# ------------------------------------------------------------------------ reader side


def manifest(root: Path) -> dict:
    """SYNTHETIC.json of a written source root."""
    return json.loads((root / "SYNTHETIC.json").read_text())


def native_to_world(points: np.ndarray, world_to_native) -> np.ndarray:
    """Undo a 4x4 world -> native map on points (..., 3)."""
    m = np.asarray(world_to_native, dtype=np.float64)
    return (points - m[:3, 3]) @ m[:3, :3]


def load_mesh(path: Path) -> trimesh.Trimesh:
    """A mesh file exactly as written (no vertex merging or reordering)."""
    return trimesh.load(path, process=False, force="mesh")


_SAFE = {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "scalar"),
    ("builtins", "dict"),
    ("builtins", "list"),
}


class _Restricted(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) not in _SAFE:
            raise pickle.UnpicklingError(f"pickle global {module}.{name} is not allowed")
        return super().find_class(module, name)


def restricted_load(data: bytes):
    """Unpickle with only numpy arrays and builtin containers allowed (as the readers do)."""
    return _Restricted(io.BytesIO(data)).load()


def _restricted_array(stream: io.BytesIO):
    major, _ = np.lib.format.read_magic(stream)
    read_header = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
    shape, _, dtype = read_header(stream)
    if dtype.hasobject:
        return restricted_load(stream.read())
    return np.frombuffer(stream.read(), dtype=dtype).reshape(shape)


def restricted_npy(path: Path):
    """An .npy file, an object array unpickled with :func:`restricted_load`."""
    return _restricted_array(io.BytesIO(path.read_bytes()))


def restricted_npz(path: Path) -> dict:
    """Every entry of an npz, object arrays unpickled with :func:`restricted_load`."""
    with zipfile.ZipFile(path) as archive:
        return {
            name.removesuffix(".npy"): _restricted_array(io.BytesIO(archive.read(name)))
            for name in archive.namelist()
        }


def round_trip_errors(root: Path, clips: dict, objects: dict, body_models_root: Path, read,
                      flat_hands: bool = False, nearest: bool = False) -> dict[str, float]:
    """Largest body and object vertex errors (m) of every written clip against its truth.

    ``read(root, entry)`` returns the body (T,V,3) and object (T,N,3) vertices rebuilt from
    the native files, in the native frame. ``flat_hands``: the layout carries no hands.
    ``nearest``: object vertices come in another order (split parts): compare each with
    the nearest truth vertex.
    """
    body_err = obj_err = 0.0
    for entry in manifest(root)["clips"]:
        clip = clips[entry["clip"]]
        keep = np.asarray(entry["frames"])
        body, obj = read(root, entry)
        truth = clip_vertices(body_models_root, clip, keep, flat_hands=flat_hands)
        body_err = max(body_err, float(np.abs(native_to_world(body, entry["world_to_native"]) - truth).max()))
        got = native_to_world(obj, entry["world_to_native"])
        want = clip_object_vertices(clip, template_vertices(objects[clip.object_name]), keep)
        if nearest:
            gaps = [cKDTree(w).query(g)[0].max() for g, w in zip(got, want, strict=True)]
            obj_err = max(obj_err, float(max(gaps)))
        else:
            obj_err = max(obj_err, float(np.abs(got - want).max()))
    return {"body_max_err_m": body_err, "object_max_err_m": obj_err}
