"""BEHAVE adapter: the SYNTHETIC release and the real sequence read back; bad input is named."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.behave import BehaveAdapter, parse_frame_times, simplified_mesh, snap_to_grid
from tests.sources.conftest import (
    TOLERANCE_M,
    assert_source_error,
    check_counts,
    compare_with_truth,
    copy_tree,
    layer,
    report,
    save_npz,
    stage_rejects,
    truncate,
)

SOURCE = "behave"
REAL_SEQUENCE = "Date01_Sub01_backpack_back"
REAL_FRAMES = 1408


@pytest.fixture(scope="module")
def fixture(native_fixture):
    return native_fixture(SOURCE)


def test_world_to_yup_flips_the_camera():
    r = get_adapter(SOURCE).world_to_yup
    np.testing.assert_allclose(r @ [0, -1, 0], [0, 1, 0])
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_frame_times_parse_and_snap(tmp_path):
    times = parse_frame_times(tmp_path / "x.npz", "frame_times", np.array(["t0003.000", "t0003.033", "t0003.100"]))
    np.testing.assert_allclose(times, [3.0, 3.033, 3.1])
    np.testing.assert_allclose(snap_to_grid(times, 30.0, 2e-3), [90 / 30, 91 / 30, 93 / 30], atol=1e-12)
    assert snap_to_grid(times + 0.01, 30.0, 2e-3) is None
    with pytest.raises(SourceError, match="'frame_times'.*t0003.033"):
        parse_frame_times(tmp_path / "x.npz", "frame_times", np.array(["3.033"]))


def test_simplified_mesh_names(tmp_path):
    assert simplified_mesh(tmp_path, "chairblack").name == "chairblack_f2500.ply"
    assert simplified_mesh(tmp_path, "tablesquare").name == "tablesquare_f2000.ply"
    assert simplified_mesh(tmp_path, "monitor").name == "monitor_closed_f1000.ply"
    assert simplified_mesh(tmp_path, "backpack").name == "backpack_f1000.ply"


def test_matches_synthetic_truth(fixture, body_models, body_models_root):
    adapter = get_adapter(SOURCE)
    items = adapter.items(fixture.root)
    assert items == sorted(items) and len(items) == len(fixture.clips)
    for item in items:
        (seq,) = adapter.read(fixture.root, item, body_models)
        clip, written = fixture.clip_of(item)
        assert (seq.gender, seq.body_model, seq.fps, seq.object) == (clip.gender, "smplh", 30.0, clip.object_name)
        # dropped frames show as gaps in the times, on the 30 fps grid of the clip's frames
        np.testing.assert_allclose(seq.frame_times - seq.frame_times[0],
                                   (np.asarray(written.frames) - written.frames[0]) / 30.0, atol=1e-9)
    for item, fit in compare_with_truth(fixture, adapter, body_models, body_models_root):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


@pytest.mark.slow
def test_matches_motion_library_truth(native_fixture, body_models, body_models_root):
    fixture = native_fixture(SOURCE, library=True)
    for item, fit in compare_with_truth(fixture, get_adapter(SOURCE), body_models, body_models_root):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


def test_layout_without_sequences_folder(fixture, body_models, tmp_path):
    """Sequence folders straight under the root (as the tarball unpacks) read the same."""
    flat = tmp_path / "flat"
    shutil.copytree(fixture.root / "sequences", flat)
    shutil.copytree(fixture.root / "objects", flat / "objects")
    adapter = get_adapter(SOURCE)
    nested = adapter.items(fixture.root)
    assert adapter.items(flat) == [i.split("/", 1)[1] for i in nested]
    (a,) = adapter.read(flat, adapter.items(flat)[0], body_models)
    (b,) = adapter.read(fixture.root, nested[0], body_models)
    np.testing.assert_array_equal(a.frames["body/transl"], b.frames["body/transl"])
    assert (a.extra["layout"], b.extra["layout"]) == (a.name, "sequences")


# ------------------------------------------------------------------------ real sequence


@pytest.fixture
def real_behave(real_dir):
    root = real_dir / "behave"
    if not (root / "sequences" / REAL_SEQUENCE).is_dir():
        pytest.skip(f"{root} holds no {REAL_SEQUENCE}")
    return root


def _without_info(real_behave, tmp_path):
    root = copy_tree(real_behave, tmp_path / "behave-no-info")
    (root / "sequences" / REAL_SEQUENCE / "info.json").unlink()
    return root


@pytest.mark.real
def test_real_sequence_ingests(real_behave, run_ingest, tmp_path):
    for root, gender_from in ((real_behave, "info.json"), (_without_info(real_behave, tmp_path), "subject id")):
        (seq,) = get_adapter(SOURCE).read(root, f"sequences/{REAL_SEQUENCE}", None)
        assert seq.extra["gender_from"] == gender_from
        run = run_ingest(SOURCE, root)
        assert run.exit_code == 0, run.output
        assert check_counts(run) == (1, 1, 0)
        row = run.reader().row(f"behave/{REAL_SEQUENCE}")
        assert (row["n_frames"], row["fps"], row["gender"], row["object"], row["subject"]) == \
            (REAL_FRAMES, 30.0, "male", "backpack", "Sub01")
        assert run.reader().objects()["backpack"]["vertices"].shape[1] == 3
        report(SOURCE, real=REAL_SEQUENCE, info_json=gender_from == "info.json", frames=row["n_frames"])


@pytest.mark.real
def test_real_sequence_is_upright_after_the_flip(real_behave, body_models_root):
    """With the synthetic SMPL-H, the flipped camera frame has the head above the pelvis and
    the backpack (centred simplified mesh) near the body."""
    adapter = get_adapter(SOURCE)
    (seq,) = adapter.read(real_behave, f"sequences/{REAL_SEQUENCE}", None)
    model = layer(body_models_root, "smplh", seq.gender, 10)
    f, r = seq.frames, adapter.world_to_yup
    n = seq.n_frames
    f64 = {k: torch.as_tensor(v.reshape(n, -1), dtype=torch.float64) for k, v in f.items()}
    with torch.no_grad():
        joints = model(betas=torch.as_tensor(np.tile(seq.betas, (n, 1))), transl=f64["body/transl"],
                       global_orient=f64["body/global_orient"], body_pose=f64["body/body_pose"],
                       left_hand_pose=f64["body/left_hand_pose"],
                       right_hand_pose=f64["body/right_hand_pose"]).joints.numpy() @ r.T
    head_above = float(np.mean(joints[:, 15, 1] > joints[:, 0, 1]))
    spine = joints[:, 6]
    backpack = f["object/translation"] @ r.T
    distance = np.linalg.norm(backpack - spine, axis=1)
    report(SOURCE, head_above_pelvis=f"{head_above:.3f}", backpack_spine_median_m=f"{np.median(distance):.3f}")
    assert head_above > 0.95
    assert np.median(distance) < 0.5


# ------------------------------------------------------------------------ bad input


def _load(path):
    with np.load(path, allow_pickle=False) as data:  # BEHAVE npz hold plain arrays only
        return dict(data)


def _edit(folder, file, edit):
    path = folder / file
    save_npz(path, edit(_load(path)))


def _both(folder, edit):
    for file in ("smpl_fit_all.npz", "object_fit_all.npz"):
        _edit(folder, file, edit)


def _nan(d):
    d["trans"] = d["trans"].astype(np.float64)
    d["trans"][2, 1] = np.inf
    return d


def _rename_subject(folder):
    (folder / "info.json").unlink(missing_ok=True)
    new = folder.with_name(folder.name.replace("_Sub0", "_Sub9", 1))
    folder.rename(new)
    return new


# name -> (break the copied folder (may return a renamed folder), file the error names, field)
CASES = {
    "missing_file": (lambda f: (f / "object_fit_all.npz").unlink(), "object_fit_all.npz", "file"),
    "missing_key": (lambda f: _edit(f, "smpl_fit_all.npz", lambda d: {k: v for k, v in d.items() if k != "trans"}),
                    "smpl_fit_all.npz", "trans"),
    "wrong_shape": (lambda f: _edit(f, "smpl_fit_all.npz", lambda d: {**d, "poses": d["poses"][:, :150]}),
                    "smpl_fit_all.npz", "poses"),
    "nan": (lambda f: _edit(f, "object_fit_all.npz", _nan), "object_fit_all.npz", "trans"),
    "one_frame": (lambda f: _both(f, lambda d: {k: (v[:1] if v.ndim else v) for k, v in d.items()}),
                  "smpl_fit_all.npz", "poses"),
    "bad_frame_times": (lambda f: _edit(f, "smpl_fit_all.npz", lambda d: {**d, "frame_times": np.char.replace(
        d["frame_times"], "t", "x")}), "smpl_fit_all.npz", "frame_times"),
    "unknown_subject": (_rename_subject, "Sub9", "subject"),
    "corrupt": (lambda f: truncate(f / "smpl_fit_all.npz"), "smpl_fit_all.npz", "file"),
}


@pytest.fixture
def broken(fixture, tmp_path):
    """A copy of the release with one broken copy of the first sequence per case, plus one
    whose object is not in the release (rejected by the stage, not the reader)."""
    root = copy_tree(fixture.root, tmp_path / "behave")
    good = get_adapter(SOURCE).items(root)
    src = root / good[0]
    bad = {}
    for case, (edit, _, _) in CASES.items():
        folder = src.with_name(f"{src.name}_{case.replace('_', '')}")
        shutil.copytree(src, folder)
        folder = edit(folder) or folder
        bad[case] = folder.relative_to(root).as_posix()
    ghost = src.with_name(src.name.replace(src.name.split("_")[2], "ghost"))
    shutil.copytree(src, ghost)
    (ghost / "info.json").unlink(missing_ok=True)
    bad["unknown_object"] = ghost.relative_to(root).as_posix()
    return root, good, bad


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_item_names_file_and_field(broken, case, body_models):
    root, _, bad = broken
    with pytest.raises(SourceError) as err:
        get_adapter(SOURCE).read(root, bad[case], body_models)
    assert_source_error(err, CASES[case][1], CASES[case][2])


def test_unreadable_info_json_is_named(broken, body_models):
    root, good, _ = broken
    (root / good[0] / "info.json").write_text("{not json")
    with pytest.raises(SourceError) as err:
        get_adapter(SOURCE).read(root, good[0], body_models)
    assert_source_error(err, "info.json", "file")


def test_stage_skips_bad_items_and_keeps_the_rest(broken, run_ingest):
    root, good, bad = broken
    run = run_ingest(SOURCE, root, on_error="skip")
    assert run.exit_code == 0, run.output
    assert check_counts(run) == (len(good) + len(bad), len(good), len(bad))
    rejects = stage_rejects(run)
    for case, item in bad.items():
        field = "object" if case == "unknown_object" else CASES[case][2]
        assert rejects[item]["field"] == field, rejects[item]
    assert "ghost" in rejects[bad["unknown_object"]]["reason"]
    assert sorted(run.reader().seq_ids) == sorted(f"behave/{i.split('/')[-1]}" for i in good)
    # the camera set-up align pools ground contacts over: the capture date of the name
    assert {sid: run.reader().row(sid)["setup"] for sid in run.reader().seq_ids} == \
        {sid: sid.split("/")[1].split("_")[0] for sid in run.reader().seq_ids}


def test_stage_fail_stops_with_the_message(broken, run_ingest):
    root, _, bad = broken
    run = run_ingest(SOURCE, root, on_error="fail")
    assert run.exit_code == 1 and "expected" in run.output, run.output


def test_info_json_wins_over_the_name(fixture, body_models, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "behave")
    item = get_adapter(SOURCE).items(root)[0]
    (root / item / "info.json").write_text(json.dumps({"gender": "female", "cat": "boxsmall"}))
    (seq,) = BehaveAdapter().read(root, item, body_models)
    assert (seq.gender, seq.object, seq.extra["gender_from"], seq.extra["object_from"]) == \
        ("female", "boxsmall", "info.json", "info.json")
    (root / item / "info.json").unlink()
    (seq,) = BehaveAdapter.with_options({"snap_frame_times": False}).read(root, item, body_models)
    assert (seq.extra["gender_from"], seq.extra["object_from"], seq.extra["frame_times_snapped"]) == \
        ("subject id", "sequence name", False)
