"""CHAIRS fixtures read back the way the CHAIRS per-image arrays and object_info are read."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from pipeline.synth.native import write_source

from .conftest import (
    TOLERANCE_M,
    box,
    layer,
    make_clip,
    manifest,
    report,
    restricted_npy,
    round_trip_errors,
)

DATA = "AHOI_Data/DATA_FOLDER"
INFO = "AHOI_Data/AHOI_ROOT/Metas/object_info.npy"
PARTS = ("head", "back", "arm_left", "arm_right", "seat", "base", "footrest")
ROW_SHAPES = {
    "human_pose": (63,), "human_betas": (10,), "human_orient": (3,), "human_transl": (3,),
    "object_id": (), "object_location": (7, 3), "object_rotation": (7, 3),
    "object_root_location": (3,), "object_root_rotation": (3,), "img_name": (),
}


def _chair(seat_y: float) -> dict:
    seat, back, base = box((0.45, 0.06, 0.45)), box((0.45, 0.5, 0.05)), box((0.08, 0.4, 0.08))
    seat.apply_translation((0.0, seat_y, 0.0))
    back.apply_translation((0.0, seat_y + 0.28, -0.2))
    base.apply_translation((0.0, seat_y - 0.23, 0.0))
    return {"seat": seat, "back": back, "base": base}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    clips = {
        c.name: c
        for c in (
            make_clip(body_models_root, name="ch-a", gender="neutral", fps=10.0, object_name="17", n_frames=12, seed=11),
            make_clip(body_models_root, name="ch-b", gender="neutral", fps=10.0, object_name="46", n_frames=9, seed=12),
        )
    }
    objects = {"17": _chair(0.0), "46": _chair(0.1)}
    root = tmp_path_factory.mktemp("chairs") / "CHAIRS"
    write_source("chairs", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def _arrays(root) -> dict[str, np.ndarray]:
    return {key: np.load(root / DATA / f"{key}.npy") for key in ROW_SHAPES}


def test_layout_rows_and_object_info(written):
    root, clips, _ = written
    arrays = _arrays(root)
    n = sum(c.n_frames for c in clips.values())
    for key, shape in ROW_SHAPES.items():
        assert arrays[key].shape == (n, *shape), key
    assert arrays["img_name"][0] == "0101/1/rgb_0101_1_0000.jpg"
    info = restricted_npy(root / INFO).item()
    assert set(info) == {"object_ids", "vertices", "faces", "vertex_len", "face_len", "init_shift"}
    assert info["object_ids"].tolist() == [17, 46]
    assert info["vertices"].shape[:2] == (2, 7) and info["vertices"].shape[3] == 4
    present = info["vertex_len"] > 0
    assert present[:, PARTS.index("seat")].all() and not present[:, PARTS.index("head")].any()
    rows = arrays["object_id"] == 17
    assert np.isnan(arrays["object_rotation"][rows][:, PARTS.index("head")]).all()
    assert not np.isnan(arrays["object_rotation"][rows][:, PARTS.index("seat")]).any()


def test_world_is_tilted(written):
    root, _, _ = written
    up = np.asarray(manifest(root)["clips"][0]["world_to_native"])[:3, :3] @ [0.0, 1.0, 0.0]
    assert np.degrees(np.arccos(up[1])) > 3.0


def _read(body_models_root):
    """CHAIRS's way: SMPL-X (no hand pose), each present part posed by
    ``[R(orient) | joint0] @ R_y(pi) @ [Euler(root_rot) | root_loc] @ [I | init_shift[p]]``."""
    model = layer(body_models_root, "smplx", "neutral", num_betas=10, use_pca=False, flat_hand_mean=True)

    def read(root, entry):
        arrays = _arrays(root)
        info = np.load(root / INFO, allow_pickle=True).item()
        rows = np.char.startswith(arrays["img_name"], entry["native_name"] + "/")
        a = {k: v[rows].astype(np.float64) if v.dtype.kind == "f" else v[rows] for k, v in arrays.items()}
        t = int(rows.sum())
        zeros = torch.zeros(t, 3, dtype=torch.float64)
        with torch.no_grad():
            out = model(betas=torch.as_tensor(a["human_betas"]), global_orient=torch.as_tensor(a["human_orient"]),
                        body_pose=torch.as_tensor(a["human_pose"]), transl=torch.as_tensor(a["human_transl"]),
                        left_hand_pose=torch.zeros(t, 45, dtype=torch.float64),
                        right_hand_pose=torch.zeros(t, 45, dtype=torch.float64),
                        jaw_pose=zeros, leye_pose=zeros, reye_pose=zeros,
                        expression=torch.zeros(t, model.num_expression_coeffs, dtype=torch.float64))
        i = int(np.flatnonzero(info["object_ids"] == a["object_id"][0])[0])
        pelvis = np.tile(np.eye(4), (t, 1, 1))
        pelvis[:, :3, :3] = Rotation.from_rotvec(a["human_orient"]).as_matrix()
        pelvis[:, :3, 3] = out.joints[:, 0].numpy()
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_euler("xyz", [0, np.pi, 0]).as_matrix()
        root_pose = np.tile(np.eye(4), (t, 1, 1))
        root_pose[:, :3, :3] = Rotation.from_euler("xyz", a["object_root_rotation"]).as_matrix()
        root_pose[:, :3, 3] = a["object_root_location"]
        parts = []
        for p in range(len(PARTS)):
            if info["vertex_len"][i, p] == 0:
                continue
            shift = np.eye(4)
            shift[:3, 3] = info["init_shift"][i, p]
            homogeneous = info["vertices"][i, p, : info["vertex_len"][i, p]].astype(np.float64)
            parts.append(np.einsum("tij,nj->tni", pelvis @ turn @ root_pose @ shift, homogeneous)[..., :3])
            # The per-part row is the root pose moved to the part origin.
            part_loc = a["object_root_location"] + root_pose[:, :3, :3] @ info["init_shift"][i, p]
            assert np.allclose(a["object_location"][:, p], part_loc, atol=1e-4)
            assert np.allclose(a["object_rotation"][:, p], a["object_root_rotation"])
        return out.vertices.numpy(), np.concatenate(parts, axis=1)

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root), flat_hands=True)
    report("chairs", **errors)
    assert max(errors.values()) < TOLERANCE_M


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The motion library's clips, every k-th frame kept (per-frame layouts: the same poses and
    contacts as the full clips; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("chairs")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root),
                               flat_hands=True)
    report("chairs fixture", **errors)
    assert max(errors.values()) < TOLERANCE_M
