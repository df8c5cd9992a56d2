from __future__ import annotations

import numpy as np
import pytest

from pipeline.bench.metrics.shapes import check_shapes


def test_letters_bind_sizes_across_arguments_and_leading_axes_must_agree():
    sizes = check_shapes("m", a=(np.zeros((2, 5, 7, 3)), "...,T,M,3"), b=(np.zeros((2, 5, 7, 3)), "...,T,M,3"))
    assert sizes == {"...": (2,), "T": 5, "M": 7}
    with pytest.raises(ValueError, match=r"m: b must have shape \(\.\.\.,T,M,3\) with \.\.\.=\(2,\), T=5, M=7, got \(2, 5, 6, 3\)"):
        check_shapes("m", a=(np.zeros((2, 5, 7, 3)), "...,T,M,3"), b=(np.zeros((2, 5, 6, 3)), "...,T,M,3"))
    with pytest.raises(ValueError, match="b must have shape"):
        check_shapes("m", a=(np.zeros((2, 5, 3)), "...,T,3"), b=(np.zeros((4, 5, 3)), "...,T,3"))


def test_every_fixed_axis_is_checked_and_the_rank_must_match_without_leading_axes():
    check_shapes("m", r=(np.zeros((4, 3, 3)), "...,3,3"))
    with pytest.raises(ValueError, match=r"r must have shape \(\.\.\.,3,3\), got \(4, 3, 4\)"):
        check_shapes("m", r=(np.zeros((4, 3, 4)), "...,3,3"))
    with pytest.raises(ValueError, match=r"x must have shape \(N,D\), got \(2, 3, 4\)"):
        check_shapes("m", x=(np.zeros((2, 3, 4)), "N,D"))
    with pytest.raises(ValueError, match=r"s must have shape \(D,D\), got \(2, 3\)"):
        check_shapes("m", s=(np.zeros((2, 3)), "D,D"))
