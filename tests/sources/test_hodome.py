"""HODome adapter: the SYNTHETIC 2026 release matches its clips' truth, legacy SMPL-H files
written as the NeuralDome toolbox writes them pose as its EasyMocap model does, and bad
input is named and rejected item by item.

Fixtures ``body_models``, ``run_ingest`` and the truth helpers come from this folder's conftest.
"""

from __future__ import annotations

import shutil
import tarfile
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices, rest_pelvis
from pipeline.motion.world import object_vertices
from pipeline.sources.base import BodyModels, SourceError
from pipeline.sources.common import read_mesh
from pipeline.sources.hodome import ADAPTER, HODomeAdapter
from tests.sources.conftest import (
    TOLERANCE_M,
    Payload,
    adapter_vertices,
    assert_rejected,
    copy_tree,
    fit_rigid,
    layer,
    library_release,
    report,
    truth_vertices,
)

FPS = 60.0


@pytest.fixture(scope="module")
def release(body_models_root, tmp_path_factory):
    """The SYNTHETIC HODome release of the motion library's clips, shared with the writer
    tests (read-only; tests/native_release.py): (root, clips by name, written, meshes)."""
    r = library_release("hodome", body_models_root, tmp_path_factory)
    return r.root, r.clips, r.written_by_name(), r.objects


def test_release_matches_synthetic_truth(release, body_models_root, body_models):
    root, clips, written, meshes = release
    templates = ADAPTER.objects(root)
    items = ADAPTER.items(root)
    assert items == sorted(f"smplx/{name}.npz" for name in written)
    worst = 0.0
    for item in items:
        (seq,) = ADAPTER.read(root, item, body_models)
        w = written[seq.name]
        clip = clips[w.clip]
        assert (seq.subject, seq.object, seq.gender, seq.body_model, seq.fps) == (
            seq.name.split("_")[0], clip.object_name, "neutral", "smplx", FPS)
        assert seq.n_frames == len(w.frames) and seq.frame_times is None
        ours = adapter_vertices(seq, ADAPTER.world_to_yup, body_models_root, templates[seq.object].vertices)
        truth = truth_vertices(clip, w.frames, body_models_root, np.asarray(meshes[clip.object_name].vertices))
        fit = fit_rigid(ours, truth, yaw_only=True)
        report("hodome", item=item, frames=seq.n_frames, fit=str(fit))
        body_err, obj_err = fit.body_error_m, fit.object_error_m
        worst = max(worst, body_err, obj_err)
    report("hodome", sequences=len(items), max_vertex_error_mm=f"{worst * 1e3:.4f}")
    assert worst < TOLERANCE_M


def test_templates_are_centred_file_vertices(release):
    root, _, _, _ = release
    for name, tpl in ADAPTER.objects(root).items():
        raw, faces = read_mesh(root / "scaned_object" / name / f"{name}_face1000.obj")
        np.testing.assert_allclose(tpl.vertices, raw - raw.mean(0), atol=1e-12)
        np.testing.assert_array_equal(tpl.faces, faces)


def test_template_inside_a_tar_archive(release, tmp_path):
    root = copy_tree(release[0], tmp_path / "hodome")
    name = sorted(p.name for p in (root / "scaned_object").iterdir())[0]
    folder = root / "scaned_object" / name
    with tarfile.open(root / "scaned_object" / f"{name}.tar", "w") as tar:
        tar.add(folder, arcname=name)
    expected = ADAPTER.objects(root)[name]
    shutil.rmtree(folder)
    got = ADAPTER.objects(root)[name]
    np.testing.assert_allclose(got.vertices, expected.vertices, atol=1e-12)
    np.testing.assert_array_equal(got.faces, expected.faces)


# ------------------------------------------------------------------ variants of the release


