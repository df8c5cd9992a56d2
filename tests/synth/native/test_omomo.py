"""OMOMO fixtures read back the way OMOMO's joblib dumps are read."""

from __future__ import annotations

import json

import joblib
import numpy as np
import pytest
import torch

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

TRAIN = "train_diffusion_manip_seq_joints24.p"
TEST = "test_diffusion_manip_seq_joints24.p"
SEQ_SHAPES = {
    "betas": lambda t: (1, 16), "trans": lambda t: (t, 3), "root_orient": lambda t: (t, 3),
    "pose_body": lambda t: (t, 63), "rest_offsets": lambda t: (24, 3), "trans2joint": lambda t: (3,),
    "obj_trans": lambda t: (t, 3, 1), "obj_rot": lambda t: (t, 3, 3), "obj_scale": lambda t: (t,),
    "obj_com_pos": lambda t: (t, 3),
}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    clips = {
        c.name: c
        for c in (
            make_clip(body_models_root, name="om-a", subject="ann", gender="female", object_name="largebox",
                      n_betas=16, n_frames=20, seed=16),
            make_clip(body_models_root, name="om-b", subject="ann", gender="female", object_name="largebox",
                      n_betas=16, n_frames=15, seed=17),
            make_clip(body_models_root, name="om-c", subject="sub16", gender="male", object_name="mop",
                      n_betas=16, n_frames=18, seed=18),
        )
    }
    objects = {"largebox": box(), "mop": box((0.3, 1.2, 0.1))}
    root = tmp_path_factory.mktemp("omomo") / "omomo"
    write_source("omomo", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def _sequences(root) -> dict[str, dict]:
    out = {}
    for name in (TRAIN, TEST):
        data = joblib.load(root / name)
        assert all(isinstance(k, int) for k in data)
        out.update({seq["seq_name"]: seq for seq in data.values()})
    return out


def test_layout_keys_shapes_and_split(written):
    root, clips, _ = written
    train, test = joblib.load(root / TRAIN), joblib.load(root / TEST)
    assert sorted(s["seq_name"] for s in train.values()) == ["sub1_largebox_000", "sub1_largebox_001"]
    assert [s["seq_name"] for s in test.values()] == ["sub16_mop_000"]
    by_name = {e["native_name"]: clips[e["clip"]] for e in manifest(root)["clips"]}
    for name, seq in _sequences(root).items():
        t = by_name[name].n_frames
        for key, shape in SEQ_SHAPES.items():
            assert seq[key].shape == shape(t), key
        assert seq["gender"] == by_name[name].gender
        text = json.loads((root / "omomo_text_anno_json_data" / f"{name}.json").read_text())
        assert text == {name: by_name[name].text}
    mop = _sequences(root)["sub16_mop_000"]
    assert {"obj_bottom_trans", "obj_bottom_rot", "obj_bottom_scale"} <= set(mop)
    assert (root / "captured_objects/mop_cleaned_simplified_top.obj").is_file()
    assert (root / "captured_objects/mop_cleaned_simplified_bottom.obj").is_file()
    assert (root / "captured_objects/largebox_cleaned_simplified.obj").is_file()


def _read(body_models_root):
    """OMOMO's way: SMPL-X gendered, 16 betas, zero (flat) hands, z-up; objects
    ``scale * R @ v + t`` on the raw meshes (top then bottom for mop / vacuum)."""

    def read(root, entry):
        seq = _sequences(root)[entry["native_name"]]
        t = seq["trans"].shape[0]
        model = layer(body_models_root, "smplx", seq["gender"], num_betas=16, use_pca=False, flat_hand_mean=True)
        body = forward(model, betas=np.tile(seq["betas"], (t, 1)), global_orient=seq["root_orient"],
                       body_pose=seq["pose_body"], transl=seq["trans"],
                       left_hand_pose=np.zeros((t, 45)), right_hand_pose=np.zeros((t, 45)))
        name = entry["native_name"].split("_")[1]
        parts = (("_top", "obj"), ("_bottom", "obj_bottom")) if f"{name}_cleaned_simplified_top.obj" in {
            p.name for p in (root / "captured_objects").iterdir()} else (("", "obj"),)
        posed = []
        for suffix, key in parts:
            template = load_mesh(root / "captured_objects" / f"{name}_cleaned_simplified{suffix}.obj").vertices
            scale, rot, trans = seq[f"{key}_scale"], seq[f"{key}_rot"], seq[f"{key}_trans"]
            posed.append(scale[:, None, None] * np.einsum("tij,nj->tni", rot, template) + trans[:, None, :, 0])
        return body, np.concatenate(posed, axis=1)

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    # mop comes in two parts that split the template: compare with the nearest truth vertex.
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root),
                               flat_hands=True, nearest=True)
    report("omomo", **errors)
    assert max(errors.values()) < TOLERANCE_M


def test_z_up(written, body_models_root):
    root, _, _ = written
    entry = manifest(root)["clips"][0]
    body, _ = _read(body_models_root)(root, entry)
    world = native_to_world(body, entry["world_to_native"])
    top = np.argmax(world[0, :, 1])
    assert body[0, top, 2] > body[0, :, 2].mean()


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The motion library's clips, every k-th frame kept (per-frame layouts: the same poses and
    contacts as the full clips; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("omomo")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root),
                               flat_hands=True, nearest=True)
    report("omomo fixture", **errors)
    assert max(errors.values()) < TOLERANCE_M


def test_trans2joint_is_minus_the_rest_pelvis(written, body_models_root):
    root, _, _ = written
    seq = _sequences(root)["sub1_largebox_000"]
    model = layer(body_models_root, "smplx", seq["gender"], num_betas=16, use_pca=False, flat_hand_mean=True)
    zero = np.zeros((1, 3))
    with torch.no_grad():
        out = model(betas=torch.as_tensor(seq["betas"][:, : model.num_betas], dtype=torch.float64),
                    expression=torch.zeros(1, model.num_expression_coeffs, dtype=torch.float64),
                    jaw_pose=torch.as_tensor(zero), leye_pose=torch.as_tensor(zero), reye_pose=torch.as_tensor(zero))
    assert np.allclose(seq["trans2joint"], -out.joints[0, 0].numpy(), atol=1e-5)
    assert np.allclose(seq["rest_offsets"][0], out.joints[0, 0].numpy(), atol=1e-5)
