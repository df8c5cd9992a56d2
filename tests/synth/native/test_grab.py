"""GRAB fixtures read back the way GRAB's own loader reads them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import smplx
import torch
from scipy.spatial.transform import Rotation

from pipeline.synth.native import write_source

from .conftest import (
    TOLERANCE_M,
    box,
    forward,
    load_mesh,
    make_clip,
    manifest,
    report,
    restricted_npz,
    round_trip_errors,
)

KEYS = {
    "gender", "sbj_id", "obj_name", "motion_intent", "framerate", "n_frames", "n_comps",
    "body", "lhand", "rhand", "object", "table", "contact",
}
BODY_PARAMS = {
    "transl": 3, "global_orient": 3, "body_pose": 63, "jaw_pose": 3, "leye_pose": 3,
    "reye_pose": 3, "left_hand_pose": 24, "right_hand_pose": 24, "fullpose": 165, "expression": 10,
}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    lift = make_clip(body_models_root, name="grab-a", subject="ann", gender="female", fps=120.0,
                     n_frames=30, pca_comps=24, action="lift", seed=1)
    again = dataclasses.replace(make_clip(body_models_root, name="grab-b", gender="female", fps=120.0,
                                          n_frames=20, pca_comps=24, seed=2),
                                subject="ann", betas=lift.betas, action="lift")
    other = make_clip(body_models_root, name="grab-c", subject="bob", gender="male", fps=120.0,
                      n_frames=25, pca_comps=24, action="drink", seed=3)
    clips = {c.name: c for c in (lift, again, other)}
    objects = {"box": box()}
    root = tmp_path_factory.mktemp("grab") / "GRAB"
    write_source("grab", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def _load(path):
    with np.load(path, allow_pickle=True) as npz:
        assert set(npz.files) == KEYS
        for key in npz.files:
            assert npz[key].dtype == object and npz[key].shape == (), key
        return {key: npz[key].item() for key in npz.files}


def test_layout_names_and_keys(written):
    root, clips, _ = written
    m = manifest(root)
    names = sorted(entry["native_name"] for entry in m["clips"])
    # ann (female) -> s3, bob (male) -> s1; a second lift of the same object gets _1.
    assert names == ["s1/box_use", "s3/box_lift", "s3/box_lift_1"]
    assert (root / "SYNTHETIC.md").read_text().startswith("# SYNTHETIC")
    for entry in m["clips"]:
        seq = _load(root / entry["files"][0])
        clip = clips[entry["clip"]]
        t = clip.n_frames
        assert seq["framerate"] == 120 and seq["n_comps"] == 24 and seq["n_frames"] == t
        assert seq["obj_name"] == "box" and seq["gender"] == clip.gender
        params = seq["body"]["params"]
        assert {k: v.shape for k, v in params.items()} == {k: (t, w) for k, w in BODY_PARAMS.items()}
        assert seq["body"]["vtemp"] == f"tools/subject_meshes/{clip.gender}/{seq['sbj_id']}.ply"
        assert (root / seq["body"]["vtemp"].replace(".ply", "_lhand.ply")).is_file()
        assert seq["object"]["object_mesh"] == "tools/object_meshes/contact_meshes/box.ply"
        assert seq["table"]["table_mesh"] == "tools/object_meshes/contact_meshes/table.ply"
        n_obj = len(load_mesh(root / seq["object"]["object_mesh"]).vertices)
        assert seq["contact"]["body"].shape == (t, 10475)
        assert seq["contact"]["object"].shape == (t, n_obj)
        assert 0 <= seq["contact"]["body"].min() and seq["contact"]["body"].max() <= 55


def test_pickles_hold_only_arrays_and_builtins(written):
    root, _, _ = written
    paths = sorted((root / "grab").rglob("*.npz"))
    assert paths
    for path in paths:
        entries = restricted_npz(path)
        assert set(entries) == KEYS
        assert isinstance(entries["body"].item()["params"]["transl"], np.ndarray)


def _read(body_models_root):
    """GRAB's own way: smplx with the subject ply as v_template and 24 PCA hand coefficients
    (flat_hand_mean=False); the object as ``v_template @ rodrigues(global_orient) + transl``."""

    def read(root, entry):
        seq = _load(root / entry["files"][0])
        params = seq["body"]["params"]
        v_template = load_mesh(root / seq["body"]["vtemp"]).vertices
        model = smplx.create(str(body_models_root), model_type="smplx", gender=seq["gender"], ext="npz",
                             num_pca_comps=seq["n_comps"], v_template=v_template, dtype=torch.float64)
        names = ("transl", "global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose",
                 "left_hand_pose", "right_hand_pose", "expression")
        body = forward(model, **{k: params[k] for k in names})
        obj = seq["object"]
        template = load_mesh(root / obj["object_mesh"]).vertices
        rot = Rotation.from_rotvec(obj["params"]["global_orient"]).as_matrix()
        return body, np.einsum("nj,tjk->tnk", template, rot) + obj["params"]["transl"][:, None]

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root))
    report("grab", **errors)
    assert max(errors.values()) < TOLERANCE_M


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The library's hands need not lie in the PCA-24 span: the layout carries their
    least-squares fit, which is what must come back. Every k-th frame of the clips is kept
    (per-frame layouts: the same poses and contacts; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("grab")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root))
    residual = max(max(e["notes"].values()) for e in manifest(release.root)["clips"])
    report("grab fixture", hand_pca_fit_change_rad=release.hand_fit_change_rad, writer_pca_residual_rad=residual, **errors)
    assert abs(residual - release.hand_fit_change_rad) < 1e-6
    assert max(errors.values()) < TOLERANCE_M


def test_refuses_what_grab_cannot_carry(tmp_path, body_models_root):
    neutral = make_clip(body_models_root, name="n", gender="neutral", fps=120.0, n_frames=4)
    with pytest.raises(ValueError, match="gender 'neutral'"):
        write_source("grab", [neutral], {"box": box()}, body_models_root, tmp_path / "g1")
    slow = make_clip(body_models_root, name="s", gender="male", fps=30.0, n_frames=4)
    with pytest.raises(ValueError, match="fps 30.0, expected 120.0"):
        write_source("grab", [slow], {"box": box()}, body_models_root, tmp_path / "g2")
