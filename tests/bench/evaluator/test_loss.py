"""Symmetric InfoNCE against hand-computed values; the near-duplicate mask."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pipeline.bench.evaluator.loss import info_nce, near_duplicates, text_interaction_loss

# Interactions the unit axes, texts at cosines (1, 0, 0), (0.6, 0.8, 0), (0, 0, 1) to them:
# logits / 0.1 = 10 * [[1, 0, 0], [0.6, 0.8, 0], [0, 0, 1]].
TEXT = torch.tensor([[1.0, 0.0, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
INTERACTION = torch.eye(3, dtype=torch.float64)
e = math.exp
ROWS = [-10 + math.log(e(10) + 2), -8 + math.log(e(6) + e(8) + 1), -10 + math.log(e(10) + 2)]  # text -> interaction
COLUMNS = [-10 + math.log(e(10) + e(6) + 1), -8 + math.log(e(8) + 2), -10 + math.log(e(10) + 2)]
HAND = (sum(ROWS) / 3 + sum(COLUMNS) / 3) / 2


def test_three_by_three_equals_the_hand_computed_value():
    assert float(info_nce(TEXT, INTERACTION, 0.1)) == pytest.approx(HAND, rel=1e-12)
    assert float(info_nce(3 * TEXT, 0.5 * INTERACTION, 0.1)) == pytest.approx(HAND, rel=1e-12)  # normalised


def test_masking_a_near_duplicate_negative_drops_its_terms_only():
    excluded = torch.zeros(3, 3, dtype=torch.bool)
    excluded[0, 1] = excluded[1, 0] = True  # texts 0 and 1 say the same thing
    # row 0 loses interaction 1 (logit 0), row 1 interaction 0 (logit 6); column 0 loses
    # text 1 (logit 6), column 1 text 0 (logit 0)
    rows = [-10 + math.log(e(10) + 1), -8 + math.log(e(8) + 1), ROWS[2]]
    columns = [-10 + math.log(e(10) + 1), -8 + math.log(e(8) + 1), COLUMNS[2]]
    masked = float(info_nce(TEXT, INTERACTION, 0.1, excluded))
    assert masked == pytest.approx((sum(rows) + sum(columns)) / 6, rel=1e-12)
    assert masked < HAND


def test_the_positive_is_kept_whatever_the_mask_says_on_the_diagonal():
    everything = torch.ones(3, 3, dtype=torch.bool)
    # every negative out: each softmax holds its positive only, the loss is 0
    assert float(info_nce(TEXT, INTERACTION, 0.1, everything)) == pytest.approx(0.0, abs=1e-12)


def test_identical_simplex_embeddings_give_the_minimum():
    # the optimum of InfoNCE on the sphere: text = interaction = a regular simplex (cosine
    # -1/(B-1) between different pairs; Graf et al. 2021), here B = 3 in the plane
    angle = torch.tensor([0.0, 2 * math.pi / 3, 4 * math.pi / 3], dtype=torch.float64)
    simplex = torch.stack([angle.cos(), angle.sin()], dim=1)
    best = float(info_nce(simplex, simplex, 0.1))
    assert best == pytest.approx(math.log(1 + 2 * math.exp(-15)), rel=1e-9)
    generator = torch.Generator().manual_seed(0)
    for _ in range(200):
        text = simplex + 0.3 * torch.randn(3, 2, generator=generator, dtype=torch.float64)
        interaction = simplex + 0.3 * torch.randn(3, 2, generator=generator, dtype=torch.float64)
        assert float(info_nce(text, interaction, 0.1)) > best


def test_symmetric_in_text_and_interaction_without_a_mask():
    generator = torch.Generator().manual_seed(1)
    a, b = torch.randn(2, 5, 8, generator=generator, dtype=torch.float64)
    assert float(info_nce(a, b, 0.1)) == pytest.approx(float(info_nce(b, a, 0.1)), rel=1e-12)
    assert float(info_nce(a, b, 0.1)) != pytest.approx(float(info_nce(a, b.flip(0), 0.1)))


def test_near_duplicates_are_the_off_diagonal_pairs_above_the_threshold():
    sentence = np.array([[1.0, 0.0], [0.8, 0.6], [0.0, 1.0]])  # cosines 0.8, 0, 0.6
    expected = torch.tensor([[False, True, False], [True, False, False], [False, False, False]])
    assert torch.equal(near_duplicates(sentence, 0.6), expected)  # 0.6 itself is not above
    assert torch.equal(near_duplicates(torch.as_tensor(sentence), 0.5),
                       torch.tensor([[False, True, False], [True, False, True], [False, True, False]]))


def test_text_interaction_loss_masks_by_the_sentence_embeddings():
    sentence = np.array([[1.0, 0.0], [0.9, 0.1], [0.0, 1.0]])  # texts 0 and 1 near-duplicates
    excluded = torch.zeros(3, 3, dtype=torch.bool)
    excluded[0, 1] = excluded[1, 0] = True
    assert float(text_interaction_loss(TEXT, INTERACTION, sentence)) == pytest.approx(
        float(info_nce(TEXT, INTERACTION, 0.1, excluded)), rel=1e-12)


def test_shapes_must_agree():
    with pytest.raises(ValueError, match=r"same shape \(B,D\)"):
        info_nce(torch.zeros(3, 4), torch.zeros(3, 5))
