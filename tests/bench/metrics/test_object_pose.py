"""Object errors for known translations and rotations, q and -q included."""

from __future__ import annotations

import math

import pytest
import torch

from pipeline.bench.metrics.object_pose import (
    orientation_error,
    quaternion_error,
    rotation_angle_error,
    translation_error,
)
from pipeline.geometry.rotations import axis_angle_to_matrix, quaternion_to_matrix


def _about_x(angle: float) -> torch.Tensor:
    """Unit quaternion (4,) wxyz of a rotation by ``angle`` about x, written out by hand."""
    return torch.tensor([math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0], dtype=torch.float64)


def _random_quaternions(n: int, seed: int) -> torch.Tensor:
    q = torch.randn(n, 4, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    return q / torch.linalg.vector_norm(q, dim=-1, keepdim=True)


def test_translation_error_by_hand():
    truth = torch.zeros(4, 3, dtype=torch.float64)
    pred = truth.clone()
    pred[1] = torch.tensor([0.3, 0.4, 0.0])
    pred[3] = torch.tensor([0.0, 0.0, -1.0])
    assert translation_error(pred, truth) == pytest.approx((0.5 + 1.0) / 4)


@pytest.mark.parametrize("angle", [math.pi / 2, 2 * math.pi / 3, math.pi])
def test_o_err_of_a_known_rotation_error(angle):
    axis = torch.tensor([0.36, 0.48, 0.8], dtype=torch.float64)  # unit
    truth = axis_angle_to_matrix(torch.randn(5, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64))
    pred = axis_angle_to_matrix(axis * angle) @ truth
    # ||I - R(theta)||_F^2 = 2 (3 - tr R) = 4 (1 - cos theta)
    assert orientation_error(pred, truth) == pytest.approx(math.sqrt(4 * (1 - math.cos(angle))), rel=1e-9)
    assert orientation_error(truth, truth) == pytest.approx(0.0, abs=1e-12)


def test_q_and_minus_q_are_the_same_rotation():
    q = _random_quaternions(8, 1)
    assert quaternion_error(q, -q) == pytest.approx(0.0, abs=1e-12)
    assert rotation_angle_error(q, -q) == pytest.approx(0.0, abs=1e-6)
    assert orientation_error(quaternion_to_matrix(q), quaternion_to_matrix(-q)) == pytest.approx(0.0, abs=1e-12)


def test_quaternion_l1_error_takes_the_nearer_sign():
    identity = _about_x(0.0)
    # 120 deg: w = cos 60 > 0, |q - 1| = (1 - 0.5) + 0.866 is the nearer
    assert quaternion_error(_about_x(2 * math.pi / 3), identity) == pytest.approx(0.5 + math.sqrt(3) / 2)
    # 300 deg (= -60 deg): w = cos 150 < 0, |q + 1| = (1 - 0.866) + 0.5 is the nearer
    assert quaternion_error(_about_x(5 * math.pi / 3), identity) == pytest.approx(1 - math.sqrt(3) / 2 + 0.5)


def test_rotation_angle_error_of_known_rotations():
    identity = _about_x(0.0)
    assert rotation_angle_error(_about_x(2 * math.pi / 3), identity) == pytest.approx(2 * math.pi / 3)
    assert rotation_angle_error(_about_x(5 * math.pi / 3), identity) == pytest.approx(math.pi / 3)  # the short way
    assert rotation_angle_error(_about_x(math.pi), identity) == pytest.approx(math.pi)
    # on random pairs, the geodesic 2 acos |<q1, q2>| of unit quaternions
    a, b = _random_quaternions(50, 2), _random_quaternions(50, 3)
    expected = 2 * torch.acos((a * b).sum(-1).abs()).mean()
    assert rotation_angle_error(a, b) == pytest.approx(float(expected), rel=1e-9)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"quaternion_error: pred must have shape \(\.\.\.,4\), got \(5, 3\)"):
        quaternion_error(torch.zeros(5, 3), torch.zeros(5, 4))
    with pytest.raises(ValueError, match=r"orientation_error: truth must have shape \(\.\.\.,3,3\) with \.\.\.=\(5,\)"):
        orientation_error(torch.zeros(5, 3, 3), torch.zeros(4, 3, 3))
    with pytest.raises(ValueError, match=r"translation_error: truth must have shape \(\.\.\.,3\)"):
        translation_error(torch.zeros(5, 3), torch.zeros(5, 2))
