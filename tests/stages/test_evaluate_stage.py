"""`interact evaluate` in process on a SYNTHETIC release (tests/bench/evaluator/clips.py:
random-walk clips). The Sentence-BERT of the text metrics is swapped for a bag-of-words
stand-in (tests/text/fakes.py): the model is not under test and would add seconds."""

from __future__ import annotations

import json

import numpy as np
import pytest

import stages.evaluate
from pipeline.bench.evaluator.model import SENTENCE_DIM, TINY
from pipeline.bench.evaluator.run import fit_evaluator, save_checkpoint
from pipeline.bench.scoring.predictions import write_predictions
from pipeline.bench.scoring.score import ground_truth_predictions
from tests.bench.data.factories import build_release
from tests.bench.evaluator.clips import CLIPS, NO_TEST
from tests.stages.conftest import REPO, interact
from tests.text.fakes import BagOfWordsEncoder


@pytest.fixture(autouse=True)
def quick(monkeypatch, one_torch_thread):
    monkeypatch.setattr(stages.evaluate, "sentence_embedder", lambda: BagOfWordsEncoder(SENTENCE_DIM))


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    return build_release(tmp_path_factory.mktemp("evaluate-stage"), CLIPS) / "InterAct"


def run(release, task, *extra):
    return interact("evaluate", "--task", task, "--release", str(release), *extra, cwd=REPO)


def test_the_ground_truth_row_is_written_as_json(release, tmp_path):
    out = tmp_path / "metrics" / "o2h.json"
    res = run(release, "o2h", "--ground-truth", "--out", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    report = json.loads(out.read_text())
    assert report["task"] == "o2h" and report["predictions"] == "ground truth"
    assert report["metrics"]["MPMPE_m"] == 0.0 and report["metrics"]["contact_F1"] == 1.0
    assert "evaluate o2h" in res.stderr and str(out) in res.stderr


def test_a_predictions_file_is_scored(release, tmp_path):
    gt = ground_truth_predictions("o2h", release)
    human = gt.groups["human"].reshape(*gt.groups["human"].shape[:2], 77, 3) + np.float32([0.0, 0.1, 0.0])
    write_predictions(tmp_path / "o2h.npz", type(gt)(gt.task, gt.seq_id, gt.start,
                                                     {"human": human.reshape(gt.groups["human"].shape)}))
    res = run(release, "o2h", "--predictions", str(tmp_path / "o2h.npz"), "--out", str(tmp_path / "o2h.json"))
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads((tmp_path / "o2h.json").read_text())["metrics"]["MPMPE_m"] == pytest.approx(0.1, rel=1e-5)


def test_text_metrics_with_a_checkpoint(release, tmp_path):
    state, scores, _ = fit_evaluator(release, TINY, 0, 1, 4, BagOfWordsEncoder(SENTENCE_DIM))
    save_checkpoint(tmp_path / "checkpoint.pt", state, scores["config"], scores["inputs"])
    res = run(release, "t2i", "--ground-truth", "--checkpoint", str(tmp_path / "checkpoint.pt"),
              "--out", str(tmp_path / "t2i.json"))
    assert res.returncode == 0, res.stderr[-3000:]
    report = json.loads((tmp_path / "t2i.json").read_text())
    assert report["metrics"]["FID"] == pytest.approx(0.0, abs=1e-6) and "R@3" in report["metrics"]
    assert "Multimodality" in report["not_computed"]


def wrong_shape(release, path):
    gt = ground_truth_predictions("o2h", release)
    write_predictions(path, type(gt)(gt.task, gt.seq_id, gt.start, {"human": gt.groups["human"][:, :-1]}))


def unknown_clip(release, path):
    gt = ground_truth_predictions("o2h", release)
    write_predictions(path, type(gt)(gt.task, ("grab/nowhere", *gt.seq_id[1:]), gt.start, gt.groups))


@pytest.mark.parametrize("make, message", [
    (None, "no predictions file here"),
    (wrong_shape, "field 'human' has dtype float32 shape (5, 119, 231); expected float32 (5, 120, 231)"),
    (unknown_clip, "field 'seq_id' [0] is 'grab/nowhere', not a clip of the o2h test split"),
], ids=["missing", "shape", "unknown clip"])
def test_a_bad_predictions_file_exits_1_naming_file_and_field(release, tmp_path, make, message):
    path = tmp_path / "p.npz"
    if make is not None:
        make(release, path)
    res = run(release, "o2h", "--predictions", str(path), "--out", str(tmp_path / "m.json"))
    assert res.returncode == 1
    flat = " ".join(res.stderr.split())
    assert str(path) in flat and message in flat
    assert not (tmp_path / "m.json").exists()


def test_an_empty_test_split_exits_1_naming_it(tmp_path):
    empty = build_release(tmp_path, NO_TEST) / "InterAct"
    res = run(empty, "t2i", "--ground-truth", "--out", str(tmp_path / "m.json"))
    assert res.returncode == 1
    assert "split 'test'" in res.stderr and "the split is empty" in res.stderr


@pytest.mark.parametrize("extra, message", [
    ((), "give either --predictions FILE or --ground-truth"),
    (("--ground-truth", "--predictions", "p.npz"), "give either --predictions FILE or --ground-truth"),
])
def test_predictions_or_ground_truth_one_of_them(release, tmp_path, extra, message):
    res = run(release, "o2h", *extra, "--out", str(tmp_path / "m.json"))
    assert res.returncode == 1 and message in res.stderr


def test_an_unknown_task_exits_1(release, tmp_path):
    res = run(release, "x2y", "--ground-truth", "--out", str(tmp_path / "m.json"))
    assert res.returncode == 1 and "--task 'x2y'" in res.stderr


def test_a_missing_release_or_checkpoint_exits_1(release, tmp_path):
    res = run(tmp_path / "nowhere", "o2h", "--ground-truth", "--out", str(tmp_path / "m.json"))
    assert res.returncode == 1 and "no release folder here" in res.stderr
    res = run(release, "t2i", "--ground-truth", "--checkpoint", str(tmp_path / "none.pt"),
              "--out", str(tmp_path / "m.json"))
    assert res.returncode == 1 and f"{tmp_path / 'none.pt'}: no checkpoint here" in " ".join(res.stderr.split())


def test_a_checkpoint_for_a_kinematic_task_is_noted_and_not_used(release, tmp_path):
    res = run(release, "o2h", "--ground-truth", "--checkpoint", str(tmp_path / "none.pt"),
              "--out", str(tmp_path / "m.json"))
    assert res.returncode == 0, res.stderr[-3000:]
    assert "--checkpoint is for the text metrics of t2i/a2i; not used" in res.stderr
    assert json.loads((tmp_path / "m.json").read_text())["checkpoint"] is None
