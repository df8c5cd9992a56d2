"""`pipeline.interop.interact_layout`: our release -> the official layout -> our adapter of
that layout (`pipeline.sources.interact_layout`) gives the clips back to 1e-5."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from pipeline.body.forward import body_vertices
from pipeline.body.models import body_layer
from pipeline.interop.interact_layout import OFFICIAL_ACTIONS, caption_lines, write_interact_layout
from pipeline.motion.world import frame_object_vertices
from pipeline.render.scene import POSE_ARRAYS, clip_layer_of
from pipeline.sources.base import BodyModels
from pipeline.sources.interact_layout import layout_adapter
from pipeline.store import StageReader, StageWriter
from tests.interop.conftest import random_pose_frames

# source -> (body model, gender, hand PCA components the official layout keeps, or None)
SOURCES = {"behave": ("smplh", "male", None), "hodome": ("smplh", "neutral", None),
           "chairs": ("smplx", "female", None), "omomo": ("smplx", "male", None),
           "intercap": ("smplx", "female", 12), "grab": ("smplx", "male", 24), "imhd": ("smplh", "neutral", None)}
# native names; IMHD's hold folders (written flat: '/' as '_')
NAMES = {"imhd": "20230825/p7_01_box/01/gt_1_0_7_0"}
SUBJECT = "p7"  # not the names' first token: the export keeps it beside the official keys


def _name(source: str) -> str:
    return NAMES.get(source, "sub1_box_lift_0")
N = 8
TOLERANCE = 1e-5


def _release(folder: Path, body_models_root: Path, scaled: bool = False, off_span: bool = False) -> Path:
    rng = np.random.default_rng(7)
    models = BodyModels(str(body_models_root))
    with StageWriter(folder, "release", "test", synthetic=True) as w:
        for source, (family, gender, k) in SOURCES.items():
            frames = random_pose_frames(N, rng)
            frames["object/scale"][:] = 1.0
            if scaled and source == "behave":
                frames["object/scale"][:] = np.linspace(1.0, 1.2, N)
            if k is not None and not off_span:  # hands the official k PCA components span
                comps_l, _, comps_r, _ = models.hand_pca(family, gender)
                frames["body/left_hand_pose"][:] = (rng.normal(0, 0.5, (N, k)) @ comps_l[:k]).reshape(N, 15, 3)
                frames["body/right_hand_pose"][:] = (rng.normal(0, 0.5, (N, k)) @ comps_r[:k]).reshape(N, 15, 3)
            num_betas = 16 if source in ("hodome", "omomo", "imhd") else 10
            betas = np.zeros(16, np.float32)
            betas[:num_betas] = rng.normal(0.0, 1.0, num_betas)
            row = dict(seq_id=f"{source}/{_name(source)}", source=source, subject=SUBJECT, object="box", gender=gender, body_model=family, fps=30.0,
                       n_frames=N, num_betas=num_betas, text=["a person lifts the box."],
                       text_rephrased=["someone raises the box"], text_simplified=["lift box"], action="Lift")
            w.add_sequence(row, frames, {"betas": betas})
            w.n_input += 1
        box = trimesh.creation.box(extents=(0.3, 0.2, 0.4))
        w.add_object("box", {"vertices": (box.vertices - box.vertices.mean(0)).astype(np.float32),
                             "faces": np.asarray(box.faces, np.int64)})
    return folder


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory, body_models_root):
    base = tmp_path_factory.mktemp("layout")
    release = _release(base / "InterAct-X", body_models_root)
    report = write_interact_layout(release, base / "official", body_models_root)
    return release, base / "official", report


@pytest.mark.parametrize("source", list(SOURCES))
def test_round_trip_reproduces_the_clip(round_trip, body_models_root, source):
    release, official, report = round_trip
    reader = StageReader(release)
    seq_id = f"{source}/{_name(source)}"
    folder = _name(source).replace("/", "_")
    assert not report.refused and not report.betas_dropped
    assert max(report.hand_loss_rad.values()) < 1e-6  # hands in the PCA span: float32 rounding only
    adapter = layout_adapter(source)
    root = official / adapter.dataset
    assert report.written[seq_id] == f"{adapter.dataset}/sequences/{folder}"
    models = BodyModels(str(body_models_root))
    [native] = adapter.read(root, f"sequences/{folder}", models)
    assert (native.name, native.subject) == (_name(source), SUBJECT)
    row = reader.row(seq_id)
    want = {k: np.asarray(v, dtype=np.float64) for k, v in reader.frames(seq_id, POSE_ARRAYS).items()}
    for name in ("body/transl", "body/global_orient", "body/body_pose", "body/left_hand_pose",
                 "body/right_hand_pose"):
        assert np.abs(native.frames[name] - want[name]).max() < TOLERANCE, name
    templates = adapter.objects(root)
    got_obj = frame_object_vertices(templates["box"].vertices, native.frames)
    want_obj = frame_object_vertices(reader.objects()["box"]["vertices"], want)
    assert np.abs(got_obj - want_obj).max() < TOLERANCE
    assert (native.gender, native.body_model, native.object, native.fps) == (row["gender"], row["body_model"],
                                                                            "box", 30.0)
    assert native.text == ["a person lifts the box."] and native.action == "Lift"
    assert native.extra["texts"] == ["a person lifts the box.", "someone raises the box", "lift box"]

    # the body: betas, or (GRAB) the shaped rest mesh as the subject's template
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    want_verts = body_vertices(layer, want, betas)
    if source == "grab":
        template = adapter.subject_templates(root)[SUBJECT]
        ours = body_layer(body_models_root, "smplx", native.gender, num_betas=10, v_template=template,
                          dtype=torch.float64)
        got_verts = body_vertices(ours, native.frames, np.zeros(10))
    else:
        assert np.abs(native.betas - betas[: row["num_betas"]]).max() < TOLERANCE
        got_verts = body_vertices(layer, native.frames, native.betas)
    assert np.abs(got_verts - want_verts).max() < TOLERANCE
    onehot = np.load(root / "sequences" / folder / "action.npy")
    assert OFFICIAL_ACTIONS[int(onehot.argmax())] == "Lift" and onehot.sum() == 1


@pytest.mark.slow
def test_what_the_layout_cannot_hold_is_reported(tmp_path, body_models_root):
    release = _release(tmp_path / "InterAct-X", body_models_root, scaled=True, off_span=True)
    report = write_interact_layout(release, tmp_path / "official", body_models_root)
    assert "object/scale strays" in report.refused[f"behave/{_name('behave')}"]
    assert not (tmp_path / "official" / "behave").exists()
    lossy = {k: v for k, v in report.hand_loss_rad.items() if v > 1e-6}
    assert set(lossy) == {f"intercap/{_name('intercap')}", f"grab/{_name('grab')}"}
    assert min(lossy.values()) > 1e-3


def test_caption_lines_are_official_text_lines():
    text = caption_lines({"text": ["A person lifts the box."], "text_simplified": ["lift box"]})
    assert text == "A person lifts the box.#a/OTHER person/OTHER lifts/OTHER the/OTHER box/OTHER#0.0#0.0\r" \
                   "lift box#lift/OTHER box/OTHER#0.0#0.0"
