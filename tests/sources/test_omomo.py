"""OMOMO adapter: the SYNTHETIC release matches its clips' truth (z-up, scaled templates,
two-part objects), text is kept, and bad input is named and rejected item by item.

Fixtures ``body_models_root``, ``body_models`` and ``run_ingest`` come from this folder's conftest.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from functools import lru_cache
from pathlib import Path

import joblib
import numpy as np
import pytest
import smplx
import torch
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices, rest_pelvis
from pipeline.io.safe_pickle import load_pickle
from pipeline.motion.world import object_vertices, transform_sequence
from pipeline.sources.base import SourceError
from pipeline.sources.omomo import ADAPTER, OMOMOAdapter
from pipeline.synth.native import write_source
from pipeline.synth.objects import object_mesh

FPS = 30.0
STRIDE = 2
TOLERANCE_M = 1e-3
TRAIN = "train_diffusion_manip_seq_joints24.p"


# ------------------------------------------------------------------ fixtures and truth


@lru_cache(maxsize=8)
def _layer(root: str, family: str, gender: str):
    return smplx.create(root, model_type=family, gender=gender, ext="npz", dtype=torch.float64, num_betas=16,
                        use_pca=False, flat_hand_mean=True)


def _posed(frames: dict, betas: np.ndarray, gender: str, models: Path, template: np.ndarray,
           world_to_yup: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body (T,V,3) and object (T,N,3) vertices of contract frames, turned by ``world_to_yup``."""
    layer = _layer(str(models), "smplx", gender)
    frames = transform_sequence(frames, world_to_yup, np.zeros(3), rest_pelvis(layer, betas))
    body = body_vertices(layer, frames, betas)
    return body, object_vertices(template, frames["object/rotation"], frames["object/translation"])


def _clip_frames(clip, idx: np.ndarray) -> dict:
    flat = np.zeros((len(idx), 15, 3))  # OMOMO carries no hand pose: the truth is the flat hand
    return {"body/transl": clip.transl[idx], "body/global_orient": clip.global_orient[idx],
            "body/body_pose": clip.body_pose[idx], "body/left_hand_pose": flat, "body/right_hand_pose": flat,
            "object/rotation": clip.object_rotation[idx], "object/translation": clip.object_translation[idx]}


