"""InterCap fixtures read back the way InterCap's res.pkl files are read."""

from __future__ import annotations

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

MALE = {"01", "02", "04", "05", "10"}
ARRAY_WIDTHS = {
    "betas": 10, "global_orient": 3, "transl": 3, "jaw_pose": 3, "leye_pose": 3, "reye_pose": 3,
    "body_pose": 63, "left_hand_pose": 12, "right_hand_pose": 12, "expression": 10,
}


@pytest.fixture(scope="module")
def written(tmp_path_factory, body_models_root):
    clips = {
        c.name: c
        for c in (
            make_clip(body_models_root, name="ic-a", subject="ann", gender="female", object_name="suitcase",
                      pca_comps=12, n_frames=20, seed=7),
            make_clip(body_models_root, name="ic-b", subject="ann", gender="female", object_name="suitcase",
                      pca_comps=12, n_frames=16, seed=8),
            make_clip(body_models_root, name="ic-c", subject="bob", gender="male", object_name="07",
                      pca_comps=12, n_frames=18, seed=9),
        )
    }
    objects = {"suitcase": box(), "07": box((0.45, 0.9, 0.5))}
    root = tmp_path_factory.mktemp("intercap") / "InterCap"
    write_source("intercap", list(clips.values()), objects, body_models_root, root)
    return root, clips, objects


def _result(path) -> dict:
    return restricted_load(path.read_bytes())


def test_layout_keys_and_shapes(written):
    root, clips, _ = written
    entries = manifest(root)["clips"]
    assert sorted(e["native_name"] for e in entries) == ["01/07/Seg_0", "03/01/Seg_0", "03/01/Seg_1"]
    # as in the release: no template folder, one posed first-frame object mesh per segment
    assert not (root / "objs").exists()
    assert sorted(p.relative_to(root).as_posix() for p in root.rglob("*.ply")) == [
        f"Res/{n}/Mesh/00000_second_obj.ply" for n in ("01/07/Seg_0", "03/01/Seg_0", "03/01/Seg_1")]
    for entry in entries:
        res = _result(root / entry["files"][0])
        t = clips[entry["clip"]].n_frames
        for key, width in ARRAY_WIDTHS.items():
            assert res[key].shape == (t, width) and res[key].dtype == np.float32, key
        assert isinstance(res["ob_pose"], list) and len(res["ob_pose"]) == t
        assert isinstance(res["ob_trans"], list) and res["ob_trans"][0].shape == (3,)


def _read(body_models_root):
    """InterCap's way: SMPL-X, 10 betas, 12 PCA hand coefficients with flat_hand_mean=False;
    the object as ``v @ R.T + t`` on the raw template, which InterAct's process_intercap.py
    takes from the segment's first-frame mesh: ``(v_0 - ob_trans[0]) @ R(-ob_pose[0]).T``."""

    def read(root, entry):
        sub, _, _ = entry["native_name"].split("/")
        segment = root / "Res" / entry["native_name"]
        res = restricted_load((segment / "res.pkl").read_bytes())
        model = layer(body_models_root, "smplx", "male" if sub in MALE else "female", num_betas=10,
                      use_pca=True, num_pca_comps=12, flat_hand_mean=False)
        body = forward(model, **{k: res[k] for k in ARRAY_WIDTHS})
        assert body[..., 2].min() > 0
        first = load_mesh(segment / "Mesh" / "00000_second_obj.ply").vertices
        template = (first - res["ob_trans"][0]) @ Rotation.from_rotvec(-res["ob_pose"][0]).as_matrix().T
        rot = Rotation.from_rotvec(np.stack(res["ob_pose"])).as_matrix()
        return body, np.einsum("nj,tij->tni", template, rot) + np.stack(res["ob_trans"])[:, None]

    return read


def test_recovers_world_motion(written, body_models_root):
    root, clips, objects = written
    errors = round_trip_errors(root, clips, objects, body_models_root, _read(body_models_root))
    report("intercap", **errors)
    assert max(errors.values()) < TOLERANCE_M


@pytest.mark.slow
def test_fixture_clips_round_trip(library, body_models_root):
    """The library's hands need not lie in the PCA-12 span: the layout carries their
    least-squares fit, which is what must come back. Every k-th frame of the clips is kept
    (per-frame layouts: the same poses and contacts; LIBRARY_STRIDE in tests/native_release.py)."""
    release = library("intercap")
    errors = round_trip_errors(release.root, release.truth, release.objects, body_models_root, _read(body_models_root))
    residual = max(max(e["notes"].values()) for e in manifest(release.root)["clips"])
    report("intercap fixture", hand_pca_fit_change_rad=release.hand_fit_change_rad, writer_pca_residual_rad=residual, **errors)
    assert abs(residual - release.hand_fit_change_rad) < 1e-6
    assert max(errors.values()) < TOLERANCE_M


def test_hands_outside_the_pca_span_are_projected_and_recorded(tmp_path, body_models_root):
    clip = make_clip(body_models_root, name="ic-full", gender="male", object_name="cup", n_frames=6, seed=10)
    written = write_source("intercap", [clip], {"cup": box()}, body_models_root, tmp_path / "ic")
    assert written[0].notes["left_hand_pca_residual"] > 0.01
