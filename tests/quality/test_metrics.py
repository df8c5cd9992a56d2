from __future__ import annotations

import math

import pytest
import torch

from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.quality.metrics import (
    contact_indicator,
    contact_ratio,
    foot_sliding,
    hand_object_gap,
    jitter,
    penetration_depth,
    rotation_jitter,
)


def test_penetration_is_the_per_frame_deepest_point_averaged_over_the_clip():
    sd = torch.tensor([[0.05, -0.01, -0.03], [0.02, 0.01, 0.04], [-0.02, 0.1, 0.0]])
    # frame maxima of the depth: 0.03, 0 (no penetration), 0.02
    assert penetration_depth(sd) == pytest.approx((0.03 + 0.0 + 0.02) / 3)


def test_contact_ratio_is_the_vertex_fraction_within_the_threshold_weighted_by_cells():
    sd = torch.tensor([[0.0, 0.01, 0.5, -0.01], [0.5, 0.5, 0.5, 0.015]])
    assert contact_ratio(sd, threshold=0.02) == pytest.approx((3 / 4 + 1 / 4) / 2)
    weights = torch.tensor([1.0, 1.0, 2.0, 4.0])  # the last vertex stands for four
    assert contact_ratio(sd, weights, threshold=0.02) == pytest.approx((6 / 8 + 4 / 8) / 2)


def test_hand_object_gap_over_contact_frames_only():
    sd = torch.tensor([[0.03, 0.05], [-0.01, 0.2], [0.5, 0.6]])
    contact = torch.tensor([True, True, False])
    assert hand_object_gap(sd, contact) == pytest.approx((0.03 + 0.0) / 2)
    assert math.isnan(hand_object_gap(sd, torch.zeros(3, dtype=torch.bool)))


def test_jitter_of_a_constant_acceleration_is_that_acceleration():
    fps, a = 30.0, 2.0  # m/s^2
    t = torch.arange(40, dtype=torch.float64) / fps
    x = torch.zeros(40, 1, 3, dtype=torch.float64)
    x[:, 0, 1] = 0.5 * a * t**2
    assert jitter(x, fps) == pytest.approx(a, rel=1e-6)
    assert jitter(x[:2], fps) == 0.0


def test_rotation_jitter_of_a_constant_angular_acceleration_is_that_acceleration():
    fps, alpha = 30.0, 3.0  # rad/s^2 about a fixed axis; a constant spin adds nothing
    t = torch.arange(40, dtype=torch.float64) / fps
    axis = torch.tensor([0.6, 0.0, 0.8], dtype=torch.float64)
    spinning = axis_angle_to_matrix(axis * (1.5 * t)[:, None])
    assert rotation_jitter(spinning, fps) == pytest.approx(0.0, abs=1e-6)
    speeding = axis_angle_to_matrix(axis * (0.5 * alpha * t**2)[:, None])
    assert rotation_jitter(speeding, fps) == pytest.approx(alpha, rel=1e-5)
    assert rotation_jitter(speeding[:2], fps) == 0.0


def test_foot_sliding_weights_low_points_and_ignores_lifted_ones():
    feet = torch.zeros(3, 2, 3)
    feet[:, 0, 0] = torch.tensor([0.0, 0.01, 0.03])  # on the floor, sliding 1 cm then 2 cm
    feet[:, 1, 1] = 0.5  # lifted: never counts
    feet[:, 1, 0] = torch.tensor([0.0, 0.3, 0.6])
    # the floor is the lowest foot height (0): weight 2 - 2^0 = 1 for the sliding point
    assert foot_sliding(feet) == pytest.approx((0.01 + 0.02) / (3 * 2))
    half = feet.clone()
    half[:, 0, 1] = 0.02  # h = H / 2 above the lowest point of the clip
    half[:, 1, 1] = 0.0
    half[:, 1, 0] = 0.0
    assert foot_sliding(half) == pytest.approx((0.01 + 0.02) * (2 - 2**0.5) / 6)


def test_contact_indicator_is_the_published_ramp():
    d = torch.tensor([0.0, 0.02, 0.05, 0.08, 0.10, 0.2])
    expected = torch.tensor([1.0, 1.0, -12.5 * 0.05 + 1.25, -12.5 * 0.08 + 1.25, 0.0, 0.0])
    assert torch.allclose(contact_indicator(d), expected, atol=1e-6)
