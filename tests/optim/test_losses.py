from __future__ import annotations

import pytest
import torch

from pipeline.optim import losses


def test_penetration_sums_depths_per_frame():
    sd = torch.tensor([[-0.01, 0.02, -0.03], [0.1, 0.1, 0.1]])
    assert float(losses.penetration(sd)) == pytest.approx((0.04 + 0.0) / 2)
    assert float(losses.penetration(sd, torch.tensor([2.0, 1.0, 1.0]))) == pytest.approx((0.05 + 0.0) / 2)


def test_contact_scales_each_frame_by_its_indicator():
    d = torch.tensor([[0.01, 0.03], [0.05, 0.05]])
    c = torch.tensor([1.0, 0.5])
    assert float(losses.contact(d, c)) == pytest.approx((0.04 + 0.5 * 0.10) / 2)


def test_smoothness_of_a_line_is_its_velocity_only():
    x = torch.arange(5, dtype=torch.float64)[:, None] * torch.tensor([[0.1, 0.0]])
    assert float(losses.smoothness(x, 1.0, 1.0)) == pytest.approx(4 * 0.01 / 5)
    assert float(losses.smoothness(x, 0.0, 1.0)) == pytest.approx(0.0)


def test_reconstruction_squared_or_plain():
    x = torch.tensor([[3.0, 4.0], [0.0, 0.0]])
    target = torch.zeros(2, 2)
    assert float(losses.reconstruction(x, target)) == pytest.approx(25 / 2)
    assert float(losses.reconstruction(x, target, squared=False)) == pytest.approx(5 / 2, rel=1e-6)


def test_range_of_motion_penalises_only_outside_the_limits():
    pose = torch.tensor([[[-0.5, 0.0, 0.9]]])
    lower, upper = torch.tensor([[-0.2, -0.1, 0.0]]), torch.tensor([[0.2, 0.1, 1.0]])
    assert float(losses.range_of_motion(pose, lower, upper)) == pytest.approx(0.09)


def test_foot_skate_counts_planted_horizontal_steps():
    feet = torch.zeros(3, 1, 3)
    feet[:, 0, 0] = torch.tensor([0.0, 0.01, 0.03])
    feet[:, 0, 1] = torch.tensor([0.0, 0.5, 0.0])  # vertical motion is not skating
    planted = torch.tensor([[1.0], [0.0]])
    assert float(losses.foot_skate(feet, planted)) == pytest.approx(0.01 / 3, rel=1e-4)


def test_alignment_is_relative_and_ignores_missing_pairs():
    ref = torch.tensor([[0.01, 1.0, float("inf")]])
    d = torch.tensor([[0.02, 1.01, 5.0]])
    eps = 0.01
    expected = (0.01 / 0.02) ** 2 + (0.01 / 1.01) ** 2
    assert float(losses.alignment(d, ref, eps)) == pytest.approx(expected)


def test_regularisation_weights_non_contact_joints_by_beta():
    x = torch.zeros(1, 2, 3)
    x[0, 0, 0] = 1.0  # a free (contact) joint moved by 1
    x[0, 1, 0] = 1.0  # a non-contact joint moved by 1
    free = torch.tensor([True, False])
    assert float(losses.regularisation(x, torch.zeros(1, 2, 3), free, 5.0)) == pytest.approx(5.0 + 2 / 5.0)
