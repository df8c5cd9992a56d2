"""OMOMO adapter: the SYNTHETIC release matches its clips' truth (z-up, scaled templates,
two-part objects); sequences laid out as the official loader reads them, with a scale that
varies per frame and per sequence, pose as it poses them after ingest and align; text is
kept; bad input is named and rejected item by item.

Fixtures ``body_models``, ``run_ingest`` and the truth helpers come from this folder's conftest.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import joblib
import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.body.forward import rest_pelvis
from pipeline.io.safe_pickle import load_pickle
from pipeline.motion.world import frame_object_vertices
from pipeline.sources.base import SourceError
from pipeline.sources.common import Z_UP_TO_Y_UP
from pipeline.sources.omomo import ADAPTER, OMOMOAdapter
from pipeline.store import StageReader
from pipeline.synth.native import write_source
from pipeline.synth.objects import object_mesh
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

FPS = 30.0
TRAIN = "train_diffusion_manip_seq_joints24.p"


@pytest.fixture(scope="module")
def release(body_models_root, tmp_path_factory):
    """The SYNTHETIC OMOMO release of the motion library's clips, shared with the writer tests
    (read-only; tests/native_release.py): (root, clips, written, meshes)."""
    r = library_release("omomo", body_models_root, tmp_path_factory)
    return r.root, r.clips, r.written_by_name(), r.objects


@pytest.fixture(scope="module")
def two_part_release(tmp_path_factory, body_models_root, release):
    """One fixture clip's motion carrying the two-part mop."""
    clip = dataclasses.replace(next(iter(release[1].values())), name="mop-clip", object_name="mop")
    meshes = {"mop": object_mesh("omomo", "mop")}
    root = tmp_path_factory.mktemp("omomo-mop") / "omomo"
    written = write_source("omomo", [clip], meshes, body_models_root, root)
    return root, {clip.name: clip}, {w.native_name: w for w in written}, meshes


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
        ours = adapter_vertices(seq, ADAPTER.world_to_yup, models, templates[seq.object].vertices)
        mesh = np.asarray(meshes[clip.object_name].vertices)
        flat = np.zeros((len(w.frames), 15, 3))  # OMOMO carries no hand pose: the truth is the flat hand
        truth = truth_vertices(clip, w.frames, models, mesh, (flat, flat))
        # a two-part object's template is not the truth mesh's vertices: nearest-vertex errors
        fit = fit_rigid(ours, truth, yaw_only=True, nearest=len(mesh) != len(templates[seq.object].vertices))
        report("omomo", item=item, sequence=seq.name, frames=seq.n_frames, fit=str(fit),
               template_scale=f"{seq.extra['template_scale']:.4f}")
        body_err, obj_err = fit.body_error_m, fit.object_error_m
        worst = max(worst, body_err, obj_err)
    report("omomo", sequences=len(items), max_vertex_error_mm=f"{worst * 1e3:.4f}")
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
    root = copy_tree(two_part_release[0], tmp_path / "omomo")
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


def test_template_holds_the_reference_scale(release):
    root = release[0]
    for tpl in ADAPTER.objects(root).values():
        np.testing.assert_allclose(tpl.vertices.mean(0), 0.0, atol=1e-9)
    scales = [s["obj_scale"][0] for f in root.glob("*.p") for s in load_pickle(f).values()]
    assert all(abs(s - 1.0) > 1e-3 for s in scales)  # the fixture's scales are not 1: folding shows


def test_world_is_z_up():
    np.testing.assert_array_equal(ADAPTER.world_to_yup, [[1, 0, 0], [0, 0, 1], [0, -1, 0]])


# ------------------------------------------------------------------ the official loader's scale


