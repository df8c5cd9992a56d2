"""HODome (2026 release) fixtures read back the way the release's npz files are read."""

from __future__ import annotations

import numpy as np
import pytest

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
    round_trip_errors,
)

SMPLX_WIDTHS = {
    "betas": 10, "expression": 10, "global_orient": 3, "transl": 3, "jaw_pose": 3, "leye_pose": 3,
    "reye_pose": 3, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45,
}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    clips = {
        c.name: c
        for c in (
            make_clip(body_models_root, name="hd-a", subject="ann", fps=60.0, object_name="baseball", n_frames=30, seed=13),
            make_clip(body_models_root, name="hd-b", subject="ann", fps=60.0, object_name="baseball", n_frames=20, seed=14),
            make_clip(body_models_root, name="hd-c", subject="bob", fps=60.0, object_name="desk", n_frames=20, seed=15),
        )
    }
    objects = {"baseball": box((0.07, 0.8, 0.07)), "desk": box((1.2, 0.74, 0.6))}
    root = tmp_path_factory.mktemp("hodome") / "HODome"
    write_source("hodome", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def test_layout_keys_and_shapes(written):
    root, clips, _ = written
    entries = manifest(root)["clips"]
    # A second clip of the same subject and object takes the next free subject number.
    assert sorted(e["native_name"] for e in entries) == ["subject01_baseball", "subject02_baseball", "subject03_desk"]
    for entry in entries:
        t = clips[entry["clip"]].n_frames
        body = np.load(root / "smplx" / f"{entry['native_name']}.npz")
        for key, width in SMPLX_WIDTHS.items():
            assert body[key].shape == (t, width), key
        assert body["frame_ids"].shape == (t,) and str(body["gender"]) == "neutral"
        obj = np.load(root / "object" / f"{entry['native_name']}.npz")
        assert obj["object_R"].shape == (t, 3, 3) and obj["object_T"].shape == (t, 1, 3)
        assert float(obj["mocap_frame_rate"]) == 60.0
    assert (root / "scaned_object/desk/desk_face1000.obj").is_file()


def _read(body_models_root):
    """The 2026 release's way: SMPL-X neutral with full hands; ``object_R @ v + object_T``
    on the scanned mesh centred at its mean."""
    model = layer(body_models_root, "smplx", "neutral", num_betas=10, use_pca=False, flat_hand_mean=True)

    def read(root, entry):
        seq = entry["native_name"]
        body = np.load(root / "smplx" / f"{seq}.npz")
        obj = np.load(root / "object" / f"{seq}.npz")
        name = seq.split("_", 1)[1]
        template = load_mesh(root / "scaned_object" / name / f"{name}_face1000.obj").vertices
        template = template - template.mean(axis=0)
        posed = np.einsum("tij,nj->tni", obj["object_R"], template) + obj["object_T"]
        return forward(model, **{k: body[k] for k in SMPLX_WIDTHS}), posed

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root))
    report("hodome", **errors)
    assert max(errors.values()) < TOLERANCE_M


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The motion library's clips, every k-th frame kept (per-frame layouts: the same poses and
    contacts as the full clips; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("hodome")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root))
    report("hodome fixture", **errors)
    assert max(errors.values()) < TOLERANCE_M


def test_template_file_is_not_centred(written):
    root, _, _ = written
    mesh = load_mesh(root / "scaned_object/desk/desk_face1000.obj")
    assert np.linalg.norm(mesh.vertices.mean(axis=0)) > 0.01
