"""Foot sliding at a known speed and height; penetration and contact ratio against a
SYNTHETIC half-space object whose signed distance is linear (so the grid is exact)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pipeline.bench.metrics.plausibility import foot_sliding, interaction_plausibility
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.quality.distances import ObjectSDF


def _sliding_clip(speed: float, height: float, fps: float = 30.0, n_frames: int = 31) -> torch.Tensor:
    """(T,3,3) foot points: one still on the floor (y = 0), one sliding along x at ``speed``
    (m/s) ``height`` above it, one sliding as fast but lifted 0.05 m (above FS's 0.04 m)."""
    t = torch.arange(n_frames, dtype=torch.float64) / fps
    feet = torch.zeros(n_frames, 3, 3, dtype=torch.float64)
    feet[:, 1, 0], feet[:, 1, 1] = speed * t, height
    feet[:, 2, 0], feet[:, 2, 1] = speed * t, 0.05
    return feet


def test_foot_sliding_at_a_known_speed_and_height():
    speed, height, fps, n = 0.3, 0.02, 30.0, 31
    # (T - 1) steps of speed / fps, weighted by 2 - 2^(h / 0.04), over T frames x 3 points
    expected = (n - 1) * (speed / fps) * (2 - 2 ** (height / 0.04)) / (n * 3)
    clip = _sliding_clip(speed, height, fps, n)
    assert foot_sliding(clip) == pytest.approx(expected, rel=1e-9)
    assert foot_sliding(clip + torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64)) == pytest.approx(expected, rel=1e-9)
    still = _sliding_clip(0.0, height, fps, n)
    assert foot_sliding(torch.stack([clip, still])) == pytest.approx(expected / 2, rel=1e-9)


def _grid_object(signed_distance) -> ObjectSDF:
    """SYNTHETIC object given by its signed distance of y alone (object frame), on a grid
    with a node at y = 0, where it is piecewise linear (so trilinear lookup is exact)."""
    axis = np.linspace(-1.0, 1.0, 21)
    values = np.broadcast_to(signed_distance(axis)[None, :, None], (21, 21, 21)).copy()
    return ObjectSDF({"sdf_values": values, "sdf_origin": np.full(3, -1.0), "sdf_spacing": np.float64(0.1)},
                     dtype=torch.float64)


def _half_space() -> ObjectSDF:
    """Everything below y = 0."""
    return _grid_object(lambda y: y)


def test_penetration_and_contact_ratio_of_a_posed_object():
    points = torch.tensor([[[0.0, -0.03, 0.0], [0.2, 0.01, 0.0], [0.0, 0.5, 0.1]],
                           [[0.0, 0.6, 0.0], [0.1, 0.7, 0.0], [0.0, 0.8, 0.0]]], dtype=torch.float64)
    rotation = torch.eye(3, dtype=torch.float64).expand(2, 3, 3)
    translation = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]], dtype=torch.float64)
    # frame 0: signed distances -0.03, 0.01, 0.5 (deepest 0.03, two within 0.02);
    # frame 1, object raised by 0.5: 0.1, 0.2, 0.3 (none)
    got = interaction_plausibility(points, rotation, translation, _half_space())
    assert got == pytest.approx({"penetration_m": 0.03 / 2, "contact_ratio": (2 / 3) / 2})
    # turned upside down (180 deg about x) the object fills y > 0: frame 0's point at 0.5 is 0.5 deep
    flipped = axis_angle_to_matrix(torch.tensor([math.pi, 0.0, 0.0], dtype=torch.float64)).expand(2, 3, 3)
    got = interaction_plausibility(points[:1], flipped[:1], translation[:1], _half_space())
    assert got == pytest.approx({"penetration_m": 0.5, "contact_ratio": 2 / 3})


def test_a_scaled_object_is_measured_at_its_size():
    # a slab |y| < 0.3 in its frame, scaled by 2 in frame 1: |y| < 0.6 there
    slab = _grid_object(lambda y: np.abs(y) - 0.3)
    points = torch.tensor([[[0.0, 0.5, 0.0]], [[0.0, 0.5, 0.0]]], dtype=torch.float64)
    rotation, translation = torch.eye(3, dtype=torch.float64).expand(2, 3, 3), torch.zeros(2, 3, dtype=torch.float64)
    # frame 0: 0.2 off the slab; frame 1: 0.1 inside
    got = interaction_plausibility(points, rotation, translation, slab, scale=torch.tensor([1.0, 2.0]))
    assert got == pytest.approx({"penetration_m": 0.1 / 2, "contact_ratio": 1 / 2})


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"foot_sliding: foot_points must have shape \(\.\.\.,T,F,3\), got \(31, 2\)"):
        foot_sliding(torch.zeros(31, 2))
    with pytest.raises(ValueError, match=r"interaction_plausibility: translation must have shape \(T,3\) with T=2"):
        interaction_plausibility(torch.zeros(2, 3, 3), torch.eye(3).expand(2, 3, 3), torch.zeros(3, 3), _half_space())
