"""Sampling a trained generator on the SYNTHETIC release's test splits: the predictions file
it writes is read back by the scoring reader and scored; p2f returns its past frames and a
model that predicts no change continues them from the last one; frames past a clip's end are
zero; a guidance scale of 0 ignores the text, as guidance must."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import torch.utils.data

from pipeline.bench.data import task_dataset
from pipeline.bench.data.representation import Normalisation
from pipeline.bench.generate.conditioning import condition
from pipeline.bench.generate.presets import GeneratorConfig
from pipeline.bench.generate.sample import generate, load_generator, sample_split
from pipeline.bench.generate.train import CHECKPOINT, build_denoiser, sample_layout, train_generator
from pipeline.bench.scoring.predictions import PREDICTED, read_predictions
from pipeline.bench.scoring.score import prediction_layout, score_predictions
from tests.text.fakes import BagOfWordsEncoder

SMALL = GeneratorConfig(latent=32, layers=1, heads=2, ff=64, diffusion_steps=100, sample_steps=4, batch_size=4,
                        steps=3, checkpoint_every=3)


class RandomEncoder:
    """Texts -> (N, dim) SYNTHETIC unit vectors, unrelated to the words: another 'sentence model'."""

    def __init__(self, dim: int, seed: int):
        self.dim, self.seed = dim, seed

    def encode(self, texts):
        out = np.random.default_rng(self.seed).normal(size=(len(texts), self.dim)).astype(np.float32)
        return out / np.linalg.norm(out, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def checkpoints(release, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("generators")
    out = {}
    for task in ("t2i", "o2h", "h2o", "p2f"):
        train_generator(task_dataset(task, release, "train"), SMALL, root / task, embedder=BagOfWordsEncoder(16))
        out[task] = root / task / CHECKPOINT
    return out


@pytest.mark.parametrize("task", ["t2i", "o2h", "h2o", "p2f"])
def test_predictions_are_read_back_by_the_scoring_reader(release, checkpoints, tmp_path, task):
    path = tmp_path / "predictions.npz"
    written = sample_split(checkpoints[task], release, path, embedder=BagOfWordsEncoder(16), batch_size=8)
    layout = prediction_layout(task, release)
    back = read_predictions(path, layout)  # checks fields, shapes, finiteness and every test sample once
    assert back.seq_id == tuple(s for s, _ in layout.samples) and back.start.tolist() == [f for _, f in layout.samples]
    assert set(back.groups) == set(PREDICTED[task])
    for g in PREDICTED[task]:
        np.testing.assert_array_equal(back.groups[g], written.groups[g])
    test = task_dataset(task, release, "test", normalisation=None)
    for i in range(len(test)):
        n = test.samples[i][2]
        for g in PREDICTED[task]:
            assert not back.groups[g][i, n:].any()  # zero past the clip's end
            assert np.abs(back.groups[g][i, :n]).max() > 0
    if task == "t2i":
        assert back.text == tuple(test[i]["text"] for i in range(len(test)))
        assert any(n < test.spec.length for _, _, n in test.samples)  # the zero-padding check above bit
    if task == "p2f":  # the past frames are the truth's, through normalise / denormalise
        for i in range(len(test)):
            truth = test.raw_sample(i)[0]
            for g in PREDICTED[task]:
                np.testing.assert_allclose(back.groups[g][i, :10], truth[g][:10], atol=1e-4)
                assert np.abs(back.groups[g][i, 10:] - truth[g][10:]).max() > 1e-3  # the future is generated
    if task == "o2h":
        scores = score_predictions(task, release, back)
        assert np.isfinite(scores["metrics"]["MPMPE_m"]) and scores["metrics"]["MPMPE_m"] > 0
        assert scores["n_samples"] == len(layout.samples)


def test_guidance_zero_ignores_the_text_and_a_seed_fixes_the_samples(release, checkpoints):
    model, run = load_generator(checkpoints["t2i"])
    test = task_dataset("t2i", release, "test", normalisation=Normalisation.from_dict(run["normalisation"]))
    draw = lambda embedder, **kw: generate(model, run, test, embedder=embedder, **kw).groups["human"]  # noqa: E731
    words, other = BagOfWordsEncoder(16), RandomEncoder(16, seed=3)
    np.testing.assert_allclose(draw(words, guidance=0.0), draw(other, guidance=0.0), atol=1e-5)
    assert np.abs(draw(words, guidance=2.5) - draw(other, guidance=2.5)).max() > 1e-3
    np.testing.assert_array_equal(draw(words, seed=4), draw(words, seed=4))
    assert np.abs(draw(words, seed=4) - draw(words, seed=5)).max() > 1e-3


def test_a_dataset_of_other_statistics_is_refused(release, checkpoints):
    model, run = load_generator(checkpoints["h2o"])
    own = task_dataset("h2o", release, "test", normalisation="train")
    assert own.normalisation.as_dict() == run["normalisation"]  # the train split's, as the checkpoint's
    unnormalised = task_dataset("h2o", release, "test", normalisation=None)
    with pytest.raises(ValueError, match="normalised with the checkpoint's train-split statistics"):
        generate(model, run, unnormalised)
    with pytest.raises(ValueError, match="checkpoint of task 'h2o'; the dataset is task 'o2h'"):
        generate(model, run, task_dataset("o2h", release, "test"))


def test_more_sampling_steps_are_a_setting_not_a_retrain(release, checkpoints):
    model, run = load_generator(checkpoints["p2f"])
    assert run["config"]["sample_steps"] == 4 and "model" not in run
    test = task_dataset("p2f", release, "test", normalisation=Normalisation.from_dict(run["normalisation"]))
    few, more = (generate(model, run, test, sample_steps=k).groups["human"] for k in (4, 20))
    # (3 steps from a zero output layer: the samples differ by little, but they differ)
    assert few.shape == more.shape and np.abs(few[:, 10:] - more[:, 10:]).max() > 1e-6
    with pytest.raises(ValueError, match="n_sample_steps"):
        generate(model, run, test, sample_steps=SMALL.diffusion_steps + 1)


def test_p2f_continues_the_past_from_its_last_frame(release, checkpoints):
    """A model that predicts no change (its output layer zero, as an untrained one is) holds
    every future frame at the last past frame, not at the train split's mean pose: p2f's
    model generates the change since the last seen frame (the future was 0.15 m off at its
    first frame when it generated the frames themselves)."""
    model, run = load_generator(checkpoints["p2f"])
    for p in model.output.parameters():
        p.data.zero_()
    test = task_dataset("p2f", release, "test", normalisation=Normalisation.from_dict(run["normalisation"]))
    predicted = generate(model, run, test)
    for i in range(len(test)):
        truth = test.raw_sample(i)[0]
        for g in PREDICTED["p2f"]:
            np.testing.assert_allclose(predicted.groups[g][i, 10:], np.broadcast_to(truth[g][9], truth[g][10:].shape),
                                       atol=1e-4)


def test_an_untrained_denoiser_predicts_zero(release):
    """The output layer starts at zero: x0 = 0, the train mean (p2f: the last past frame)."""
    dataset = task_dataset("o2h", release, "train")
    layout = sample_layout(dataset, one_stage=False)
    batch = torch.utils.data.default_collate([dataset[0]])
    cond = condition("o2h", batch, layout)
    model = build_denoiser(SMALL, layout, cond.dims(), dataset.spec.length).eval()
    x_t = torch.randn(1, dataset.spec.length, layout.n_features)
    out = model(x_t, torch.tensor([5]), batch["mask"].bool(), cond.text, cond.frames, shape=cond.shape)
    assert not out.any()
