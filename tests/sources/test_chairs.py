"""CHAIRS adapter: the SYNTHETIC release read back matches the truth; bad input is named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.chairs import PARTS, ChairsAdapter, read_npy
from tests.sources.conftest import (
    CHAIRS_GENDER,
    TOLERANCE_M,
    Payload,
    assert_source_error,
    check_counts,
    compare_with_truth,
    copy_tree,
    report,
    stage_rejects,
    truncate,
)

SOURCE = "chairs"
DATA = Path("AHOI_Data/DATA_FOLDER")
INFO = Path("AHOI_Data/AHOI_ROOT/Metas/object_info.npy")
ARRAYS = ("human_pose", "human_betas", "human_orient", "human_transl", "object_id", "object_location",
          "object_rotation", "object_root_location", "object_root_rotation", "img_name")


# the fixture's gender (the release has none; see CHAIRS_GENDER)
ADAPTER = ChairsAdapter.with_options({"gender": CHAIRS_GENDER})


@pytest.fixture(scope="module")
def fixture(native_fixture):
    return native_fixture(SOURCE)


def _adapter_hands(clip, written, seq):
    # The release has no hand pose: the truth is posed with the hands the adapter gives.
    return seq.frames["body/left_hand_pose"], seq.frames["body/right_hand_pose"]


def test_matches_synthetic_truth(fixture, body_models, body_models_root):
    adapter = ADAPTER
    items = adapter.items(fixture.root)
    assert items == sorted(items) and len(items) == len(fixture.clips)
    assert all(i.startswith(f"{DATA.as_posix()}/img_name.npy#") for i in items)
    for item in items:
        (seq,) = adapter.read(fixture.root, item, body_models)
        clip, _ = fixture.clip_of(item)
        assert (seq.gender, seq.body_model, seq.fps, seq.object) == (CHAIRS_GENDER, "smplx", 10.0, clip.object_name)
        assert seq.frame_times is None and seq.extra["part_deviation_m"] < 1e-5
    fits = compare_with_truth(fixture, adapter, body_models, body_models_root, _adapter_hands)
    for item, fit in fits:
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)
        assert fit.tilt_deg < 45, "the +y camera frame is roughly upright (align removes the tilt)"


@pytest.mark.slow
def test_matches_motion_library_truth(native_fixture, body_models, body_models_root):
    fixture = native_fixture(SOURCE, library=True)
    for item, fit in compare_with_truth(fixture, ADAPTER, body_models, body_models_root, _adapter_hands):
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


def test_hands_rest_at_the_mean_unless_flat(fixture, body_models):
    item = ADAPTER.items(fixture.root)[0]
    (mean,) = ADAPTER.read(fixture.root, item, body_models)
    (flat,) = ChairsAdapter.with_options({"gender": CHAIRS_GENDER, "flat_hand_mean": True}).read(
        fixture.root, item, body_models)
    _, mean_l, _, _ = body_models.hand_pca("smplx", CHAIRS_GENDER)
    np.testing.assert_allclose(mean.frames["body/left_hand_pose"][0].ravel(), mean_l)
    assert not flat.frames["body/left_hand_pose"].any()


def test_templates_are_the_centred_union_of_parts(fixture):
    info = read_npy(fixture.root / INFO)
    objects = ADAPTER.objects(fixture.root)
    assert sorted(objects) == sorted(str(i) for i in info["object_ids"].tolist())
    for i, object_id in enumerate(info["object_ids"].tolist()):
        template = objects[str(object_id)]
        n = int(info["vertex_len"][i].sum())
        assert template.vertices.shape == (n, 3) and template.faces.max() < n
        np.testing.assert_allclose(template.vertices.mean(axis=0), 0.0, atol=1e-9)


def test_defaults_and_up_option():
    assert ChairsAdapter().options.gender == "male"  # the official CHAIRS loaders' model
    assert np.allclose(get_adapter(SOURCE).world_to_yup, np.eye(3))
    np.testing.assert_allclose(ChairsAdapter.with_options({"up": "-y"}).world_to_yup @ [0, -1, 0], [0, 1, 0])


# ------------------------------------------------------------------------ editing the arrays


def _arrays(root: Path) -> dict[str, np.ndarray]:
    return {name: np.load(root / DATA / f"{name}.npy") for name in ARRAYS}


def _save(root: Path, arrays: dict[str, np.ndarray]) -> None:
    for name, value in arrays.items():
        np.save(root / DATA / f"{name}.npy", value)


def _add_sequence(root: Path, src: str, new: str, edit=None, view: str | None = None) -> str:
    """Append a copy of sequence ``src``'s rows as sequence ``new`` (optionally another view),
    changed by ``edit(rows dict)``; returns its item."""
    arrays = _arrays(root)
    rows = np.flatnonzero([n.split("/")[0] == src for n in arrays["img_name"]])
    part = {k: v[rows].copy() for k, v in arrays.items()}
    names = []
    for name in part["img_name"]:
        _, old_view, file = name.split("/")
        v = view or old_view
        names.append(f"{new}/{v}/rgb_{new}_{v}_{file.rsplit('_', 1)[1]}")
    part["img_name"] = np.array(names)
    if edit:
        part = edit(part)
    _save(root, {k: np.concatenate([arrays[k], part[k]]) for k in ARRAYS})
    return f"{DATA.as_posix()}/img_name.npy#{new}"


def _seq(item: str) -> str:
    return item.split("#")[1]


def test_view_choice_and_frame_gaps(fixture, body_models, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "chairs")
    adapter = ADAPTER
    first = _seq(adapter.items(root)[0])
    _add_sequence(root, first, first, view="7", edit=lambda p: {**p, "human_transl": p["human_transl"] + 1.0})
    gap = _add_sequence(root, first, "0999", edit=lambda p: {k: np.delete(v, 3, axis=0) for k, v in p.items()})
    (low,) = adapter.read(root, adapter.items(root)[0], body_models)
    (seven,) = ChairsAdapter.with_options({"gender": CHAIRS_GENDER, "view": "7"}).read(root, adapter.items(root)[0], body_models)
    assert (low.extra["view"], seven.extra["view"], low.extra["views"]) == ("1", "7", ["1", "7"])
    assert (low.extra["setup"], seven.extra["setup"]) == ("view 1", "view 7")  # one ground plane per view
    np.testing.assert_allclose(seven.frames["body/transl"] - low.frames["body/transl"], 1.0, atol=1e-6)
    (gapped,) = adapter.read(root, gap, body_models)
    step = np.diff(gapped.frame_times)
    np.testing.assert_allclose(step, np.where(np.arange(step.size) == 2, 0.2, 0.1), atol=1e-12)
    report(SOURCE, views=low.extra["views"], gap_times=gapped.frame_times[:5].round(3).tolist())


# ------------------------------------------------------------------------ bad input


def _nan(p):
    p["human_transl"] = p["human_transl"].astype(np.float64)
    p["human_transl"][1, 0] = np.nan
    return p


def _root_nan(p):
    p["object_root_rotation"] = p["object_root_rotation"].astype(np.float64)
    p["object_root_rotation"][0, 2] = np.inf
    return p


def _articulated(p):
    p["object_rotation"] = p["object_rotation"].copy()
    p["object_rotation"][:, PARTS.index("seat"), 0] += 0.3
    return p


def _mixed(p):
    p["object_id"] = p["object_id"].copy()
    p["object_id"][-1] = 46 if p["object_id"][0] != 46 else 17
    return p


# per-sequence defects: name -> (edit of the sequence's rows, file, field)
SEQUENCE_CASES = {
    "nan": (_nan, "human_transl.npy", "human_transl"),
    "root_inf": (_root_nan, "object_root_rotation.npy", "object_root_rotation"),
    "one_frame": (lambda p: {k: v[:1] for k, v in p.items()}, "img_name.npy", "img_name"),
    "unknown_object": (lambda p: {**p, "object_id": np.full_like(p["object_id"], 999)}, "object_id.npy", "object_id"),
    "two_objects": (_mixed, "object_id.npy", "object_id"),
    "articulated": (_articulated, "object_rotation.npy", "object_rotation"),
}


@pytest.fixture
def broken(fixture, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "chairs")
    good = ADAPTER.items(root)
    bad = {case: _add_sequence(root, _seq(good[0]), f"09{k:02d}", edit)
           for k, (case, (edit, _, _)) in enumerate(SEQUENCE_CASES.items())}
    return root, good, bad


@pytest.mark.parametrize("case", sorted(SEQUENCE_CASES))
def test_bad_sequence_names_file_and_field(broken, case, body_models):
    root, _, bad = broken
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, bad[case], body_models)
    assert_source_error(err, SEQUENCE_CASES[case][1], SEQUENCE_CASES[case][2])


def test_articulated_chair_kept_without_the_check(broken, body_models):
    root, _, bad = broken
    (seq,) = ChairsAdapter.with_options({"gender": CHAIRS_GENDER, "rigid_tolerance_m": None}).read(root, bad["articulated"], body_models)
    assert seq.extra["part_deviation_m"] > 0.01


def test_stage_skips_bad_sequences_and_keeps_the_rest(broken, run_ingest):
    root, good, bad = broken
    run = run_ingest(SOURCE, root, on_error="skip")
    assert run.exit_code == 0, run.output
    assert check_counts(run) == (len(good) + len(bad), len(good), len(bad))
    rejects = stage_rejects(run)
    for case, item in bad.items():
        assert rejects[item]["field"] == SEQUENCE_CASES[case][2], rejects[item]
    assert sorted(run.reader().seq_ids) == sorted(f"chairs/{_seq(i)}" for i in good)


def test_stage_fail_stops_with_the_message(broken, run_ingest):
    root, _, _ = broken
    run = run_ingest(SOURCE, root, on_error="fail")
    assert run.exit_code == 1 and "expected" in run.output, run.output


# file-level defects break every sequence: name -> (break the release, file, field)
FILE_CASES = {
    "missing_file": (lambda root, _: (root / DATA / "human_pose.npy").unlink(), "human_pose.npy", "file"),
    "wrong_shape": (lambda root, _: np.save(root / DATA / "human_pose.npy", np.load(root / DATA / "human_pose.npy")[:, :60]),
                    "human_pose.npy", "human_pose"),
    "too_few_rows": (lambda root, _: np.save(root / DATA / "human_betas.npy", np.load(root / DATA / "human_betas.npy")[:-1]),
                     "human_betas.npy", "human_betas"),
    "corrupt": (lambda root, _: truncate(root / DATA / "human_orient.npy", 0.3), "human_orient.npy", "file"),
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
def test_bad_file_rejects_every_sequence(fixture, case, body_models, run_ingest, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "chairs")
    items = ADAPTER.items(root)
    edit, file, field = FILE_CASES[case]
    edit(root, tmp_path)
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, items[0], body_models)
    assert_source_error(err, file, field)
    run = run_ingest(SOURCE, root, on_error="skip")
    assert run.exit_code == 0, run.output
    assert check_counts(run) == (len(items), 0, len(items))


def test_corrupt_image_index_stops_the_stage(fixture, run_ingest, tmp_path):
    """img_name.npy indexes every sequence: unreadable, the stage stops with a message naming
    it (exit 1, no traceback) instead of crashing while listing the items."""
    root = copy_tree(fixture.root, tmp_path / "chairs")
    truncate(root / DATA / "img_name.npy", 0.3)
    with pytest.raises(SourceError) as err:
        ADAPTER.items(root)
    assert_source_error(err, "img_name.npy", "file")
    run = run_ingest(SOURCE, root)
    assert run.exit_code == 1 and "img_name.npy" in run.output and "expected" in run.output, run.output
    assert "Traceback" not in run.output, run.output


def _write_info(root: Path, value) -> None:
    holder = np.empty((), dtype=object)
    holder[()] = value
    np.save(root / INFO, holder, allow_pickle=True)


def test_malicious_object_info_is_refused_and_never_runs(fixture, run_ingest, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "chairs")
    info = read_npy(root / INFO)
    _write_info(root, {**info, "vertex_len": Payload(tmp_path / "pwned")})
    with pytest.raises(SourceError) as err:
        ADAPTER.objects(root)
    assert_source_error(err, "object_info.npy", "pickle")
    assert "system" in str(err.value) and not (tmp_path / "pwned").exists()
    run = run_ingest(SOURCE, root)
    assert run.exit_code == 1 and "object_info.npy" in run.output and not (tmp_path / "pwned").exists()


def test_object_info_missing_or_incomplete(fixture, tmp_path):
    root = copy_tree(fixture.root, tmp_path / "chairs")
    info = read_npy(root / INFO)
    _write_info(root, {k: v for k, v in info.items() if k != "init_shift"})
    with pytest.raises(SourceError) as err:
        ADAPTER.objects(root)
    assert_source_error(err, "object_info.npy", "init_shift")
    (root / INFO).unlink()
    with pytest.raises(SourceError) as err:
        ADAPTER.objects(root)
    assert_source_error(err, "chairs", "object_info.npy")
