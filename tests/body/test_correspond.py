from __future__ import annotations

import numpy as np
import torch

from pipeline.body.correspond import correspond
from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import body_layer


def test_synthetic_pair_correspondence_below_1cm(body_models_root):
    h = body_layer(body_models_root, "smplh", "neutral", num_betas=16, dtype=torch.float64)
    x = body_layer(body_models_root, "smplx", "neutral", num_betas=16, dtype=torch.float64)
    report = correspond(h, x, load_marker_set("synthetic_smplh", body_models_root).ids, n_poses=128)
    print(f"SMPL-H -> SMPL-X marker error over {report.n_poses} poses: mean {report.mean_error * 1e3:.2f} mm, "
          f"max {report.max_error * 1e3:.2f} mm")
    assert report.max_error < 0.01
    np.testing.assert_array_equal(report.smplx_ids, load_marker_set("synthetic_smplx", body_models_root).ids)


def test_correspondence_matrix_is_used(body_models_root):
    h = body_layer(body_models_root, "smplh", "neutral", num_betas=10, dtype=torch.float64)
    x = body_layer(body_models_root, "smplx", "neutral", num_betas=10, dtype=torch.float64)
    ids = load_marker_set("synthetic_smplh", body_models_root).ids
    # a correspondence that maps every SMPL-X vertex to SMPL-H vertex 0 but the markers' own rows
    m = np.zeros((10475, 6890))
    m[:, 0] = 1.0
    target = np.arange(77) * 100
    m[target] = 0.0
    m[target, ids] = 1.0
    report = correspond(h, x, ids, correspondence=m, n_poses=4)
    np.testing.assert_array_equal(report.smplx_ids, target)
