"""GRAB adapter: the SYNTHETIC release read back matches the truth; bad input is named."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from pipeline.io.safe_pickle import load_npz
from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.common import Z_UP_TO_Y_UP
from pipeline.sources.grab import GrabAdapter, Options
from tests.sources.conftest import (
    TOLERANCE_M,
    Payload,
    assert_source_error,
    check_counts,
    compare_with_truth,
    copy_tree,
    save_npz,
    stage_rejects,
    truncate,
)

SOURCE = "grab"


@pytest.fixture(scope="module")
def fixture(native_fixture):
    return native_fixture(SOURCE)


def test_world_to_yup_takes_z_to_y():
    adapter = get_adapter(SOURCE)
    np.testing.assert_allclose(adapter.world_to_yup @ [0, 0, 1], [0, 1, 0])
    np.testing.assert_allclose(adapter.world_to_yup @ adapter.world_to_yup.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(Z_UP_TO_Y_UP) == pytest.approx(1.0)


def test_matches_synthetic_truth(fixture, body_models, body_models_root):
    adapter = get_adapter(SOURCE)
    items = adapter.items(fixture.root)
    assert items == sorted(items) and len(items) == len(fixture.clips)
    for template in adapter.objects(fixture.root).values():
        np.testing.assert_allclose(template.vertices.mean(axis=0), 0.0, atol=1e-9)
    for item in items:
        (seq,) = adapter.read(fixture.root, item, body_models)
        clip, _ = fixture.clip_of(item)
        assert (seq.gender, seq.body_model, seq.fps, seq.object) == (clip.gender, "smplx", 120.0, clip.object_name)
        assert seq.extra["v_template"] == seq.subject and seq.betas.shape == (0,)
    for item, fit in compare_with_truth(fixture, adapter, body_models, body_models_root):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


@pytest.mark.slow
def test_matches_motion_library_truth(native_fixture, body_models, body_models_root):
    """The library's clips carry hands outside GRAB's 24-component span: the truth is posed
    with their projection onto it (what the layout can hold), shorter clips as
    tests/native_release.py says."""
    fixture = native_fixture(SOURCE, library=True)
    for item, fit in compare_with_truth(fixture, get_adapter(SOURCE), body_models, body_models_root):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


def test_flat_hand_mean_option_drops_the_mean(fixture, body_models):
    item = get_adapter(SOURCE).items(fixture.root)[0]
    (mean_rel,) = GrabAdapter().read(fixture.root, item, body_models)
    (flat_rel,) = GrabAdapter.with_options({"flat_hand_mean": True}).read(fixture.root, item, body_models)
    _, mean_l, _, mean_r = body_models.hand_pca("smplx", mean_rel.gender)
    np.testing.assert_allclose(mean_rel.frames["body/left_hand_pose"] - flat_rel.frames["body/left_hand_pose"],
                               np.broadcast_to(mean_l.reshape(15, 3), (mean_rel.n_frames, 15, 3)), atol=1e-12)
    np.testing.assert_allclose(mean_rel.frames["body/right_hand_pose"] - flat_rel.frames["body/right_hand_pose"],
                               np.broadcast_to(mean_r.reshape(15, 3), (mean_rel.n_frames, 15, 3)), atol=1e-12)
    assert Options().flat_hand_mean is False


def test_unknown_option_is_named():
    with pytest.raises(ValueError, match=r"sources\.grab\.options\.flat_hands"):
        GrabAdapter.with_options({"flat_hands": True})


# ------------------------------------------------------------------------ bad input


def _edit(data: dict, path: tuple, value) -> dict:
    data = copy.deepcopy(data)
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is None:
        del target[path[-1]]
    else:
        target[path[-1]] = value(target[path[-1]]) if callable(value) else value
    return data


def _one_frame(data: dict) -> dict:
    data = copy.deepcopy(data)
    for part in ("body", "object"):
        data[part]["params"] = {k: v[:1] for k, v in data[part]["params"].items()}
    data["n_frames"] = 1
    return data


def _nan(x):
    x = np.array(x, dtype=np.float64)
    x[1, 0] = np.nan
    return x


# name -> (edit of the npz dict or a file-level breaker, field the error names)
CASES = {
    "missing_key": (lambda d: _edit(d, ("object",), None), "object"),
    "missing_inner_key": (lambda d: _edit(d, ("body", "params", "transl"), None), "body.params.transl"),
    "wrong_shape": (lambda d: _edit(d, ("body", "params", "body_pose"), lambda x: x[:, :60]), "body.params.body_pose"),
    "nan": (lambda d: _edit(d, ("object", "params", "transl"), _nan), "object.params.transl"),
    "one_frame": (_one_frame, "body.params.transl"),
    "unknown_object": (lambda d: _edit(d, ("obj_name",), "ghost"), "obj_name"),
    "unknown_subject": (lambda d: _edit(d, ("sbj_id",), "s99"), "sbj_id"),
    "bad_gender": (lambda d: _edit(d, ("gender",), "other"), "gender"),
    "corrupt": ("truncate", "file"),
    "malicious": ("payload", "pickle"),
}


def _break(root, item: str, case: str, tmp_path) -> str:
    """A copy of ``item`` under a new name, broken as ``case``; returns the new item."""
    src = root / item
    new = src.with_name(f"{src.stem}_{case}.npz")
    edit, _ = CASES[case]
    if edit == "truncate":
        new.write_bytes(src.read_bytes())
        truncate(new)
    elif edit == "payload":
        data = load_npz(src)
        data["body"] = Payload(tmp_path / "pwned")
        save_npz(new, data, object_scalars=True)
    else:
        save_npz(new, edit(load_npz(src)), object_scalars=True)
    return new.relative_to(root).as_posix()


@pytest.fixture
def broken(fixture, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "grab")
    good = get_adapter(SOURCE).items(root)
    bad = {case: _break(root, good[0], case, tmp_path) for case in CASES}
    return root, good, bad


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_item_names_file_and_field(broken, case, body_models, tmp_path):
    root, _, bad = broken
    with pytest.raises(SourceError) as err:
        get_adapter(SOURCE).read(root, bad[case], body_models)
    assert_source_error(err, bad[case], CASES[case][1])
    assert not (tmp_path / "pwned").exists()


def test_missing_file(fixture, body_models):
    with pytest.raises(SourceError) as err:
        get_adapter(SOURCE).read(fixture.root, "grab/s1/nothing_lift.npz", body_models)
    assert_source_error(err, "nothing_lift.npz", "file")


def test_malicious_pickle_is_refused_and_never_runs(broken, body_models, tmp_path):
    root, _, bad = broken
    with pytest.raises(SourceError) as err:
        get_adapter(SOURCE).read(root, bad["malicious"], body_models)
    assert "system" in str(err.value) and "nothing in the file ran" in str(err.value)
    assert not (tmp_path / "pwned").exists()


def test_stage_skips_bad_items_and_keeps_the_rest(broken, run_ingest, tmp_path):
    root, good, bad = broken
    run = run_ingest(SOURCE, root, on_error="skip")
    assert run.exit_code == 0, run.output
    n_input, n_sequences, n_rejected = check_counts(run)
    rejects = stage_rejects(run)
    assert (n_input, n_sequences, n_rejected) == (len(good) + len(bad), len(good), len(bad))
    for case, item in bad.items():
        assert rejects[item]["field"].startswith(CASES[case][1]) and item in rejects[item]["reason"], rejects[item]
    assert not (tmp_path / "pwned").exists()
    reader = run.reader()
    assert sorted(reader.seq_ids) == sorted(f"grab/{s.split('/')[1]}_{s.split('/')[2][:-4]}" for s in good)
    assert sorted(reader.objects()) == sorted(get_adapter(SOURCE).objects(root))
    assert set(reader.statics()["v_template"]) >= {reader.row(s)["subject"] for s in reader.seq_ids}


def test_stage_fail_stops_with_the_message(broken, run_ingest):
    root, _, bad = broken
    run = run_ingest(SOURCE, root, on_error="fail")
    assert run.exit_code == 1
    assert "error" in run.output and "expected" in run.output
    assert any(item in run.output for item in bad.values()), run.output
