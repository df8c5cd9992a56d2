"""BEHAVE fixtures read back the way the 30 fps parameter release is read."""

from __future__ import annotations

import json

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
    native_to_world,
    report,
    round_trip_errors,
)

SMPL_KEYS = {"poses", "betas", "trans", "save_name", "frame_times"}
OBJECT_KEYS = {"angles", "trans", "save_name", "frame_times"}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    clips = {
        c.name: c
        for c in (
            make_clip(body_models_root, name="bh-a", subject="ann", gender="female", body_model="smplh",
                      object_name="boxlarge", action="hand", n_frames=40, seed=4),
            make_clip(body_models_root, name="bh-b", subject="bob", gender="male", body_model="smplh",
                      object_name="boxlarge", action="lift_up", n_frames=30, seed=5),
            make_clip(body_models_root, name="bh-c", subject="bob", gender="male", body_model="smplh",
                      object_name="chairwood", action="sit", n_frames=20, seed=6),
        )
    }
    objects = {"boxlarge": box(), "chairwood": box((0.5, 0.9, 0.5))}
    root = tmp_path_factory.mktemp("behave") / "behave"
    write_source("behave", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def _gender(folder) -> str:
    info = folder / "info.json"
    if info.is_file():
        return json.loads(info.read_text())["gender"]
    sub = int(folder.name.split("_")[1][3:])
    return "male" if sub <= 5 else "female"


def test_layout_keys_dtypes_and_gaps(written):
    root, clips, _ = written
    entries = manifest(root)["clips"]
    assert sorted(e["native_name"] for e in entries) == [
        "Date01_Sub01_boxlarge_liftup", "Date01_Sub01_chairwood_sit", "Date06_Sub06_boxlarge_hand",
    ]
    assert (root / "objects/chairwood/chairwood_f2500.ply").is_file()
    assert (root / "objects/boxlarge/boxlarge_f1000.ply").is_file()
    assert (root / "objects/boxlarge/boxlarge.obj").is_file()
    with_info = [(root / "sequences" / e["native_name"] / "info.json").is_file() for e in entries]
    assert any(with_info) and not all(with_info)
    for entry in entries:
        folder = root / "sequences" / entry["native_name"]
        smpl = np.load(folder / "smpl_fit_all.npz")
        obj = np.load(folder / "object_fit_all.npz")
        assert set(smpl.files) == SMPL_KEYS and set(obj.files) == OBJECT_KEYS
        n = len(entry["frames"])
        assert n < clips[entry["clip"]].n_frames or clips[entry["clip"]].n_frames < 12
        assert smpl["poses"].shape == (n, 156) and smpl["poses"].dtype == np.float32
        assert smpl["betas"].shape == (n, 10) and smpl["betas"].dtype == np.float32
        assert smpl["trans"].shape == (n, 3)
        assert obj["angles"].dtype == np.float64 and obj["trans"].dtype == np.float64
        assert smpl["save_name"].shape == () and smpl["frame_times"].dtype.kind == "U"
        assert np.array_equal(smpl["frame_times"], obj["frame_times"])
        seconds = np.array([float(s[1:]) for s in smpl["frame_times"]])
        index = np.rint((seconds - seconds[0]) * 30).astype(int) + entry["frames"][0]
        assert index.tolist() == entry["frames"]
        assert np.diff(index).max() > 1 or clips[entry["clip"]].n_frames < 12


def test_matches_the_real_release_format(written, real_dir):
    root, _, _ = written
    real = real_dir / "behave" / "sequences" / "Date01_Sub01_backpack_back"
    ours = root / "sequences" / manifest(root)["clips"][0]["native_name"]
    for name in ("smpl_fit_all.npz", "object_fit_all.npz"):
        with np.load(real / name) as a, np.load(ours / name) as b:
            assert set(a.files) == set(b.files)
            for key in a.files:
                assert a[key].dtype.kind == b[key].dtype.kind and a[key].ndim == b[key].ndim, key
                assert a[key].dtype.itemsize == b[key].dtype.itemsize or a[key].dtype.kind == "U", key
                assert a[key].shape[1:] == b[key].shape[1:], key


def _read(body_models_root):
    """The release's way: SMPL-H with 10 betas and full hands (no hand mean); the object
    pose on the simplified mesh centred at its mean."""

    def read(root, entry):
        folder = root / "sequences" / entry["native_name"]
        smpl = np.load(folder / "smpl_fit_all.npz")
        poses = smpl["poses"].astype(np.float64)
        model = layer(body_models_root, "smplh", _gender(folder), num_betas=10, use_pca=False, flat_hand_mean=True)
        body = forward(model, betas=smpl["betas"], global_orient=poses[:, :3], body_pose=poses[:, 3:66],
                       left_hand_pose=poses[:, 66:111], right_hand_pose=poses[:, 111:156], transl=smpl["trans"])
        # OpenCV camera: the body is in front (z > 0).
        assert body[..., 2].min() > 0
        fit = np.load(folder / "object_fit_all.npz")
        name = entry["native_name"].split("_")[2]
        template = load_mesh(next((root / "objects" / name).glob(f"{name}*_f*.ply"))).vertices
        template = template - template.mean(axis=0)
        rot = Rotation.from_rotvec(fit["angles"]).as_matrix()
        return body, np.einsum("tij,nj->tni", rot, template) + fit["trans"][:, None]

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root))
    report("behave", **errors)
    assert max(errors.values()) < TOLERANCE_M


def test_camera_y_points_down(written, body_models_root):
    root, _, _ = written
    entry = manifest(root)["clips"][0]
    body, _ = _read(body_models_root)(root, entry)
    world = native_to_world(body, entry["world_to_native"])
    top = np.argmax(world[0, :, 1])
    assert body[0, top, 1] < body[0, :, 1].mean()


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The motion library's clips, every k-th frame kept (per-frame layouts: the same poses and
    contacts as the full clips; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("behave")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root))
    report("behave fixture", **errors)
    assert max(errors.values()) < TOLERANCE_M
