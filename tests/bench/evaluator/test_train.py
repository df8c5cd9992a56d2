"""Training on SYNTHETIC data: per-class frame templates plus noise, one random sentence
embedding per class. The loss falls, held-out retrieval beats chance, the seed fixes the
weights."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.bench.evaluator.model import TINY, Evaluator
from pipeline.bench.evaluator.train import embed, retrieval_scores, train_evaluator
from pipeline.bench.metrics.retrieval import r_precision

CLASSES, L, FEATURES = 8, 16, 12


def synthetic_items(per_class: int, seed: int, noise: float = 1.5):
    """SYNTHETIC items (sentence (384,), frames (L, F), mask (L,)), class by class in turn
    (item i is class i % CLASSES): templates and sentences fixed by seed 0, noise and
    clip lengths by ``seed``."""
    fixed = np.random.default_rng(0)
    templates = fixed.normal(size=(CLASSES, L, FEATURES)).astype(np.float32)
    sentences = fixed.normal(size=(CLASSES, 384)).astype(np.float32)
    rng = np.random.default_rng(seed)
    items = []
    for i in range(per_class * CLASSES):
        c = i % CLASSES
        mask = np.arange(L) < rng.integers(L // 2, L + 1)
        frames = (templates[c] + noise * rng.normal(size=(L, FEATURES)).astype(np.float32)) * mask[:, None]
        items.append((sentences[c], frames.astype(np.float32), mask))
    return items


@pytest.fixture(scope="module")
def trained():
    torch.set_num_threads(1)
    logged = []
    state, history = train_evaluator(synthetic_items(8, seed=1), TINY, seed=0, epochs=15, batch_size=16,
                                     log=lambda epoch, loss: logged.append((epoch, loss)))
    return state, history, logged


def test_the_training_loss_falls(trained):
    _, history, logged = trained
    assert len(history) == 15 and [e for e, _ in logged] == list(range(15))
    assert [x for _, x in logged] == history
    assert history[-1] < 0.5 * history[0]


def test_held_out_retrieval_is_clearly_above_chance(trained):
    state, _, _ = trained
    model = Evaluator(FEATURES, TINY)
    model.load_state_dict(state)
    held_out = synthetic_items(4, seed=2)  # each batch of 8 holds one item per class
    text, interaction = embed(model, held_out)
    scores = retrieval_scores(text, interaction, batch=CLASSES)
    assert scores["R@1"] > 3 / CLASSES  # chance: 1 / 8
    assert scores["R@1"] <= scores["R@2"] <= scores["R@3"]
    # an untrained evaluator stays near chance on the same items
    torch.manual_seed(5)
    untrained = retrieval_scores(*embed(Evaluator(FEATURES, TINY), held_out), batch=CLASSES)
    assert untrained["R@1"] < scores["R@1"]


def test_retrieval_scores_are_the_metrics_r_precision():
    rng = np.random.default_rng(3)
    text, motion = rng.normal(size=(2, 16, 4))
    scores = retrieval_scores(text, motion, batch=4)
    assert list(scores.values()) == pytest.approx(r_precision(text, motion, top_k=3, batch_size=4).tolist())


def test_same_seed_same_weights():
    items = synthetic_items(2, seed=4)
    first, h1 = train_evaluator(items, TINY, seed=7, epochs=2, batch_size=8)
    second, h2 = train_evaluator(items, TINY, seed=7, epochs=2, batch_size=8)
    other, _ = train_evaluator(items, TINY, seed=8, epochs=2, batch_size=8)
    assert h1 == h2
    assert first.keys() == second.keys()
    assert all(torch.equal(first[k], second[k]) for k in first)
    assert not all(torch.equal(first[k], other[k]) for k in first)


def test_no_items_is_refused():
    with pytest.raises(ValueError, match="no items"):
        train_evaluator([], TINY)