def _official_release(root: Path, models: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Two sequences of one object written here as the release lays them out (not by the
    fixture writer): a joblib dump ``{int: seq}`` with ``obj_scale`` (T,) varying within a
    sequence (1.00 -> 1.08) and between them (0.95), ``obj_rot`` (T,3,3), ``obj_trans`` (T,3,1),
    and the raw, uncentred mesh ``captured_objects/box_cleaned_simplified.obj``. Returns per
    seq_name the official loader's object vertices (``apply_transformation_to_obj_geometry``:
    ``obj_scale[t] * obj_rot[t] @ v + obj_trans[t]``, z-up) and the frames' scales."""
    rng = np.random.default_rng(5)
    box = trimesh.creation.box(extents=(0.6, 0.4, 0.3))
    box.apply_translation((0.7, -0.3, 0.5))  # the raw mesh is not centred
    (root / "captured_objects").mkdir(parents=True)
    box.export(root / "captured_objects" / "box_cleaned_simplified.obj")
    raw = np.asarray(box.vertices)
    model = layer(models, "smplx", "male")
    expected, data = {}, {}
    for key, (name, scales) in enumerate({"sub2_box_001": np.linspace(1.0, 1.08, 40),
                                          "sub2_box_002": np.full(30, 0.95)}.items()):
        n = len(scales)
        t = np.linspace(0, 1, n)[:, None]
        betas = np.zeros((1, 16))
        betas[0, :10] = rng.normal(0, 0.5, 10)
        rot = Rotation.from_rotvec(np.c_[0.3 * t, 0.2 * np.sin(3 * t), 1.5 * t]).as_matrix()
        trans = np.c_[0.2 * t, 0.1 + 0.05 * t, 0.9 + 0.02 * np.sin(5 * t)]
        pelvis = rest_pelvis(model, betas[0])
        data[key] = {
            "seq_name": name, "gender": "male", "betas": betas.astype(np.float32),
            "trans": (np.c_[0.1 * t, -0.6 + 0.1 * t, 0.95 + 0 * t]).astype(np.float32),
            "root_orient": np.tile([np.pi / 2, 0.0, 0.0], (n, 1)).astype(np.float32),  # standing in z-up
            "pose_body": rng.normal(0, 0.1, (n, 63)).astype(np.float32),
            "rest_offsets": np.zeros((24, 3), np.float32), "trans2joint": (-pelvis).astype(np.float32),
            "obj_trans": trans[:, :, None].astype(np.float32), "obj_rot": rot.astype(np.float32),
            "obj_scale": scales.astype(np.float32), "obj_com_pos": trans.astype(np.float32),
        }
        seq = data[key]
        # the official loader, in float32 as it reads the release
        v = torch.from_numpy(raw).float()[None].repeat(n, 1, 1)
        posed = torch.from_numpy(seq["obj_scale"])[:, None, None] * torch.from_numpy(seq["obj_rot"]).bmm(
            v.transpose(1, 2)) + torch.from_numpy(seq["obj_trans"])
        expected[name] = (posed.transpose(1, 2).double().numpy(), seq["obj_scale"].astype(np.float64))
    joblib.dump(data, root / TRAIN)
    (root / "SYNTHETIC.md").write_text("SYNTHETIC - an OMOMO layout written by tests/sources/test_omomo.py\n")
    return expected


def test_official_scale_per_frame_after_ingest_and_align(tmp_path, body_models_root, run_stages):
    """Object vertices after ingest and align are the official loader's ``s_t R_t v + t_t`` in
    every frame (within 1 mm), in the y-up world and up to align's vertical ground shift;
    neither the scale that varies within a sequence nor the one that differs between
    sequences of the object is rejected. Guards the old rule (one scale per template, a
    changing one rejected): posing without ``object/scale`` misses by centimetres."""
    root = tmp_path / "omomo"
    expected = _official_release(root, body_models_root)
    data = run_stages("omomo", root)
    ingested = StageReader(data / "ingest" / "omomo")
    assert sorted(ingested.seq_ids) == ["omomo/sub2_box_001", "omomo/sub2_box_002"]
    assert ingested.manifest().n_rejected == 0
    spreads = {sid: ingested.row(sid)["object_scale_spread"] for sid in ingested.seq_ids}
    assert all(spread > 0.02 for spread in spreads.values()), spreads
    aligned = StageReader(data / "align" / "omomo")
    template = aligned.objects()["box"]["vertices"].astype(np.float64)
    reference = np.median([np.median(scales) for _, scales in expected.values()])
    worst = worst_unscaled = 0.0
    for clip_id in aligned.seq_ids:
        row, frames = aligned.row(clip_id), aligned.frames(clip_id)
        want, scales = expected[row["sequence"].split("/", 1)[1]]
        rows = slice(row["clip_start"], row["clip_stop"])
        want = want[rows] @ Z_UP_TO_Y_UP.T + [0.0, -row["ground_offset"], 0.0]
        # the template holds the object's median scale, object/scale the rest
        np.testing.assert_allclose(frames["object/scale"], scales[rows] / reference, rtol=1e-6)
        got = frame_object_vertices(template, frames)
        worst = max(worst, float(np.linalg.norm(got - want, axis=-1).max()))
        unscaled = frame_object_vertices(template, {k: v for k, v in frames.items() if k != "object/scale"})
        worst_unscaled = max(worst_unscaled, float(np.linalg.norm(unscaled - want, axis=-1).max()))
    print(f"[omomo] official scale per frame: {len(aligned.seq_ids)} clips, object {worst * 1e3:.4f} mm "
          f"(without object/scale {worst_unscaled * 1e3:.1f} mm), scale spread {spreads}")
    assert worst < TOLERANCE_M and worst_unscaled > 0.01


