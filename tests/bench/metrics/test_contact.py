"""Contact frames planted by marker placement, and the scores by hand."""

from __future__ import annotations

import itertools

import pytest
import torch

from pipeline.bench.metrics.contact import CONTACT_DISTANCE, contact_frames, contact_scores

T = 10
CUBE = torch.tensor(list(itertools.product([-0.1, 0.0, 0.1], repeat=3)), dtype=torch.float64)  # (27,3)


def _fingertips(contact: set[int], gap_in: float = 0.03, gap_out: float = 0.2) -> torch.Tensor:
    """(T,2,3): fingertip 0 far away; fingertip 1 on the +x side of the cube, ``gap_in`` off
    its face (x = 0.1) in the planted frames, ``gap_out`` elsewhere."""
    tips = torch.zeros(T, 2, 3, dtype=torch.float64)
    tips[:, 0] = torch.tensor([5.0, 5.0, 5.0])
    for t in range(T):
        tips[t, 1, 0] = 0.1 + (gap_in if t in contact else gap_out)
    return tips


def test_contact_frames_are_the_planted_ones_with_the_threshold_exclusive():
    cube = CUBE.expand(T, -1, -1)
    truth = torch.zeros(T, dtype=torch.bool)
    truth[[2, 3, 4, 5]] = True
    assert torch.equal(contact_frames(_fingertips({2, 3, 4, 5}), cube), truth)
    assert bool(contact_frames(_fingertips({0}, gap_in=0.049), cube)[0])
    assert not bool(contact_frames(_fingertips({0}, gap_in=0.051), cube)[0])
    assert CONTACT_DISTANCE == 0.05
    # batched over sequences, an object that moves away with the hand still counts
    moved = CUBE + torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)
    tips = torch.stack([_fingertips({2, 3}), _fingertips({2, 3}) + torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)])
    objects = torch.stack([cube, moved.expand(T, -1, -1)])
    assert contact_frames(tips, objects).tolist() == [[t in (2, 3) for t in range(T)]] * 2


def test_scores_by_hand():
    truth = torch.zeros(T, dtype=torch.bool)
    truth[[2, 3, 4, 5]] = True
    pred = torch.zeros(T, dtype=torch.bool)
    pred[[3, 4, 5, 6, 7]] = True
    # TP 3 (3,4,5), FP 2 (6,7), FN 1 (2), TN 4 (0,1,8,9)
    got = contact_scores(pred, truth)
    assert got == pytest.approx({"precision": 3 / 5, "recall": 3 / 4, "accuracy": 7 / 10, "f1": 2 / 3})


def test_scores_per_sequence_then_averaged_with_the_empty_cases():
    truth = torch.zeros(3, T, dtype=torch.bool)
    pred = torch.zeros(3, T, dtype=torch.bool)
    truth[0, [2, 3, 4, 5]] = True
    pred[0, [3, 4, 5, 6, 7]] = True
    # sequence 1: no contact in either (all right: 1, 1, 1, 1)
    truth[2, :5] = True  # sequence 2: contact missed entirely (precision 1, recall 0, F1 0)
    got = contact_scores(pred, truth)
    assert got == pytest.approx({"precision": (0.6 + 1 + 1) / 3, "recall": (0.75 + 1 + 0) / 3,
                                 "accuracy": (0.7 + 1 + 0.5) / 3, "f1": (2 / 3 + 1 + 0) / 3})


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"contact_frames: object_points must have shape \(\.\.\.,T,P,3\) with \.\.\.=\(\), T=10, got \(9, 27, 3\)"):
        contact_frames(torch.zeros(T, 2, 3), torch.zeros(9, 27, 3))
    with pytest.raises(ValueError, match=r"contact_scores: truth must have shape \(\.\.\.,T\) with \.\.\.=\(\), T=10, got \(2, 10\)"):
        contact_scores(torch.zeros(T, dtype=torch.bool), torch.zeros(2, T, dtype=torch.bool))
