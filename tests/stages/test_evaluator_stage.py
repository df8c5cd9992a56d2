"""`interact evaluator` in process on a SYNTHETIC release (tests/bench/evaluator/clips.py).
The stage's Sentence-BERT is swapped for a bag-of-words stand-in (tests/text/fakes.py): the
model is not under test here and loading it would add seconds per run."""

from __future__ import annotations

import json

import pytest
import torch

import stages.evaluator
from pipeline.bench.evaluator.model import SENTENCE_DIM
from pipeline.bench.evaluator.run import CheckpointError, load_checkpoint
from tests.bench.data.factories import MARKER_SETS, build_release
from tests.bench.evaluator.clips import CLIPS, N_TEST, N_TRAIN, NO_TEST
from tests.stages.conftest import REPO, interact
from tests.text.fakes import BagOfWordsEncoder


@pytest.fixture(autouse=True)
def quick(monkeypatch, one_torch_thread):
    monkeypatch.setattr(stages.evaluator, "sentence_embedder", lambda: BagOfWordsEncoder(SENTENCE_DIM))


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    return build_release(tmp_path_factory.mktemp("evaluator-stage"), CLIPS) / "InterAct"


def run(release, out, *extra):
    return interact("evaluator", "--release", str(release), "--out", str(out), "--log-dir", str(out) + "-live",
                    "--epochs", "2", "--batch-size", "4", *extra, cwd=REPO)


def test_it_writes_a_checkpoint_and_scores_and_the_seed_fixes_both(release, tmp_path):
    first, second = run(release, tmp_path / "a", "--seed", "3"), run(release, tmp_path / "b", "--seed", "3")
    assert first.returncode == 0, first.stderr[-3000:]
    assert second.returncode == 0, second.stderr[-3000:]
    scores = json.loads((tmp_path / "a" / "scores.json").read_text())
    assert 0.0 <= scores["R@1"] <= scores["R@2"] <= scores["R@3"] <= 1.0
    assert scores["chance"] == 1 / N_TEST and scores["n_train"] == N_TRAIN and scores["n_test"] == N_TEST
    assert scores["epochs"] == 2 and scores["seed"] == 3
    assert "evaluator: R@1" in first.stderr and str(tmp_path / "a") in first.stderr
    assert json.loads((tmp_path / "b" / "scores.json").read_text()) == scores
    # the DVCLive log: the test scores as metrics, the loss of each epoch as a plot
    live = json.loads((tmp_path / "a-live" / "metrics.json").read_text())
    assert live["test"] == {k: scores[k] for k in ("R@1", "R@2", "R@3", "chance")}
    assert live["train"]["loss"] == pytest.approx(scores["final_loss"])
    loss = (tmp_path / "a-live" / "plots" / "metrics" / "train" / "loss.tsv").read_text().splitlines()
    assert loss[0].split("\t")[-2:] == ["step", "loss"] and len(loss) == 1 + 2
    assert "evaluator: epoch 2/2: loss" in first.stderr
    a, b = (torch.load(tmp_path / d / "checkpoint.pt", weights_only=True)["state_dict"] for d in "ab")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    model, _ = load_checkpoint(tmp_path / "a" / "checkpoint.pt", {"marker_set": MARKER_SETS, "n_markers": 77})
    assert all(torch.equal(v, a[k]) for k, v in model.state_dict().items())
    real = {"smplh": "smplh", "smplx": "smplx"}
    with pytest.raises(CheckpointError, match=r"checkpoint.pt: marker_set is .*synthetic_smplx.*; expected .*'smplx'"):
        load_checkpoint(tmp_path / "a" / "checkpoint.pt", {"marker_set": real})


def test_an_empty_test_split_exits_1_naming_it(tmp_path):
    empty = build_release(tmp_path, NO_TEST) / "InterAct"
    res = run(empty, tmp_path / "out")
    assert res.returncode == 1
    assert "split 'test'" in res.stderr and "the split is empty" in res.stderr
    assert not (tmp_path / "out").exists()


def test_a_preset_outside_the_params_exits_1(release, tmp_path):
    res = run(release, tmp_path / "out", "--preset", "huge")
    assert res.returncode == 1 and "--preset 'huge': expected tiny or paper" in res.stderr


def test_a_missing_release_exits_1(tmp_path):
    res = run(tmp_path / "nowhere", tmp_path / "out")
    assert res.returncode == 1 and "no release folder here" in res.stderr


def test_the_benchmark_metrics_are_cached_so_that_dvc_exp_show_compares_experiments():
    """metrics/ is kept out of git, so an uncached metrics file there is in no experiment's
    commit and `dvc exp show` shows "!" for it; a cached one is read from the DVC cache."""
    from pipeline.dag.code_deps import pipeline_entries

    stages = pipeline_entries(REPO)
    for name in ("evaluator", "ground-truth"):
        declared = stages[name]["metrics"] + stages[name].get("plots", [])
        assert declared and all(isinstance(m, str) or next(iter(m.values())).get("cache", True) for m in declared), name
