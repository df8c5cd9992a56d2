from __future__ import annotations

import pytest
import torch

from pipeline.bench.metrics.position import local_mpmpe, mpmpe


def test_a_rigid_shift_is_all_global_error_and_no_local_error():
    truth = torch.randn(2, 10, 5, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    pred = truth + torch.tensor([0.03, 0.04, 0.0], dtype=torch.float64)
    assert mpmpe(pred, truth) == pytest.approx(0.05)
    assert local_mpmpe(pred, truth, root=0) == pytest.approx(0.0, abs=1e-12)


def test_one_displaced_marker_by_hand():
    truth = torch.randn(10, 4, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    pred = truth.clone()
    pred[:, 2, 1] += 0.1  # marker 2 off by 0.1 m in every frame
    assert mpmpe(pred, truth) == pytest.approx(0.1 / 4)
    assert local_mpmpe(pred, truth, root=0) == pytest.approx(0.1 / 4)
    # aligned on the displaced marker, the other three are off by 0.1 instead
    assert local_mpmpe(pred, truth, root=2) == pytest.approx(3 * 0.1 / 4)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"mpmpe: truth must have shape \(\.\.\.,T,M,3\) with \.\.\.=\(\), T=10, M=4, got \(10, 5, 3\)"):
        mpmpe(torch.zeros(10, 4, 3), torch.zeros(10, 5, 3))
    with pytest.raises(ValueError, match=r"root must be a marker index in \[0, 4\)"):
        local_mpmpe(torch.zeros(10, 4, 3), torch.zeros(10, 4, 3), root=4)
