"""IMHD fixtures read back the way IMHD's ground-truth pkl files are read."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.synth.native import write_source

from .conftest import (
    TOLERANCE_M,
    box,
    forward,
    layer,
    load_mesh,
    make_clip,
    manifest,
    report,
    restricted_load,
    round_trip_errors,
)

PART = re.compile(r"gt_(\d+)_(\d+)_(-?\d+)\.pkl")
WIDTHS = {"smplPose": 156, "smplHandPose": 90, "smplShape": 16, "smplTrans": 3, "objectRot": 3, "objectTrans": 3}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    clips = {
        c.name: c
        for c in (
            make_clip(body_models_root, name="im-a", subject="ann", body_model="smplh", fps=60.0,
                      object_name="baseball", n_betas=16, n_frames=250, seed=19),
            make_clip(body_models_root, name="im-b", subject="bob", body_model="smplh", fps=60.0,
                      object_name="kettlebell", n_betas=16, n_frames=30, seed=20),
        )
    }
    objects = {"baseball": box((0.07, 0.8, 0.07)), "kettlebell": box((0.2, 0.25, 0.15))}
    root = tmp_path_factory.mktemp("imhd") / "IMHD"
    write_source("imhd", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def _read_parts(root, entry) -> dict[str, np.ndarray]:
    """Concatenate a sequence's gt parts in frame order."""
    folder = root / "ground_truth" / entry["native_name"]
    parts = sorted(folder.glob("gt_*.pkl"), key=lambda p: int(PART.fullmatch(p.name).group(2)))
    data = [restricted_load(p.read_bytes()) for p in parts]
    return {key: np.concatenate([d[key] for d in data]) for key in WIDTHS}


def test_layout_keys_and_parts(written):
    root, clips, _ = written
    entries = manifest(root)["clips"]
    assert sorted(e["native_name"] for e in entries) == [
        "20230825/ann_01_baseball/01", "20230827/bob_01_kettlebell/01",
    ]
    for entry in entries:
        clip = clips[entry["clip"]]
        files = sorted((root / "ground_truth" / entry["native_name"]).glob("gt_*.pkl"))
        ranges = [tuple(int(g) for g in PART.fullmatch(f.name).groups()) for f in files]
        covered = sum(end - start + 1 for _, start, end in ranges)
        assert covered == clip.n_frames
        assert len(ranges) == (2 if clip.n_frames > 240 else 1)
        data = _read_parts(root, entry)
        for key, width in WIDTHS.items():
            assert data[key].shape == (clip.n_frames, width) and data[key].dtype == np.float32, key
        segment = entry["native_name"].split("/")[1]
        assert segment.split("_")[2] == clip.object_name
        assert (root / "object_templates" / clip.object_name / f"{clip.object_name}_simplified_transformed.obj").is_file()


def _read(body_models_root):
    """IMHD's way: the parts concatenated, SMPL-H neutral with 16 betas and full hands;
    ``(v - mean) @ R.T + t`` on the template."""
    model = layer(body_models_root, "smplh", "neutral", num_betas=16, use_pca=False, flat_hand_mean=True)

    def read(root, entry):
        gt = _read_parts(root, entry)
        pose = gt["smplPose"].astype(np.float64)
        hands = gt["smplHandPose"].astype(np.float64)
        body = forward(model, betas=gt["smplShape"], global_orient=pose[:, :3], body_pose=pose[:, 3:66],
                       left_hand_pose=hands[:, :45], right_hand_pose=hands[:, 45:], transl=gt["smplTrans"])
        name = entry["native_name"].split("/")[1].split("_")[2]
        template = load_mesh(root / "object_templates" / name / f"{name}_simplified_transformed.obj").vertices
        rot = Rotation.from_rotvec(gt["objectRot"]).as_matrix()
        posed = np.einsum("nj,tij->tni", template - template.mean(axis=0), rot) + gt["objectTrans"][:, None]
        return body, posed

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root))
    report("imhd", **errors)
    assert max(errors.values()) < TOLERANCE_M


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The motion library's clips, every k-th frame kept (per-frame layouts: the same poses and
    contacts as the full clips; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("imhd")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root))
    report("imhd fixture", **errors)
    assert max(errors.values()) < TOLERANCE_M


def test_calibrated_worlds_differ_between_dates(written):
    root, _, _ = written
    ups = {
        e["native_name"].split("/")[0]: np.argmax(np.abs(np.asarray(e["world_to_native"])[:3, :3] @ [0.0, 1.0, 0.0]))
        for e in manifest(root)["clips"]
    }
    assert ups == {"20230825": 1, "20230827": 2}