def _turn_about_vertical(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares turn about +y (3,3) and shift (3,) taking points a (N,3) onto b (N,3)."""
    h = (a - a.mean(0)).T @ (b - b.mean(0))
    rot = Rotation.from_rotvec([0.0, np.arctan2(h[2, 0] - h[0, 2], h[0, 0] + h[2, 2]), 0.0]).as_matrix()
    return rot, b.mean(0) - rot @ a.mean(0)


def _errors(ours: tuple, truth: tuple, same_vertices: bool) -> tuple[float, float]:
    """(body, object) largest vertex errors (m) after the fit; where our template's vertices
    differ from the truth mesh's (two-part objects), the object error is each of our
    vertices' distance to the nearest truth vertex, with the fit from the body alone."""
    pairs = list(zip(ours, truth, strict=True)) if same_vertices else [(ours[0], truth[0])]
    rot, shift = _turn_about_vertical(np.concatenate([x.reshape(-1, 3) for x, _ in pairs]),
                                      np.concatenate([y.reshape(-1, 3) for _, y in pairs]))
    body = float(np.linalg.norm(ours[0] @ rot.T + shift - truth[0], axis=-1).max())
    moved = ours[1] @ rot.T + shift
    if same_vertices:
        return body, float(np.linalg.norm(moved - truth[1], axis=-1).max())
    return body, max(float(cKDTree(t).query(m)[0].max()) for m, t in zip(moved, truth[1], strict=True))


def _write(tmp_path_factory, models: Path, clips: list, name: str):
    meshes = {c.object_name: object_mesh("omomo", c.object_name) for c in clips}
    root = tmp_path_factory.mktemp(name) / "omomo"
    written = write_source("omomo", clips, meshes, models, root)
    return root, {c.name: c for c in clips}, {w.native_name: w for w in written}, meshes


@pytest.fixture(scope="session")
def library_clips(body_models_root):
    from pipeline.synth.motions import fixture_clips

    return [spec.sample(FPS, body_models_root) for spec in fixture_clips("omomo")]


@pytest.fixture(scope="session")
def release(tmp_path_factory, body_models_root, library_clips):
    """The SYNTHETIC OMOMO release of the fixture clips: (root, clips, written, meshes)."""
    return _write(tmp_path_factory, body_models_root, library_clips, "omomo-release")


@pytest.fixture(scope="session")
def two_part_release(tmp_path_factory, body_models_root, library_clips):
    """One fixture clip's motion carrying the two-part mop."""
    clip = dataclasses.replace(library_clips[0], name="mop-clip", object_name="mop")
    return _write(tmp_path_factory, body_models_root, [clip], "omomo-mop")


def _compare(release, models: Path, body_models) -> float:
    root, clips, written, meshes = release
    templates = ADAPTER.objects(root)
    items = ADAPTER.items(root)
    assert len(items) == len(written)
    worst = 0.0
    for item in items:
        (seq,) = ADAPTER.read(root, item, body_models)
        w = written[seq.name]
        clip = clips[w.clip]
        assert (seq.subject, seq.object, seq.gender, seq.body_model, seq.fps) == (
            seq.name.split("_")[0], clip.object_name, clip.gender, "smplx", FPS)
        assert seq.n_frames == len(w.frames) and seq.text == [clip.text]
        idx = np.arange(0, seq.n_frames, STRIDE)
        ours = _posed({k: v[idx] for k, v in seq.frames.items()}, seq.betas, seq.gender, models,
                      templates[seq.object].vertices, ADAPTER.world_to_yup)
        mesh = np.asarray(meshes[clip.object_name].vertices)
        truth = _posed(_clip_frames(clip, np.asarray(w.frames)[idx]), clip.betas, clip.gender, models, mesh, np.eye(3))
        body_err, obj_err = _errors(ours, truth, same_vertices=len(mesh) == len(templates[seq.object].vertices))
        print(f"[omomo] {item} ({seq.name}): {seq.n_frames} frames, body {body_err * 1e3:.4f} mm, "
              f"object {obj_err * 1e3:.4f} mm, scale {seq.extra['object_scale']:.4f}")
        worst = max(worst, body_err, obj_err)
    print(f"[omomo] sequences={len(items)} max_vertex_error_mm={worst * 1e3:.4f}")
    return worst


def test_release_matches_synthetic_truth(release, body_models_root, body_models):
    assert _compare(release, body_models_root, body_models) < TOLERANCE_M


def test_two_part_object_is_one_rigid_template(two_part_release, body_models_root, body_models):
    assert _compare(two_part_release, body_models_root, body_models) < TOLERANCE_M
    root = two_part_release[0]
    (item,) = ADAPTER.items(root)
    (seq,) = ADAPTER.read(root, item, body_models)
    assert seq.object == "mop" and seq.extra["two_part_offset"] < 1e-5
    with pytest.raises(SourceError) as err:
        OMOMOAdapter.with_options({"two_part": "reject"}).read(root, item, body_models)
    assert err.value.field == "obj_bottom_rot"


def test_bottom_part_moving_is_rejected(two_part_release, body_models, tmp_path):
    root = shutil.copytree(two_part_release[0], tmp_path / "omomo")
    (item,) = ADAPTER.items(root)
    file, _, key = item.partition("#")
    data = load_pickle(root / file)
    seq = data[int(key)]
    turn = Rotation.from_rotvec(np.linspace(0, 0.4, len(seq["obj_rot"]))[:, None] * [1.0, 0.0, 0.0]).as_matrix()
    seq["obj_bottom_rot"] = (seq["obj_bottom_rot"] @ turn).astype(np.float32)
    joblib.dump(data, root / file)
    with pytest.raises(SourceError) as err:
        ADAPTER.read(root, item, body_models)
    assert err.value.field == "obj_bottom_rot" and "moves up to" in str(err.value)


def test_template_holds_the_scale(release):
    root = release[0]
    for tpl in ADAPTER.objects(root).values():
        np.testing.assert_allclose(tpl.vertices.mean(0), 0.0, atol=1e-9)
    scales = [s["obj_scale"][0] for f in root.glob("*.p") for s in load_pickle(f).values()]
    assert all(abs(s - 1.0) > 1e-3 for s in scales)  # the fixture's scales are not 1: folding shows


def test_world_is_z_up():
    np.testing.assert_array_equal(ADAPTER.world_to_yup, [[1, 0, 0], [0, 0, 1], [0, -1, 0]])


# ------------------------------------------------------------------ bad input


class _Payload:
    """Unpickling this would run ``touch <target>``."""

    def __init__(self, target: Path):
        self.target = str(target)

    def __reduce__(self):
        import os

        return os.system, (f"touch {self.target}",)


def _broken_release(release, tmp_path: Path, pwned: Path) -> tuple[Path, dict[str, tuple[str, str]]]:
    """A copy of the release with broken sequences added to the train file and two broken
    files: item -> (file part, field)."""
    root = shutil.copytree(release[0], tmp_path / "omomo")
    data = load_pickle(root / TRAIN)
    base = data[min(data)]
    n = len(base["trans"])
    name = str(base["seq_name"])
    obj = name.split("_")[1]
    cases: dict[str, tuple[str, str]] = {}

    def add(k: int, seq: dict, field: str, file: str | None = None):
        data[k] = seq
        cases[f"{TRAIN}#{k}"] = (file or f"{TRAIN}#{k}", field)

    def per_frame(seq: dict, rows: slice) -> dict:
        return {key: (v[rows] if np.ndim(v) and len(v) == n and key not in ("rest_offsets",) else v)
                for key, v in seq.items()}

    add(100, {k: v for k, v in base.items() if k != "root_orient"} | {"seq_name": f"sub3_{obj}_100"}, "root_orient")
    add(101, base | {"seq_name": f"sub3_{obj}_101", "pose_body": base["pose_body"][:, :60]}, "pose_body")
    nan = base["trans"].copy()
    nan[2, 0] = np.nan
    add(102, base | {"seq_name": f"sub3_{obj}_102", "trans": nan}, "trans")
    add(103, per_frame(base, slice(0, 1)) | {"seq_name": f"sub3_{obj}_103"}, "trans")
    add(104, base | {"seq_name": "sub3_lamp_104"}, "object")
    add(105, base | {"seq_name": f"sub3_{obj}_105",
                     "obj_scale": base["obj_scale"] * np.linspace(1.0, 1.1, n, dtype=np.float32)}, "obj_scale")
    add(106, base | {"seq_name": f"sub3_{obj}_106", "obj_scale": base["obj_scale"] * np.float32(1.1)}, "obj_scale")
    add(107, base | {"seq_name": f"sub3_{obj}_107", "obj_rot": base["obj_rot"] * 2}, "obj_rot")
    add(108, base | {"seq_name": f"sub3_{obj}_108"}, "file", file=f"sub3_{obj}_108.json")
    (root / "omomo_text_anno_json_data" / f"sub3_{obj}_108.json").write_text('{"sub3_')
    joblib.dump(data, root / TRAIN)
    broken = root / "broken_diffusion_manip_seq_joints24.p"
    shutil.copy(root / TRAIN, broken)
    broken.write_bytes(broken.read_bytes()[: broken.stat().st_size // 3])
    cases[broken.name] = (broken.name, "file")
    evil = root / "evil_diffusion_manip_seq_joints24.p"
    joblib.dump({0: {"seq_name": _Payload(pwned)}}, evil)
    cases[evil.name] = (evil.name, "pickle")
    return root, cases


def test_bad_input_is_named_and_skipped(release, run_ingest, tmp_path):
    pwned = tmp_path / "pwned"
    root, cases = _broken_release(release, tmp_path, pwned)
    run = run_ingest("omomo", root, on_error="skip")
    assert run.exit_code == 0, run.output
    rejects = {r["item"]: r for r in run.reader().rejects().to_pylist()}
    for item, (file, field) in cases.items():
        row = rejects[item]
        print(f"[omomo] rejected {item}: {row['reason']}")
        assert file in row["file"] and row["field"] == field, row
        assert file in row["reason"] and f"'{field}'" in row["reason"] and "expected" in row["reason"]
    manifest = run.reader().manifest()
    assert manifest.n_input == manifest.n_sequences + manifest.n_rejected
    assert manifest.n_rejected == len(cases)
    assert sorted(run.reader().seq_ids) == sorted(f"omomo/{name}" for name in release[2])
    assert not pwned.exists()


def test_bad_input_fails_the_stage_with_its_message(release, run_ingest, tmp_path):
    root = shutil.copytree(release[0], tmp_path / "omomo")
    data = load_pickle(root / TRAIN)
    key = min(data)
    data[key]["pose_body"] = data[key]["pose_body"][:, :60]
    joblib.dump(data, root / TRAIN)
    run = run_ingest("omomo", root, on_error="fail")
    assert run.exit_code == 1
    message = " ".join(run.output.split())
    assert f"{TRAIN}#{key}: field 'pose_body': expected shape (" in message and "63), found" in message


def test_malicious_pickle_is_refused_and_never_runs(body_models, tmp_path):
    pwned = tmp_path / "pwned"
    joblib.dump({0: {"seq_name": _Payload(pwned)}}, tmp_path / TRAIN)
    assert ADAPTER.items(tmp_path) == [TRAIN]  # unreadable: one item, rejected when read
    with pytest.raises(SourceError) as err:
        ADAPTER.read(tmp_path, TRAIN, body_models)
    assert err.value.field == "pickle" and "system" in str(err.value)
    assert not pwned.exists()


def test_text_is_read_from_the_annotation_json(release, body_models, tmp_path):
    root = shutil.copytree(release[0], tmp_path / "omomo")
    item = ADAPTER.items(root)[0]
    (seq,) = ADAPTER.read(root, item, body_models)
    (root / "omomo_text_anno_json_data" / f"{seq.name}.json").write_text(
        json.dumps({seq.name: ["first sentence.", " second sentence. "]}))
    assert ADAPTER.read(root, item, body_models)[0].text == ["first sentence.", "second sentence."]
    (root / "omomo_text_anno_json_data" / f"{seq.name}.json").unlink()
    assert ADAPTER.read(root, item, body_models)[0].text == []
