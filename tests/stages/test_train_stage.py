"""`interact train` and `interact sample` in process on a SYNTHETIC release (tests/bench/evaluator/
clips.py: random-walk clips) with a few steps: the metrics file holds the model's and the
baseline's figures, finite; a rerun resumes (same steps: nothing trained; more: continues);
a checkpoint of other settings is replaced; a sample is written and read back. The
Sentence-BERT is swapped for a bag-of-words stand-in (tests/text/fakes.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
import yaml

import stages.sample
import stages.train
from pipeline.bench.evaluator.model import SENTENCE_DIM, TINY
from pipeline.bench.evaluator.run import fit_evaluator, save_checkpoint
from pipeline.bench.scoring.baselines import BASELINES, MAIN_METRICS
from pipeline.bench.scoring.predictions import Layout, read_predictions
from tests.bench.data.factories import build_release
from tests.bench.evaluator.clips import CLIPS
from tests.stages.conftest import REPO, interact
from tests.text.fakes import BagOfWordsEncoder


@pytest.fixture(autouse=True)
def quick(monkeypatch, one_torch_thread):
    for module in (stages.train, stages.sample):
        monkeypatch.setattr(module, "sentence_embedder", lambda: BagOfWordsEncoder(SENTENCE_DIM))


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    return build_release(tmp_path_factory.mktemp("train-stage"), CLIPS) / "InterAct"


@pytest.fixture(scope="module")
def evaluator(release, tmp_path_factory):
    path = tmp_path_factory.mktemp("evaluator") / "checkpoint.pt"
    state, scores, _ = fit_evaluator(release, TINY, 0, 1, 4, BagOfWordsEncoder(SENTENCE_DIM))
    save_checkpoint(path, state, scores["config"], scores["inputs"])
    return path


def run(release, evaluator, root, task, *extra):
    return interact("train", "--task", task, "--release", str(release), "--evaluator", str(evaluator),
                    "--out", str(root / "out"), "--log-dir", str(root / "live"),
                    "--metrics", str(root / "metrics" / f"{task}.json"), "--sample-steps", "4", "--log-every", "1",
                    *extra, cwd=REPO)


def loss_rows(root) -> list[str]:
    return (root / "live" / "plots" / "metrics" / "train" / "loss.tsv").read_text().splitlines()[1:]


def test_t2i_metrics_beside_the_baseline_and_a_rerun_resumes(release, evaluator, tmp_path):
    first = run(release, evaluator, tmp_path, "t2i", "--steps", "2")
    assert first.returncode == 0, first.stderr[-3000:]
    report = json.loads((tmp_path / "metrics" / "t2i.json").read_text())
    assert report["task"] == "t2i" and report["steps"] == 2 and report["seed"] == 0 and report["n_samples"] == 4
    for figures in (report["metrics"], report["baseline"]["metrics"]):
        assert {"FID", "R@1", "R@3", "MPMPE_m", "T_err_m"} <= set(figures)
        assert all(math.isfinite(v) for v in figures.values())
    assert report["baseline"]["name"] == BASELINES["t2i"] == "random train clips"
    assert set(report["main"]) == set(MAIN_METRICS["t2i"]) == {"FID", "R@3"}
    for name, row in report["main"].items():
        assert row["model"] == report["metrics"][name] and row["baseline"] == report["baseline"]["metrics"][name]
        assert row["beats"] == (row["model"] < row["baseline"] if row["better"] == "lower"
                                else row["model"] > row["baseline"])
    assert "train t2i: step 2/2: loss" in first.stderr and "(model vs random train clips)" in first.stderr
    assert len(loss_rows(tmp_path)) == 2
    checkpoint = tmp_path / "out" / "checkpoint.pt"
    written = checkpoint.stat().st_mtime_ns, checkpoint.read_bytes()

    again = run(release, evaluator, tmp_path, "t2i", "--steps", "2")  # same steps: nothing to train
    assert again.returncode == 0, again.stderr[-3000:]
    assert "resuming from step 2" in again.stderr and "0 steps trained after the checkpoint's 2" in again.stderr
    assert (checkpoint.stat().st_mtime_ns, checkpoint.read_bytes()) == written
    assert json.loads((tmp_path / "metrics" / "t2i.json").read_text()) == report  # same samples, same figures
    assert len(loss_rows(tmp_path)) == 2  # the log replayed from the checkpoint

    more = run(release, evaluator, tmp_path, "t2i", "--steps", "3")  # one more step continues
    assert more.returncode == 0, more.stderr[-3000:]
    assert "1 steps trained after the checkpoint's 2" in more.stderr and "step 3/3" in more.stderr
    assert "step 2/3" not in more.stderr  # replayed steps are logged, not printed
    assert torch.load(checkpoint, weights_only=False)["step"] == 3 and len(loss_rows(tmp_path)) == 3
    assert json.loads((tmp_path / "metrics" / "t2i.json").read_text())["steps"] == 3


@pytest.mark.parametrize("task", ["o2h", "h2o", "p2f"])
def test_each_kinematic_task_is_scored_beside_its_baseline(release, evaluator, tmp_path, task):
    res = run(release, evaluator, tmp_path, task, "--steps", "2")
    assert res.returncode == 0, res.stderr[-3000:]
    report = json.loads((tmp_path / "metrics" / f"{task}.json").read_text())
    assert report["baseline"]["name"] == BASELINES[task]
    assert set(report["main"]) == set(MAIN_METRICS[task])
    for row in report["main"].values():
        assert math.isfinite(row["model"]) and math.isfinite(row["baseline"]) and row["model"] > 0
    assert "FID" not in report["metrics"]  # the text metrics are t2i's / a2i's


def test_a_checkpoint_of_other_settings_is_replaced_by_a_fresh_run(release, evaluator, tmp_path):
    assert run(release, evaluator, tmp_path, "p2f", "--steps", "2").returncode == 0
    res = run(release, evaluator, tmp_path, "p2f", "--steps", "2", "--learning-rate", "0.01")
    assert res.returncode == 0, res.stderr[-3000:]
    flat = " ".join(res.stderr.split())
    assert "field 'config.learning_rate' is 0.001; this run has 0.01" in flat and "training afresh" in flat
    assert "2 steps trained" in flat and "after the checkpoint" not in flat
    assert torch.load(tmp_path / "out" / "checkpoint.pt", weights_only=False)["config"]["learning_rate"] == 0.01


def test_sample_writes_one_clip_for_a_text_and_for_a_clip(release, evaluator, tmp_path):
    for task in ("t2i", "o2h"):
        assert run(release, evaluator, tmp_path / task, task, "--steps", "2").returncode == 0
    checkpoint = lambda task: str(tmp_path / task / "out" / "checkpoint.pt")  # noqa: E731
    out = tmp_path / "lifts.npz"
    res = interact("sample", "--task", "t2i", "--text", "A person lifts the ball", "--checkpoint", checkpoint("t2i"),
                   "--release", str(release), "--out", str(out), "--sample-steps", "4", cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    with np.load(out) as data:
        seq_id, start = str(data["seq_id"][0]), int(data["start"][0])
        assert str(data["text"][0]) == "A person lifts the ball"
    assert "ball" in seq_id  # the object the text names
    clip = read_predictions(out, Layout("t2i", 300, {"human": 231, "object": 9}, ((seq_id, start),)))
    assert clip.text == ("A person lifts the ball",) and np.abs(clip.groups["human"]).max() > 0

    res = interact("sample", "--task", "o2h", "--clip", "imhd/s1_bat_1", "--checkpoint", checkpoint("o2h"),
                   "--release", str(release), "--out", str(tmp_path / "bat.npz"), "--sample-steps", "4", cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    clip = read_predictions(tmp_path / "bat.npz", Layout("o2h", 120, {"human": 231}, (("imhd/s1_bat_1", 0),)))
    n = 85  # the clip's frames: zero past them
    assert np.abs(clip.groups["human"][0, :n]).max() > 0 and not clip.groups["human"][0, n:].any()

    res = interact("sample", "--task", "o2h", "--clip", "grab/nowhere", "--checkpoint", checkpoint("o2h"),
                   "--release", str(release), "--out", str(tmp_path / "x.npz"), cwd=REPO)
    assert res.returncode == 1 and "--clip 'grab/nowhere': not a clip of the o2h test split" in res.stderr
    res = interact("sample", "--task", "h2o", "--clip", "imhd/s1_bat_1", "--checkpoint", checkpoint("o2h"),
                   "--release", str(release), "--out", str(tmp_path / "x.npz"), cwd=REPO)
    assert res.returncode == 1 and "field 'task' is 'o2h'; --task is 'h2o'" in " ".join(res.stderr.split())


def test_sample_asks_for_the_task_condition(tmp_path):
    res = interact("sample", "--task", "o2h", "--out", str(tmp_path / "x.npz"), cwd=REPO)
    assert res.returncode == 1 and "task o2h: give --clip" in res.stderr
    res = interact("sample", "--task", "t2i", "--out", str(tmp_path / "x.npz"), cwd=REPO)
    assert res.returncode == 1 and "task t2i: give --text" in res.stderr


def test_a_bad_train_param_exits_2_naming_it(tmp_path):
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    params["train"]["steps"] = 0
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    res = interact("train", "-p", str(path), cwd=REPO)
    assert res.returncode == 2 and "'train.steps' = 0 is not allowed" in res.stderr


def test_missing_release_and_unknown_task_exit_1(evaluator, tmp_path):
    res = run(tmp_path / "nowhere", evaluator, tmp_path, "o2h", "--steps", "2")
    assert res.returncode == 1 and "no release folder here" in res.stderr
    res = run(tmp_path / "nowhere", evaluator, tmp_path, "imitation", "--steps", "2")
    assert res.returncode == 1 and "--task 'imitation'" in res.stderr


def test_each_non_null_param_and_option_overrides_the_preset():
    from pipeline.bench.generate.presets import PAPER, TINY
    from schemas.bench import TrainParams

    assert stages.train.generator_config(TrainParams()) == TINY
    config = stages.train.generator_config(TrainParams(steps=7, latent=96, one_stage=True), steps=9, guidance=1.0)
    assert (config.steps, config.latent, config.one_stage, config.guidance, config.layers) == (9, 96, True, 1.0,
                                                                                                TINY.layers)
    # a step count asked for holds for every task, the preset's per-task ones too (tiny trains p2f longer)
    assert TINY.steps_for("p2f") != TINY.steps
    assert {t: config.steps_for(t) for t in ("t2i", "o2h", "h2o", "p2f")} == dict.fromkeys(("t2i", "o2h", "h2o", "p2f"), 9)
    assert stages.train.generator_config(TrainParams()).steps_for("p2f") == TINY.steps_for("p2f")
    assert stages.train.generator_config(TrainParams(), preset="paper") == PAPER
    with pytest.raises(ValueError, match="latent=30 .expected a multiple of heads=4"):
        stages.train.generator_config(TrainParams(latent=30))


def test_the_text_names_the_object_of_the_sample():
    clips = [{"object_name": "mug"}, {"object_name": "boxlarge"}, {"object_name": "smallbox"}]
    assert stages.sample.named_object(clips, "A person lifts the box") == 1  # a word of it in the name
    assert stages.sample.named_object(clips, "A person drinks from the mug, then the box") == 0  # the whole name first
    assert stages.sample.named_object(clips, "A person waves") == 0
