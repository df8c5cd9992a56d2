"""IMHD adapter: the SYNTHETIC release (per-date worlds, some z-up) matches its clips' truth
once each sequence's detected up axis is applied, and bad input is named and rejected.

Fixtures ``body_models``, ``run_ingest`` and the truth helpers come from this folder's conftest.
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.io.safe_pickle import load_pickle
from pipeline.sources.base import SourceError
from pipeline.sources.imhd import ADAPTER, AXES, IMHDAdapter
from tests.sources.conftest import (
    TOLERANCE_M,
    Payload,
    adapter_vertices,
    assert_rejected,
    copy_tree,
    fit_rigid,
    library_release,
    report,
    truth_vertices,
)

FPS = 60.0


@pytest.fixture(scope="module")
def release(body_models_root, tmp_path_factory):
    """The SYNTHETIC IMHD release of the motion library's clips, shared with the writer tests
    (read-only; tests/native_release.py): (root, clips, written, meshes)."""
    r = library_release("imhd", body_models_root, tmp_path_factory)
    return r.root, r.clips, r.written_by_name(), r.objects


def _part(name: str) -> tuple[str, int, int]:
    """(native sequence '<date>/<segment>/<sequence>', start, end) of a part's name."""
    folder, _, stem = name.rpartition("/")
    _, _, start, end = stem.split("_")
    return folder, int(start), int(end)


def test_release_matches_synthetic_truth(release, body_models_root, body_models):
    root, clips, written, meshes = release
    templates = ADAPTER.objects(root)
    items = ADAPTER.items(root)
    assert len(items) > len(written)  # long clips come in several parts
    worst, axes = 0.0, set()
    for item in items:
        (seq,) = ADAPTER.read(root, item, body_models)
        folder, start, end = _part(seq.name)
        w = written[folder]
        clip = clips[w.clip]
        assert (seq.object, seq.gender, seq.body_model, seq.fps, seq.n_frames) == (
            clip.object_name, "neutral", "smplh", FPS, end + 1 - start)
        native_up = np.asarray(w.world_to_native)[:3, :3] @ [0.0, 1.0, 0.0]
        assert np.allclose(AXES[seq.extra["up_axis"]], native_up, atol=1e-9), (seq.extra, native_up)
        axes.add(seq.extra["up_axis"])
        ours = adapter_vertices(seq, np.asarray(seq.extra["world_to_yup"]), body_models_root,
                                templates[seq.object].vertices)
        truth = truth_vertices(clip, np.asarray(w.frames)[start: end + 1], body_models_root,
                               np.asarray(meshes[clip.object_name].vertices))
        fit = fit_rigid(ours, truth, yaw_only=True)
        report("imhd", item=item, frames=seq.n_frames, up=seq.extra["up_axis"],
               up_cosine=f"{seq.extra['up_cosine']:.3f}", fit=str(fit))
        body_err, obj_err = fit.body_error_m, fit.object_error_m
        worst = max(worst, body_err, obj_err)
    report("imhd", sequences=len(items), max_vertex_error_mm=f"{worst * 1e3:.4f}", up_axes=sorted(axes))
    assert worst < TOLERANCE_M
    assert len(axes) > 1  # the fixture's dates differ in their up axis


