"""Release arrays carried into a sample's frame agree with the library's features computed there."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.bench.data.frames import FEATURE_KINDS, arrays_needed, frame_change, in_frame
from pipeline.features.interaction import FeatureConfig, interaction_features
from pipeline.geometry.frames import rotation_about_y
from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle

CFG = FeatureConfig(foot_markers=(0, 1, 2), contact_markers=(0, 1))


def _yaw_shift(angle: float, x: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    return rotation_about_y(torch.tensor(angle, dtype=torch.float64)).numpy(), np.array([x, 0.0, z])


def _features(markers, rotation, translation, points):
    f = interaction_features(torch.as_tensor(markers), torch.as_tensor(rotation), torch.as_tensor(translation),
                             torch.as_tensor(points), CFG)
    return {f"features/{k}": v.numpy().astype(np.float32) for k, v in f.items()}


def test_every_feature_moved_to_another_frame_equals_the_feature_computed_there():
    rng = np.random.default_rng(0)
    T = 12
    markers = rng.normal(0, 0.5, (T, 77, 3)) + [1.0, 0.9, -2.0]
    rotation = np.cumsum(rng.normal(0, 0.2, (T, 3)), axis=0)
    translation = markers[:, 0] + [0.3, -0.4, 0.2]
    points = rng.normal(0, 0.2, (40, 3))
    R, t = _yaw_shift(2.1, -0.7, 1.3)
    moved_rotation = matrix_to_axis_angle(torch.as_tensor(R) @ axis_angle_to_matrix(torch.as_tensor(rotation)))
    expected = _features(markers @ R.T + t, moved_rotation.numpy(), translation @ R.T + t, points)
    got = in_frame(_features(markers, rotation, translation, points), R, t)
    assert set(got) == set(expected) == {f"features/{k}" for k in FEATURE_KINDS}
    for name in expected:
        np.testing.assert_allclose(got[name], expected[name], atol=2e-5, err_msg=name)
    np.testing.assert_allclose(in_frame({"markers": markers}, R, t)["markers"], markers @ R.T + t, atol=1e-5)


def test_frame_change_takes_one_frames_coordinates_to_the_others():
    (Ra, ta), (Rb, tb) = _yaw_shift(0.4, 1.0, 2.0), _yaw_shift(-2.5, -3.0, 0.5)
    world = np.random.default_rng(1).normal(size=(5, 3))
    R, t = frame_change(Ra, ta, Rb, tb)
    np.testing.assert_allclose((world @ Rb.T + tb) @ R.T + t, world @ Ra.T + ta, atol=1e-12)


def test_a_rotation_velocity_comes_with_its_rotations():
    assert arrays_needed(["markers", "features/object_rot6d_velocity"]) == [
        "markers", "features/object_rot6d_velocity", "features/object_rot6d"]
    R, t = _yaw_shift(1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="object_rot6d"):
        in_frame({"features/object_rot6d_velocity": np.zeros((4, 6))}, R, t)


def test_an_array_without_a_rule_is_refused_by_name():
    with pytest.raises(ValueError, match="'features/new_thing'.*expected one of"):
        arrays_needed(["features/new_thing"])
    with pytest.raises(ValueError, match="'body/transl'"):
        in_frame({"body/transl": np.zeros((4, 3))}, np.eye(3), np.zeros(3))
