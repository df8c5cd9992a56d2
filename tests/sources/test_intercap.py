"""InterCap adapter: the SYNTHETIC release read back matches the truth; bad input is named."""

from __future__ import annotations

import pickle
import shutil

import numpy as np
import pytest

from pipeline.io.safe_pickle import load_pickle
from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.intercap import OBJECTS, InterCapAdapter
from tests.sources.conftest import (
    TOLERANCE_M,
    Payload,
    assert_source_error,
    check_counts,
    compare_with_truth,
    copy_tree,
    stage_rejects,
    truncate,
)

SOURCE = "intercap"


@pytest.fixture(scope="module")
def fixture(native_fixture):
    return native_fixture(SOURCE)


def test_world_to_yup_flips_the_camera():
    r = get_adapter(SOURCE).world_to_yup
    np.testing.assert_allclose(r @ [0, -1, 0], [0, 1, 0])
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_matches_synthetic_truth(fixture, body_models, body_models_root):
    adapter = get_adapter(SOURCE)
    items = adapter.items(fixture.root)
    assert items == sorted(items) and len(items) == len(fixture.clips)
    for item in items:
        (seq,) = adapter.read(fixture.root, item, body_models)
        clip, _ = fixture.clip_of(item)
        assert (seq.gender, seq.body_model, seq.fps) == (clip.gender, "smplx", 30.0)
        assert seq.object == OBJECTS[item.split("/")[2]] and seq.extra["n_comps"] == 12
    for item, fit in compare_with_truth(fixture, adapter, body_models, body_models_root):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


@pytest.mark.slow
def test_matches_motion_library_truth(native_fixture, body_models, body_models_root):
    """The truth is posed with the library hands' projection onto InterCap's 12-component
    span (what the layout can hold)."""
    fixture = native_fixture(SOURCE, library=True)
    for item, fit in compare_with_truth(fixture, get_adapter(SOURCE), body_models, body_models_root):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


def _result(root, item):
    return load_pickle(root / item / "res.pkl")


def test_older_result_files_read_the_same(fixture, body_models, tmp_path):
    """res_2.pkl (a dict) and res_1.pkl (per-frame dicts) of older releases give the same
    sequence as res.pkl, and the file used is recorded."""
    root = copy_tree(fixture.root, tmp_path / "intercap")
    adapter = get_adapter(SOURCE)
    item = adapter.items(root)[0]
    (ref,) = adapter.read(root, item, body_models)
    data = _result(root, item)
    (root / item / "res.pkl").rename(root / item / "res_2.pkl")
    (two,) = adapter.read(root, item, body_models)
    n = ref.n_frames
    frames = [{k: np.asarray(v)[t] for k, v in data.items() if np.ndim(v) >= 1 and len(v) == n} for t in range(n)]
    (root / item / "res_2.pkl").unlink()
    (root / item / "res_1.pkl").write_bytes(pickle.dumps(frames))
    (one,) = adapter.read(root, item, body_models)
    assert (ref.extra["file"], two.extra["file"], one.extra["file"]) == ("res.pkl", "res_2.pkl", "res_1.pkl")
    for other in (two, one):
        for key, value in ref.frames.items():
            np.testing.assert_allclose(other.frames[key], value, atol=1e-12, err_msg=key)


def test_subject_09_gender_option(fixture, body_models, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "intercap")
    item = get_adapter(SOURCE).items(root)[0]
    new = root / "Res" / "09" / item.split("/")[2] / "Seg_0"
    shutil.copytree(root / item, new)
    rel = new.relative_to(root).as_posix()
    assert InterCapAdapter().read(root, rel, body_models)[0].gender == "female"
    assert InterCapAdapter.with_options({"subject_09_gender": "male"}).read(root, rel, body_models)[0].gender == "male"
    with pytest.raises(ValueError, match="subject_09_gender"):
        InterCapAdapter.with_options({"subject_09_gender": "other"})


# ------------------------------------------------------------------------ bad input


def _edit(edit):
    def apply(folder, tmp_path):
        data = load_pickle(folder / "res.pkl")
        (folder / "res.pkl").write_bytes(pickle.dumps(edit(data)))
    return apply


def _nan(d):
    d["transl"] = np.asarray(d["transl"], dtype=np.float64)
    d["transl"][3, 2] = np.nan
    return d


def _one_frame(d):
    n = len(d["transl"])
    return {k: (v[:1] if np.ndim(v) >= 1 and len(v) == n else v) for k, v in d.items()}


def _malicious(folder, tmp_path):
    data = load_pickle(folder / "res.pkl")
    data["camera"] = Payload(tmp_path / "pwned")
    (folder / "res.pkl").write_bytes(pickle.dumps(data))


def _moved(subject=None, obj=None):
    """Move the copied segment under another subject / object folder."""
    def apply(folder, tmp_path):
        parts = folder.parts
        target = folder.parents[2] / (subject or parts[-3]) / (obj or parts[-2]) / parts[-1]
        target.parent.mkdir(parents=True, exist_ok=True)
        folder.rename(target)
        return target
    return apply


# name -> (break the copied segment folder, file the error names, field)
CASES = {
    "missing_file": (lambda f, _: (f / "res.pkl").unlink(), "Seg_", "file"),
    "missing_key": (_edit(lambda d: {k: v for k, v in d.items() if k != "ob_pose"}), "res.pkl", "ob_pose"),
    "wrong_shape": (_edit(lambda d: {**d, "body_pose": np.asarray(d["body_pose"])[:, :60]}), "res.pkl", "body_pose"),
    "nan": (_edit(_nan), "res.pkl", "transl"),
    "one_frame": (_edit(_one_frame), "res.pkl", "transl"),
    "not_a_dict": (_edit(lambda d: [1, 2, 3]), "res.pkl", "file"),
    "unknown_object": (_moved(obj="11"), "11", "object"),
    "unknown_subject": (_moved(subject="11"), "Res/11", "subject"),
    "corrupt": (lambda f, _: truncate(f / "res.pkl"), "res.pkl", "file"),
    "malicious": (_malicious, "res.pkl", "pickle"),
}


@pytest.fixture
def broken(fixture, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "intercap")
    good = get_adapter(SOURCE).items(root)
    src = root / good[0]
    bad = {}
    for k, (edit, _, _) in enumerate(CASES.values()):
        folder = src.with_name(f"Seg_{90 + k}")
        shutil.copytree(src, folder)
        folder = edit(folder, tmp_path) or folder
        bad[list(CASES)[k]] = folder.relative_to(root).as_posix()
    return root, good, bad


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_item_names_file_and_field(broken, case, body_models, tmp_path):
    root, _, bad = broken
    with pytest.raises(SourceError) as err:
        get_adapter(SOURCE).read(root, bad[case], body_models)
    assert_source_error(err, CASES[case][1], CASES[case][2])
    assert not (tmp_path / "pwned").exists()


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
    assert check_counts(run) == (len(good) + len(bad), len(good), len(bad))
    rejects = stage_rejects(run)
    for case, item in bad.items():
        assert rejects[item]["field"] == CASES[case][2], rejects[item]
    assert not (tmp_path / "pwned").exists()
    # one calibrated camera for the release: align fits one ground plane for all sequences
    assert {run.reader().row(sid)["setup"] for sid in run.reader().seq_ids} == {"camera 1"}


def test_stage_fail_stops_with_the_message(broken, run_ingest):
    root, _, _ = broken
    run = run_ingest(SOURCE, root, on_error="fail")
    assert run.exit_code == 1 and "expected" in run.output, run.output
