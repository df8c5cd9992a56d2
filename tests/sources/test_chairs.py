"""CHAIRS adapter: the SYNTHETIC release read back matches the truth; a release laid out as
the official CHAIRS code reads it takes its times from the image names and its world from
``metas.json``; bad input is named."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import smplx
import torch
import trimesh
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices
from pipeline.motion.world import object_vertices
from pipeline.sources import get_adapter
from pipeline.sources.base import SourceError
from pipeline.sources.chairs import PARTS, ChairsAdapter, read_npy
from pipeline.sources.ingest import fixture_options
from pipeline.store import StageReader
from pipeline.synth.native.chairs import READING_OPTIONS
from tests.sources.conftest import (
    CHAIRS_GENDER,
    TOLERANCE_M,
    Payload,
    adapter_vertices,
    assert_source_error,
    check_counts,
    compare_with_truth,
    copy_tree,
    fit_rigid,
    report,
    stage_rejects,
    truncate,
    truth_vertices,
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
        assert seq.extra["part_deviation_m"] < 1e-5 and seq.extra["frame_step"] == 3
        np.testing.assert_allclose(seq.frame_times, np.arange(seq.n_frames) / 10.0, atol=1e-12)
        assert seq.extra["levelled"] and seq.extra["metas"].endswith("metas.json")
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


def test_metas_world_levels_the_fixture(fixture, body_models, body_models_root):
    """With the per-view matrices of metas.json the fixture comes out upright: a turn about
    the vertical (and a shift) is all that is left between it and the truth."""
    objects = ADAPTER.objects(fixture.root)
    for item in ADAPTER.items(fixture.root):
        (seq,) = ADAPTER.read(fixture.root, item, body_models)
        clip, written = fixture.clip_of(item)
        ours = adapter_vertices(seq, np.asarray(seq.extra["world_to_yup"]), body_models_root,
                                objects[seq.object].vertices)
        truth = truth_vertices(clip, written.frames, body_models_root, fixture.templates[clip.object_name],
                               _adapter_hands(clip, written, seq))
        fit = fit_rigid(ours, truth, yaw_only=True)
        report(SOURCE, item=item, metas_fit=str(fit))
        assert fit.body_error_m < TOLERANCE_M and fit.object_error_m < TOLERANCE_M, (item, fit)


def test_fixture_declares_its_conventions(fixture, run_ingest):
    """The fixture's neutral bodies and flat hands live in its root (SYNTHETIC_OPTIONS.json),
    which ingest applies; params override it, and a real build keeps the real defaults."""
    assert fixture_options(fixture.root) == READING_OPTIONS
    run = run_ingest(SOURCE, fixture.root)
    assert run.exit_code == 0 and "SYNTHETIC_OPTIONS.json" in run.output, run.output
    reader = run.reader()
    assert {reader.row(s)["gender"] for s in reader.seq_ids} == {"neutral"}
    assert not any(reader.frames(s, ["body/left_hand_pose"])["body/left_hand_pose"].any() for s in reader.seq_ids)
    assert {reader.row(s)["levelled"] for s in reader.seq_ids} == {True}
    override = run_ingest(SOURCE, fixture.root, options={"flat_hand_mean": False})
    first = override.reader().seq_ids[0]
    assert override.reader().frames(first, ["body/left_hand_pose"])["body/left_hand_pose"].any()


def test_defaults_and_up_option():
    assert ChairsAdapter().options.gender == "male"  # the official CHAIRS loaders' model
    assert ChairsAdapter().options.flat_hand_mean is False and ChairsAdapter().options.video_fps == 30.0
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


# ------------------------------------------------------------------------ a release as CHAIRS lays it out

SEQ, VIEW = "0007", "2"
FRAMES = np.r_[0:36:3, 42:60:3]  # a row every third 30 fps video frame; rows 36 and 39 missing
CAMERA_TO_WORLD = np.eye(4)
CAMERA_TO_WORLD[:3, :3] = Rotation.from_euler("xyz", [0.2, 2.4, -0.15]).as_matrix()  # tilted, turned
CAMERA_TO_WORLD[:3, 3] = [0.4, 1.3, -2.0]


def _official_release(root: Path, models: Path) -> tuple[np.ndarray, np.ndarray]:
    """A CHAIRS release written here from the official code's conventions (not the fixture
    writer): per-image arrays in AHOI_Data/DATA_FOLDER, a two-part chair in object_info.npy
    (padded homogeneous part vertices about their ``init_shift``), rigid per-part rows (the
    root pose moved to each part origin), and ``metas.json`` with the view's camera-to-world
    matrix. Returns the world vertices (T,V,3) of body and chair the official way: SMPL-X male,
    smplx's default mean hands (``visualize.py``), parts by
    ``[R(orient) | joint0] @ R_y(pi) @ [Euler(root_rot) | root_loc] @ [I | init_shift]``, then
    the metas matrix."""
    rng = np.random.default_rng(3)
    n = len(FRAMES)
    t = np.linspace(0.0, 1.0, n)[:, None]
    betas = rng.normal(0, 0.8, (1, 10)).repeat(n, 0)
    to_cam = CAMERA_TO_WORLD[:3, :3].T
    orient = (Rotation.from_matrix(to_cam) * Rotation.from_euler("y", 1.2 * t)
              * Rotation.from_rotvec(rng.normal(0, 0.05, (n, 3)))).as_rotvec()  # upright in the world
    pose = 0.2 * np.sin(2 * np.pi * t + rng.uniform(0, 6, 63))
    transl = np.array([0.0, 0.5, 3.0]) + 0.2 * t
    root_rot = np.array([0.1, 0.3, -0.2]) + 0.1 * np.sin(3 * t)
    root_loc = np.array([0.0, -0.4, 0.3]) + 0.02 * t
    parts = {"seat": trimesh.creation.box(extents=(0.45, 0.06, 0.45)),
             "back": trimesh.creation.box(extents=(0.45, 0.5, 0.05))}
    parts["back"].apply_translation((0.0, 0.28, -0.2))
    vmax, fmax = max(len(m.vertices) for m in parts.values()), max(len(m.faces) for m in parts.values())
    info = {"object_ids": np.array([24]), "vertices": np.zeros((1, 7, vmax, 4), np.float32),
            "faces": np.zeros((1, 7, fmax, 3), np.int64), "vertex_len": np.zeros((1, 7), np.int64),
            "face_len": np.zeros((1, 7), np.int64), "init_shift": np.zeros((1, 7, 3))}
    part_rot, part_loc = np.full((n, 7, 3), np.nan), np.full((n, 7, 3), np.nan)
    euler = Rotation.from_euler("xyz", root_rot).as_matrix()
    for name, mesh in parts.items():
        p = PARTS.index(name)
        shift = mesh.vertices.mean(0)
        info["init_shift"][0, p] = shift
        info["vertices"][0, p, : len(mesh.vertices)] = np.c_[mesh.vertices - shift, np.ones(len(mesh.vertices))]
        info["faces"][0, p, : len(mesh.faces)] = mesh.faces
        info["vertex_len"][0, p], info["face_len"][0, p] = len(mesh.vertices), len(mesh.faces)
        part_rot[:, p], part_loc[:, p] = root_rot, root_loc + euler @ shift
    folder = root / DATA
    folder.mkdir(parents=True)
    arrays = {"human_pose": pose, "human_betas": betas, "human_orient": orient, "human_transl": transl,
              "object_id": np.full(n, 24), "object_root_rotation": root_rot, "object_root_location": root_loc,
              "object_rotation": part_rot, "object_location": part_loc,
              "img_name": np.array([f"{SEQ}/{VIEW}/rgb_{SEQ}_{VIEW}_{f:04d}.jpg" for f in FRAMES])}
    for name, value in arrays.items():
        np.save(folder / f"{name}.npy", value.astype(np.float32) if value.dtype.kind == "f" else value)
    holder = np.empty((), dtype=object)
    holder[()] = info
    (root / INFO).parent.mkdir(parents=True)
    np.save(root / INFO, holder, allow_pickle=True)
    (root / INFO).with_name("metas.json").write_text(json.dumps({SEQ: {VIEW: CAMERA_TO_WORLD.tolist()}}))
    (root / "SYNTHETIC.md").write_text("SYNTHETIC - a CHAIRS layout written by tests/sources/test_chairs.py\n")

    model = smplx.create(str(models), model_type="smplx", gender="male", num_betas=10, use_pca=False,
                         ext="npz", dtype=torch.float64, batch_size=n)  # flat_hand_mean=False: smplx's default
    f64 = partial(torch.as_tensor, dtype=torch.float64)
    a = {k: np.load(folder / f"{k}.npy").astype(np.float64) for k in arrays if k not in ("img_name", "object_id")}
    with torch.no_grad():
        out = model(betas=f64(a["human_betas"]), global_orient=f64(a["human_orient"]), body_pose=f64(a["human_pose"]),
                    transl=f64(a["human_transl"]))
    pelvis = np.tile(np.eye(4), (n, 1, 1))
    pelvis[:, :3, :3] = Rotation.from_rotvec(a["human_orient"]).as_matrix()
    pelvis[:, :3, 3] = out.joints[:, 0].numpy()
    turn = np.diag([-1.0, 1.0, -1.0, 1.0])  # create_mat([0, pi, 0], 0, 'xyz')
    chair = []
    for name in sorted(parts, key=PARTS.index):  # the template's part order
        p = PARTS.index(name)
        m = np.tile(np.eye(4), (n, 1, 1))
        m[:, :3, :3] = Rotation.from_euler("xyz", a["object_root_rotation"]).as_matrix()
        m[:, :3, 3] = a["object_root_location"]
        shift = np.eye(4)
        shift[:3, 3] = info["init_shift"][0, p]
        verts = info["vertices"][0, p, : info["vertex_len"][0, p]].astype(np.float64)
        chair.append(np.einsum("tij,vj->tvi", pelvis @ turn @ m @ shift, verts)[..., :3])

    def world(v):
        return v @ CAMERA_TO_WORLD[:3, :3].T + CAMERA_TO_WORLD[:3, 3]

    return world(out.vertices.numpy()), world(np.concatenate(chair, axis=1))


def test_official_layout_times_and_world_from_metas(tmp_path, body_models_root, run_stages):
    """Times come from the image frame numbers at 30 fps (the missing row stays a gap), and
    the world from metas.json: after align the body and chair are the official world
    vertices up to a shift (no turn, no estimated tilt), within 1 mm in every native frame."""
    root = tmp_path / "chairs"
    body_world, chair_world = _official_release(root, body_models_root)
    data = run_stages(SOURCE, root, align={"tilt_correction": [SOURCE]})
    ingested = StageReader(data / "ingest" / SOURCE)
    (sid,) = ingested.seq_ids
    row = ingested.row(sid)
    assert row["levelled"] and row["gender"] == "male" and row["fps"] == 10.0
    assert row["time_origin"] == 0.0
    np.testing.assert_allclose(ingested.frames(sid, ["time"])["time"], (FRAMES - FRAMES[0]) / 30.0, atol=1e-6)
    np.testing.assert_allclose(np.reshape(row["world_to_yup"], (3, 3)), CAMERA_TO_WORLD[:3, :3], atol=1e-9)

    aligned = StageReader(data / "align" / SOURCE)
    layer = smplx.create(str(body_models_root), model_type="smplx", gender="male", num_betas=10, use_pca=False,
                         flat_hand_mean=True, ext="npz", dtype=torch.float64)
    template = aligned.objects()["24"]["vertices"].astype(np.float64)
    worst, checked = 0.0, 0
    for clip_id in aligned.seq_ids:
        clip = aligned.row(clip_id)
        assert clip["tilt_deg"] == 0.0 and not clip["ground_setup"], clip  # metas, not the tilt fit
        frames = aligned.frames(clip_id)
        start = clip["clip_start"]
        # a native row lies where 30 fps time is a frame number / 30
        native = {round(f - FRAMES[0]): i for i, f in enumerate(FRAMES)}
        keep = [(k, native[start + k]) for k in range(clip["n_frames"]) if start + k in native]
        idx = np.array([k for k, _ in keep])
        rows = np.array([i for _, i in keep])
        body = body_vertices(layer, {k: v[idx] for k, v in frames.items()}, aligned.static(clip_id, "betas")[:10])
        chair = object_vertices(template, frames["object/rotation"][idx], frames["object/translation"][idx])
        shift = (body_world[rows] - body).reshape(-1, 3).mean(0)  # align's ground offset and metas' shift
        worst = max(worst, np.abs(body + shift - body_world[rows]).max(),
                    np.abs(chair + shift - chair_world[rows]).max())
        checked += len(rows)
    report(SOURCE, official_layout_frames=checked, max_error_mm=f"{worst * 1e3:.4f}")
    assert checked == len(FRAMES) and worst < TOLERANCE_M


def test_official_layout_without_metas_is_left_to_the_tilt_fit(tmp_path, body_models_root, body_models):
    root = tmp_path / "chairs"
    _official_release(root, body_models_root)
    (root / INFO).with_name("metas.json").unlink()
    (seq,) = ChairsAdapter().read(root, ChairsAdapter().items(root)[0], body_models)
    assert "levelled" not in seq.extra and "world_to_yup" not in seq.extra and seq.extra["metas"].startswith("absent")


@pytest.mark.parametrize("entry, found", [([[1, 0], [0, 1]], "list"), ((2.0 * np.eye(4)).tolist(), "det")])
def test_bad_metas_entry_is_named(tmp_path, body_models_root, body_models, entry, found):
    root = tmp_path / "chairs"
    _official_release(root, body_models_root)
    (root / INFO).with_name("metas.json").write_text(json.dumps({SEQ: {VIEW: entry}}))
    with pytest.raises(SourceError) as err:
        ChairsAdapter().read(root, ChairsAdapter().items(root)[0], body_models)
    assert_source_error(err, "metas.json", f"{SEQ}/{VIEW}")
    assert found in str(err.value)


def test_metas_in_the_wrong_direction_is_refused(tmp_path, body_models_root, body_models):
    """A world matrix read the wrong way round leaves the body lying: refused, naming the entry."""
    root = tmp_path / "chairs"
    _official_release(root, body_models_root)
    adapter = ChairsAdapter.with_options({"metas_up": "+z"})
    with pytest.raises(SourceError) as err:
        adapter.read(root, adapter.items(root)[0], body_models)
    assert_source_error(err, "metas.json", f"{SEQ}/{VIEW}")
    assert "leans" in str(err.value)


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
    # every item rejected: the stage commits nothing and says why, naming the file
    assert run.exit_code == 1 and f"{len(items)} rejected" in run.output and file in run.output, run.output
    assert not run.out.exists()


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
