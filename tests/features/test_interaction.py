from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from pipeline.features.interaction import FeatureConfig, forward_velocity, interaction_features


def test_eta_matches_brute_force_and_object_frame():
    rng = np.random.default_rng(0)
    T = 6
    markers = rng.uniform(-1, 1, (T, 77, 3)) + [0, 1, 0]
    rot = rng.normal(0, 1, (T, 3))
    trans = rng.uniform(-0.5, 0.5, (T, 3)) + [0, 0.8, 0]
    pts = rng.uniform(-0.3, 0.3, (340, 3))
    cfg = FeatureConfig(foot_markers=(61, 52, 29), contact_markers=(32, 25))
    f = interaction_features(torch.as_tensor(markers), torch.as_tensor(rot), torch.as_tensor(trans),
                             torch.as_tensor(pts), cfg)
    posed = np.einsum("tij,pj->tpi", Rotation.from_rotvec(rot).as_matrix(), pts) + trans[:, None]
    ground = trans * [1, 0, 1]
    queries = np.concatenate([markers, ground[:, None]], axis=1)
    d = np.linalg.norm(queries[:, :, None] - posed[:, None], axis=-1)
    nearest = d.argmin(-1)
    np.testing.assert_allclose(f["eta_distance"].numpy(), d.min(-1), atol=1e-9)
    np.testing.assert_allclose(f["eta_point"].numpy(), pts[nearest], atol=1e-12)
    expected_vec = np.take_along_axis(posed, nearest[..., None], axis=1) - queries
    np.testing.assert_allclose(f["eta_vector"].numpy(), expected_vec, atol=1e-9)
    assert f["eta_vector"].shape == (T, 78, 3) and f["foot_height"].shape == (T, 3)
    np.testing.assert_allclose(f["object_rot6d"].numpy()[:, :3], Rotation.from_rotvec(rot).as_matrix()[:, 0])


def test_foot_contact_needs_low_and_slow():
    T = 10
    markers = torch.zeros(T, 77, 3, dtype=torch.float64)
    markers[:, 32, 1] = 0.01  # low, still: contact
    markers[:, 25, 1] = 0.01
    markers[:, 25, 0] = torch.arange(T) * 0.05  # low but 1.5 m/s: no contact
    markers[:, 20, 1] = 0.3  # still but high
    cfg = FeatureConfig(foot_markers=(32,), contact_markers=(32, 25, 20), fps=30.0)
    f = interaction_features(markers, torch.zeros(T, 3, dtype=torch.float64), torch.zeros(T, 3, dtype=torch.float64),
                             torch.zeros(4, 3, dtype=torch.float64), cfg)
    assert f["foot_contact"][:, 0].all() and not f["foot_contact"][:, 1].any() and not f["foot_contact"][:, 2].any()


def test_forward_velocity_pads_last_frame():
    x = torch.tensor([[0.0], [1.0], [3.0]])
    np.testing.assert_array_equal(forward_velocity(x).numpy(), [[1.0], [2.0], [2.0]])