# ------------------------------------------------------------------ bad input


def _broken_release(release, tmp_path: Path, pwned: Path) -> tuple[Path, dict[str, tuple[str, str]]]:
    """A copy of the release with broken sequences added to the train file and two broken
    files: item -> (file part, field)."""
    root = copy_tree(release[0], tmp_path / "omomo")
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
    zero = base["obj_scale"].copy()
    zero[4] = 0.0
    add(105, base | {"seq_name": f"sub3_{obj}_105", "obj_scale": zero}, "obj_scale")
    add(106, base | {"seq_name": f"sub3_{obj}_106", "obj_scale": base["obj_scale"][:-1]}, "obj_scale")
    add(107, base | {"seq_name": f"sub3_{obj}_107", "obj_rot": base["obj_rot"] * 2}, "obj_rot")
    add(108, base | {"seq_name": f"sub3_{obj}_108"}, "file", file=f"sub3_{obj}_108.json")
    (root / "omomo_text_anno_json_data" / f"sub3_{obj}_108.json").write_text('{"sub3_')
    joblib.dump(data, root / TRAIN)
    broken = root / "broken_diffusion_manip_seq_joints24.p"
    shutil.copy(root / TRAIN, broken)
    broken.write_bytes(broken.read_bytes()[: broken.stat().st_size // 3])
    cases[broken.name] = (broken.name, "file")
    evil = root / "evil_diffusion_manip_seq_joints24.p"
    joblib.dump({0: {"seq_name": Payload(pwned)}}, evil)
    cases[evil.name] = (evil.name, "pickle")
    return root, cases


def test_bad_input_is_named_and_skipped(release, run_ingest, tmp_path):
    pwned = tmp_path / "pwned"
    root, cases = _broken_release(release, tmp_path, pwned)
    run = run_ingest("omomo", root, on_error="skip")
    assert run.exit_code == 0, run.output
    assert_rejected(run, cases)
    assert sorted(run.reader().seq_ids) == sorted(f"omomo/{name}" for name in release[2])
    assert not pwned.exists()


def test_bad_input_fails_the_stage_with_its_message(release, run_ingest, tmp_path):
    root = copy_tree(release[0], tmp_path / "omomo")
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
    joblib.dump({0: {"seq_name": Payload(pwned)}}, tmp_path / TRAIN)
    assert ADAPTER.items(tmp_path) == [TRAIN]  # unreadable: one item, rejected when read
    with pytest.raises(SourceError) as err:
        ADAPTER.read(tmp_path, TRAIN, body_models)
    assert err.value.field == "pickle" and "system" in str(err.value)
    assert not pwned.exists()


def test_text_is_read_from_the_annotation_json(release, body_models, tmp_path):
    root = copy_tree(release[0], tmp_path / "omomo")
    item = ADAPTER.items(root)[0]
    (seq,) = ADAPTER.read(root, item, body_models)
    (root / "omomo_text_anno_json_data" / f"{seq.name}.json").write_text(
        json.dumps({seq.name: ["first sentence.", " second sentence. "]}))
    assert ADAPTER.read(root, item, body_models)[0].text == ["first sentence.", "second sentence."]
    (root / "omomo_text_anno_json_data" / f"{seq.name}.json").unlink()
    assert ADAPTER.read(root, item, body_models)[0].text == []