def _npz(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:  # the fixture's own plain arrays
        return {k: data[k] for k in data.files}


def _save(path: Path, arrays: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def test_frame_ids_with_gaps_index_the_object(release, body_models, tmp_path):
    root = copy_tree(release[0], tmp_path / "hodome")
    name = sorted(release[2])[0]
    body = _npz(root / "smplx" / f"{name}.npz")
    keep = np.r_[0:10, 15:40]
    _save(root / "smplx" / f"{name}.npz",
          {k: (v[keep] if np.ndim(v) and v.shape[0] == body["transl"].shape[0] else v) for k, v in body.items()})
    (full,) = ADAPTER.read(release[0], f"smplx/{name}.npz", body_models)
    (seq,) = ADAPTER.read(root, f"smplx/{name}.npz", body_models)
    assert seq.extra["object_frames"] == "frame_ids"
    np.testing.assert_allclose(seq.frame_times, body["frame_ids"][keep] / FPS)
    for key in ("object/rotation", "object/translation", "body/transl"):
        np.testing.assert_allclose(seq.frames[key], full.frames[key][keep], atol=1e-12)
    with pytest.raises(SourceError) as err:
        HODomeAdapter.with_options({"object_frames": "rows"}).read(root, f"smplx/{name}.npz", body_models)
    assert err.value.field == "object_R" and "one per body row" in str(err.value)


def test_flat_hand_mean_option_adds_the_model_mean(release, body_models):
    root, _, written, _ = release
    item = f"smplx/{sorted(written)[0]}.npz"
    (flat,) = ADAPTER.read(root, item, body_models)
    (mean,) = HODomeAdapter.with_options({"flat_hand_mean": False}).read(root, item, body_models)
    _, mean_l, _, mean_r = body_models.hand_pca("smplx", "neutral")
    np.testing.assert_allclose(mean.frames["body/left_hand_pose"], flat.frames["body/left_hand_pose"]
                               + mean_l.reshape(15, 3))
    np.testing.assert_allclose(mean.frames["body/right_hand_pose"], flat.frames["body/right_hand_pose"]
                               + mean_r.reshape(15, 3))
    assert mean.extra["flat_hand_mean"] is False
    with pytest.raises(ValueError, match="sources.hodome.options.flat_hands"):
        HODomeAdapter.with_options({"flat_hands": True})


LEGACY_SEQ = "subject07_box"
REAL_PELVIS = np.array([0.0, -0.22, 0.03])  # roughly where the real SMPL-H rest pelvis sits (m)


@pytest.fixture(scope="module")
def legacy_models(tmp_path_factory, body_models_root) -> Path:
    """The synthetic SMPL-H neutral model moved so that its rest pelvis sits where the real
    model's does: the synthetic one has it at the origin, where ``R(Rh) J0 - J0`` vanishes and
    a wrong root convention could not show."""
    root = tmp_path_factory.mktemp("legacy-body-models")
    (root / "smplh").mkdir()
    with np.load(body_models_root / "smplh" / "SMPLH_NEUTRAL.npz", allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["v_template"] = arrays["v_template"] + REAL_PELVIS
    arrays["J"] = arrays["J"] + REAL_PELVIS
    np.savez(root / "smplh" / "SMPLH_NEUTRAL.npz", **arrays)
    return root


def _easymocap_vertices(models: Path, width: int, poses: np.ndarray, betas: np.ndarray, rh: np.ndarray,
                        th_raw: np.ndarray, hands: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and joints the toolbox's EasyMocap SMPL-H model gives a legacy frame set,
    ``R(Rh) @ lbs(poses, shapes) + Th`` with hands on MANO's non-flat mean, through smplx:
    156 = root, body, full hands as LBS takes them (``SMPLHModel.extend_poses`` returns them
    as they are); 63 = body without root, PCA hands ``hands`` (T,2k) or the mean (None);
    90 = root, body, 12 PCA coefficients per hand (``SMPLlayer.extend_pose``)."""
    n = poses.shape[0]
    if width == 156:
        model = layer(models, "smplh", "neutral")
        root, body, left, right = poses[:, :3], poses[:, 3:66], poses[:, 66:111], poses[:, 111:]
    else:
        k = 12 if width == 90 else (0 if hands is None else hands.shape[1] // 2)
        model = layer(models, "smplh", "neutral", use_pca=True, num_pca_comps=max(k, 1), flat_hand_mean=False)
        if width == 90:
            root, body, left, right = poses[:, :3], poses[:, 3:66], poses[:, 66:78], poses[:, 78:]
        else:
            root, body = np.zeros((n, 3)), poses
            left, right = (np.zeros((n, 1)),) * 2 if hands is None else (hands[:, :k], hands[:, k:])
    t = partial(torch.as_tensor, dtype=torch.float64)
    with torch.no_grad():
        out = model(betas=t(np.tile(betas[: model.num_betas], (n, 1))), global_orient=t(root), body_pose=t(body),
                    left_hand_pose=t(left), right_hand_pose=t(right))
    rot = Rotation.from_rotvec(rh).as_matrix()
    lift = [np.einsum("tij,tvj->tvi", rot, x.numpy()) + th_raw[:, None] for x in (out.vertices, out.joints)]
    return lift[0], lift[1]


def _toolbox_legacy_release(tmp_path: Path, models: Path, width: int = 156, handl: bool = False,
                            raw_th: bool = False) -> tuple[Path, tuple[np.ndarray, np.ndarray], dict]:
    """A legacy ``smplh/`` + ``object/`` + ``scaned_object/`` release written here as the NeuralDome
    toolbox's ``scripts/process_all_ground.py`` writes it: per-frame EasyMocap parameters
    stacked with their one-person axis ((T,1,...)), ``Th`` converted to the standard SMPL
    convention ``Th - J0 + R(Rh) J0`` (``convert_to_standard_smpl_Th``; ``raw_th`` keeps
    EasyMocap's own), model 'smplh', gender 'neutral', 60 fps; object ``object_R`` (T,3,3),
    ``object_T`` (T,1,3). Returns (root, expected (vertices, joints), the written arrays)."""
    rng = np.random.default_rng(7 + width)
    n = 12
    betas = np.zeros(16)
    betas[:10] = rng.normal(0, 1, 10)  # the synthetic SMPL-H model has 10 shape directions
    body = rng.normal(0, 0.3, (n, 63))
    root_pose = np.zeros((n, 3)) if width == 63 else rng.normal(0, 0.3, (n, 3))
    hands = rng.normal(0, 1.0, (n, 24)) if (width == 63 and handl) else None
    tail = {156: rng.normal(0, 0.4, (n, 90)), 90: rng.normal(0, 1.0, (n, 24)), 63: np.zeros((n, 0))}[width]
    poses = body if width == 63 else np.concatenate([root_pose, body, tail], axis=1)
    rh = Rotation.random(n, random_state=3).as_rotvec()
    th_raw = rng.normal(0, 1, (n, 3))
    expected = _easymocap_vertices(models, width, poses, betas, rh, th_raw, hands)
    j0 = rest_pelvis(layer(models, "smplh", "neutral"), betas)  # lbs(..., only_shape=True) joint 0
    th = th_raw if raw_th else th_raw - j0 + np.einsum("tij,j->ti", Rotation.from_rotvec(rh).as_matrix(), j0)
    root = tmp_path / f"hodome-legacy-{width}"
    root.mkdir()
    (root / "SYNTHETIC.md").write_text("SYNTHETIC - a legacy HODome layout written by tests/sources/test_hodome.py "
                                       "as the NeuralDome toolbox's process_all_ground.py lays it out\n")
    human = {"betas": np.tile(betas, (n, 1, 1)), "poses": poses[:, None], "Rh": rh[:, None], "Th": th[:, None],
             "model": "smplh", "gender": "neutral", "mocap_frame_rate": 60}
    if hands is not None:
        human.update(handl=hands[:, None, :12], handr=hands[:, None, 12:])
    _save(root / "smplh" / f"{LEGACY_SEQ}.npz", human)
    obj = {"object_R": Rotation.random(n, random_state=4).as_matrix(), "object_T": rng.normal(0, 1, (n, 1, 3)),
           "mocap_frame_rate": 60}
    _save(root / "object" / f"{LEGACY_SEQ}.npz", obj)
    box = trimesh.creation.box(extents=(0.3, 0.2, 0.4))
    box.apply_translation((0.5, -0.2, 0.1))
    (root / "scaned_object" / "box").mkdir(parents=True)
    box.export(root / "scaned_object" / "box" / "box_face1000.obj")
    return root, expected, {**human, **obj, "box": np.asarray(box.vertices)}


def _legacy_errors(seq, models: Path, expected: tuple[np.ndarray, np.ndarray]) -> tuple[float, float]:
    """Largest vertex and joint distances (m) of an adapter sequence, posed by smplx (full
    hands on the flat mean, 16 betas), from the toolbox's vertices and joints."""
    verts, joints = body_vertices(layer(models, "smplh", "neutral"), seq.frames, seq.betas, joints=True)
    n_joints = expected[1].shape[1]
    return (float(np.linalg.norm(verts - expected[0], axis=-1).max()),
            float(np.linalg.norm(joints[:, :n_joints] - expected[1], axis=-1).max()))


@pytest.mark.parametrize("width, handl", [(156, False), (63, True), (63, False), (90, False)])
def test_legacy_body_matches_the_toolbox(tmp_path, legacy_models, width, handl):
    """Legacy SMPL-H files as the toolbox writes them pose within 1 mm of the toolbox's
    EasyMocap model, whichever of its pose layouts the file holds."""
    root, expected, written = _toolbox_legacy_release(tmp_path, legacy_models, width, handl)
    assert ADAPTER.items(root) == [f"smplh/{LEGACY_SEQ}.npz"]
    (seq,) = ADAPTER.read(root, f"smplh/{LEGACY_SEQ}.npz", BodyModels(str(legacy_models)))
    assert (seq.body_model, seq.gender, seq.extra["layout"], seq.fps) == ("smplh", "neutral", "smplh-legacy", FPS)
    assert seq.extra["hands"] == {156: "full", 90: "pca12", 63: "pca12" if handl else "mean"}[width]
    np.testing.assert_allclose(seq.betas, written["betas"][0, 0])
    vertex_err, joint_err = _legacy_errors(seq, legacy_models, expected)
    print(f"[hodome] legacy smplh width {width} ({seq.extra['hands']}): vertices {vertex_err * 1e3:.6f} mm, "
          f"joints {joint_err * 1e3:.6f} mm")
    assert vertex_err < TOLERANCE_M and joint_err < TOLERANCE_M


def test_legacy_translation_is_not_converted_twice(tmp_path, legacy_models):
    """Guards the double conversion: the released Th is already smplx's transl (the toolbox
    converted it); converting it again as raw EasyMocap output moves the body by
    ``R(Rh) J0 - J0`` (centimetres), which the default must not do."""
    root, expected, _ = _toolbox_legacy_release(tmp_path, legacy_models)
    again = HODomeAdapter.with_options({"legacy_translation": "easymocap"})
    (seq,) = again.read(root, f"smplh/{LEGACY_SEQ}.npz", BodyModels(str(legacy_models)))
    err, _ = _legacy_errors(seq, legacy_models, expected)
    print(f"[hodome] toolbox file converted a second time: {err * 1e3:.1f} mm off")
    assert err > 0.01


def test_raw_easymocap_translation_option(tmp_path, legacy_models):
    root, expected, _ = _toolbox_legacy_release(tmp_path, legacy_models, raw_th=True)
    (default,) = ADAPTER.read(root, f"smplh/{LEGACY_SEQ}.npz", BodyModels(str(legacy_models)))
    (raw,) = HODomeAdapter.with_options({"legacy_translation": "easymocap"}).read(
        root, f"smplh/{LEGACY_SEQ}.npz", BodyModels(str(legacy_models)))
    assert raw.extra["legacy_translation"] == "easymocap"
    assert _legacy_errors(raw, legacy_models, expected)[0] < TOLERANCE_M
    assert _legacy_errors(default, legacy_models, expected)[0] > 0.01  # raw Th read as standard is off


@pytest.mark.parametrize("width", [66, 78, 165])
def test_legacy_pose_width_outside_the_toolbox_layouts_is_refused(tmp_path, legacy_models, width):
    root, _, written = _toolbox_legacy_release(tmp_path, legacy_models)
    poses = np.zeros((written["poses"].shape[0], 1, width))
    _save(root / "smplh" / f"{LEGACY_SEQ}.npz", {**{k: written[k] for k in ("betas", "Rh", "Th")}, "poses": poses})
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, f"smplh/{LEGACY_SEQ}.npz", BodyModels(str(legacy_models)))
    message = str(err.value)
    assert err.value.field == "poses" and f"{LEGACY_SEQ}.npz" in err.value.path
    assert all(str(w) in message for w in (156, 63, 90)) and f"found {width}" in message


def test_object_rotation_transposed_option(tmp_path, legacy_models):
    """Downloads made before 30 June 2024 hold object_R transposed; the option reads them back."""
    root, _, written = _toolbox_legacy_release(tmp_path, legacy_models)
    item = f"smplh/{LEGACY_SEQ}.npz"
    (seq,) = ADAPTER.read(root, item, BodyModels(str(legacy_models)))
    box = written["box"] - written["box"].mean(0)
    posed = np.einsum("tij,vj->tvi", written["object_R"], box) + written["object_T"]
    np.testing.assert_allclose(object_vertices(box, seq.frames["object/rotation"], seq.frames["object/translation"]),
                               posed, atol=1e-9)
    _save(root / "object" / f"{LEGACY_SEQ}.npz",
          {"object_R": np.swapaxes(written["object_R"], 1, 2), "object_T": written["object_T"], "mocap_frame_rate": 60})
    (old,) = HODomeAdapter.with_options({"object_rotation_transposed": True}).read(root, item, BodyModels(str(legacy_models)))
    assert old.extra["object_rotation_transposed"] is True
    np.testing.assert_allclose(old.frames["object/rotation"], seq.frames["object/rotation"], atol=1e-9)


def test_layout_option_picks_the_body_folder(tmp_path, body_models_root, body_models, release):
    legacy, _, _ = _toolbox_legacy_release(tmp_path, body_models_root)
    copy_tree(release[0] / "smplx", legacy / "smplx")
    both = ADAPTER.items(legacy)
    assert f"smplh/{LEGACY_SEQ}.npz" in both and all(i.startswith(("smplx/", "smplh/")) for i in both)
    assert HODomeAdapter.with_options({"layout": "smplh"}).items(legacy) == [f"smplh/{LEGACY_SEQ}.npz"]
    shutil.copy(legacy / "smplh" / f"{LEGACY_SEQ}.npz", legacy / "smplx" / f"{LEGACY_SEQ}.npz")
    assert f"smplh/{LEGACY_SEQ}.npz" not in ADAPTER.items(legacy)  # auto prefers smplx/


# ------------------------------------------------------------------ bad input


def _broken_release(release, tmp_path: Path, pwned: Path) -> tuple[Path, dict[str, tuple[str, str]]]:
    """A copy of the release plus one broken sequence per case: item -> (file part, field)."""
    root = copy_tree(release[0], tmp_path / "hodome")
    base = sorted(release[2])[0]
    obj = base.split("_")[-1]
    body, pose = _npz(root / "smplx" / f"{base}.npz"), _npz(root / "object" / f"{base}.npz")
    n = body["transl"].shape[0]
    cases: dict[str, tuple[str, str]] = {}

    def add(k: int, body_arrays: dict | None, object_arrays: dict | None, file: str, field: str, obj_name=obj):
        name = f"subject{90 + k}_{obj_name}"
        if body_arrays is not None:
            _save(root / "smplx" / f"{name}.npz", body_arrays)
        if object_arrays is not None:
            _save(root / "object" / f"{name}.npz", object_arrays)
        cases[f"smplx/{name}.npz"] = (file.format(name=name), field)

    add(0, body, None, "object/{name}.npz", "file")  # missing file
    add(1, {k: v for k, v in body.items() if k != "transl"}, pose, "smplx/{name}.npz", "transl")
    add(2, {**body, "body_pose": body["body_pose"][:, :62]}, pose, "smplx/{name}.npz", "body_pose")
    nan = body["global_orient"].copy()
    nan[3, 1] = np.nan
    add(3, {**body, "global_orient": nan}, pose, "smplx/{name}.npz", "global_orient")
    add(4, {k: (v[:1] if np.ndim(v) and v.shape[0] == n else v) for k, v in body.items()},
        {**pose, "object_R": pose["object_R"][:1], "object_T": pose["object_T"][:1]}, "smplx/{name}.npz", "transl")
    add(5, body, pose, "smplx/{name}.npz", "object", obj_name="lamp")  # unknown object
    add(6, body, {**pose, "object_R": 2.0 * pose["object_R"]}, "object/{name}.npz", "object_R")
    add(7, body, pose, "smplx/{name}.npz", "file")
    path = root / "smplx" / f"subject97_{obj}.npz"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # truncated download
    evil = np.empty((), dtype=object)
    evil[()] = Payload(pwned)
    add(8, {**body, "gender": evil}, pose, "smplx/{name}.npz", "pickle")
    return root, cases


def test_bad_input_is_named_and_skipped(release, run_ingest, tmp_path):
    pwned = tmp_path / "pwned"
    root, cases = _broken_release(release, tmp_path, pwned)
    run = run_ingest("hodome", root, on_error="skip")
    assert run.exit_code == 0, run.output
    assert_rejected(run, cases)
    assert sorted(run.reader().seq_ids) == sorted(f"hodome/{name}" for name in release[2])
    assert not pwned.exists()


def test_bad_input_fails_the_stage_with_its_message(release, run_ingest, tmp_path):
    root = copy_tree(release[0], tmp_path / "hodome")
    name = sorted(release[2])[0]
    body = _npz(root / "smplx" / f"{name}.npz")
    _save(root / "smplx" / f"{name}.npz", {**body, "body_pose": body["body_pose"][:, :62]})
    run = run_ingest("hodome", root, on_error="fail")
    assert run.exit_code == 1
    message = " ".join(run.output.split())
    assert f"{name}.npz: field 'body_pose': expected shape (" in message and "63), found" in message


def test_malicious_pickle_is_refused_and_never_runs(release, body_models, tmp_path):
    root = copy_tree(release[0], tmp_path / "hodome")
    name = sorted(release[2])[0]
    pwned = tmp_path / "pwned"
    evil = np.empty((), dtype=object)
    evil[()] = Payload(pwned)
    body = _npz(root / "smplx" / f"{name}.npz")
    _save(root / "smplx" / f"{name}.npz", {**body, "gender": evil})
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, f"smplx/{name}.npz", body_models)
    assert err.value.field == "pickle" and "system" in str(err.value)
    assert not pwned.exists()


def test_unreadable_template_is_named(release, tmp_path):
    root = copy_tree(release[0], tmp_path / "hodome")
    name = sorted(p.name for p in (root / "scaned_object").iterdir())[0]
    (root / "scaned_object" / name / f"{name}_face1000.obj").write_text("v 0 0 0\n")
    with pytest.raises(SourceError) as err:
        ADAPTER.objects(root)
    assert err.value.field == "mesh" and f"{name}_face1000.obj" in err.value.path