def test_fixed_up_axis_option(release, body_models):
    root = release[0]
    adapter = IMHDAdapter.with_options({"up_axis": "+z"})
    np.testing.assert_array_equal(adapter.world_to_yup, [[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    (seq,) = adapter.read(root, ADAPTER.items(root)[0], body_models)
    assert seq.extra["up_axis"] == "+z"
    np.testing.assert_array_equal(ADAPTER.world_to_yup, np.eye(3))  # auto: per sequence
    with pytest.raises(ValueError, match="sources.imhd.options.up_axis"):
        IMHDAdapter.with_options({"up_axis": "up"})


def _gt(root: Path, item: str) -> dict:
    return load_pickle(root / item)


def _put(root: Path, rel: str, data) -> str:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(data, protocol=4))
    return rel


def test_tilted_body_is_rejected_in_auto_mode(release, body_models, tmp_path):
    root = copy_tree(release[0], tmp_path / "imhd")
    item = ADAPTER.items(root)[0]
    data = _gt(root, item)
    tilt = Rotation.from_rotvec([np.pi / 4, 0.0, 0.0]) * Rotation.from_rotvec(data["smplPose"][:, :3])
    data["smplPose"][:, :3] = tilt.as_rotvec()
    _put(root, item, data)
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, item, body_models)
    assert err.value.field == "smplPose" and "up_axis" in str(err.value)
    (seq,) = IMHDAdapter.with_options({"up_axis": "+y"}).read(root, item, body_models)
    assert np.isnan(seq.extra["up_cosine"])


def test_bat_segments_use_the_baseball_template(release, body_models, tmp_path):
    root = copy_tree(release[0], tmp_path / "imhd")
    item = ADAPTER.items(root)[0]
    date = Path(item).parts[1]
    obj = Path(item).parts[2].split("_")[2]
    shutil.copytree(root / "object_templates" / obj, root / "object_templates" / "baseball")
    rel = _put(root, f"ground_truth/{date}/{date}_xy_bat/swing1/gt_0_0_9.pkl",
               {k: v[:10] for k, v in _gt(root, item).items()})
    (seq,) = ADAPTER.read(root, rel, body_models)
    assert (seq.object, seq.subject) == ("baseball", "xy")


# ------------------------------------------------------------------ bad input


def _broken_release(release, tmp_path: Path, pwned: Path) -> tuple[Path, dict[str, tuple[str, str]]]:
    """A copy of the release plus one broken sequence per case: item -> (file part, field)."""
    root = copy_tree(release[0], tmp_path / "imhd")
    item = ADAPTER.items(root)[0]
    date, segment = Path(item).parts[1:3]
    good = _gt(root, item)
    cases: dict[str, tuple[str, str]] = {}

    def add(k: int, data, field: str, segment: str = segment, stem: str = "gt_0_0_9") -> None:
        rel = f"ground_truth/{date}/{segment}/9{k}/{stem}.pkl"
        _put(root, rel, data)
        cases[rel] = (rel, field)

    short = {key: v[:10] for key, v in good.items()}
    add(0, {k: v for k, v in short.items() if k != "smplTrans"}, "smplTrans")
    add(1, short | {"smplHandPose": short["smplHandPose"][:, :80]}, "smplHandPose")
    nan = short["objectRot"].copy()
    nan[4, 2] = np.nan
    add(2, short | {"objectRot": nan}, "objectRot")
    add(3, {key: v[:1] for key, v in short.items()}, "smplPose")
    add(4, short | {"smplPose": short["smplPose"][:, :60]}, "smplPose")
    add(5, short, "object", segment="sub01_09_lamp")
    add(6, [1, 2, 3], "file")
    add(7, {"smplPose": Payload(pwned)}, "pickle")
    add(8, short, "file")
    path = root / f"ground_truth/{date}/{segment}/98/gt_0_0_9.pkl"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    rel = _put(root, f"ground_truth/{date}/gt_0_0_9.pkl", short)
    cases[rel] = (rel, "path")
    return root, cases


def test_bad_input_is_named_and_skipped(release, run_ingest, tmp_path):
    pwned = tmp_path / "pwned"
    root, cases = _broken_release(release, tmp_path, pwned)
    run = run_ingest("imhd", root, on_error="skip")
    assert run.exit_code == 0, run.output
    assert_rejected(run, cases)
    assert len(run.reader().seq_ids) == len(ADAPTER.items(release[0]))
    assert not pwned.exists()


def test_bad_input_fails_the_stage_with_its_message(release, run_ingest, tmp_path):
    root = copy_tree(release[0], tmp_path / "imhd")
    item = ADAPTER.items(root)[0]
    data = _gt(root, item)
    _put(root, item, data | {"smplHandPose": data["smplHandPose"][:, :80]})
    run = run_ingest("imhd", root, on_error="fail")
    assert run.exit_code == 1
    message = " ".join(run.output.split())
    assert f"{Path(item).name}: field 'smplHandPose': expected shape (" in message and "90), found" in message


def test_malicious_pickle_is_refused_and_never_runs(release, body_models, tmp_path):
    root = copy_tree(release[0], tmp_path / "imhd")
    item = ADAPTER.items(root)[0]
    pwned = tmp_path / "pwned"
    _put(root, item, {"smplPose": Payload(pwned)})
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, item, body_models)
    assert err.value.field == "pickle" and "system" in str(err.value)
    assert not pwned.exists()
