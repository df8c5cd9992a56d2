from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.bench.metrics.replication import confidence_interval, replicate


def test_interval_is_1_96_population_std_over_sqrt_n():
    mean, half = confidence_interval([1.0, 2.0, 3.0, 4.0])
    assert mean == pytest.approx(2.5)
    assert half == pytest.approx(1.96 * math.sqrt(1.25) / 2.0)  # population variance 1.25
    mean, half = confidence_interval(np.array([[1.0, 10.0], [3.0, 10.0]]))
    np.testing.assert_allclose(mean, [2.0, 10.0])
    np.testing.assert_allclose(half, [1.96 * 1.0 / math.sqrt(2.0), 0.0])


def test_replicate_runs_each_seed_once_and_aggregates_each_figure():
    seen = []

    def evaluate(seed):
        seen.append(seed)
        return {"fid": float(seed), "diversity": 2.0 * seed}

    out = replicate(evaluate, n=4, seed=1)
    assert seen == [1, 2, 3, 4]
    assert out["fid"] == pytest.approx((2.5, 1.96 * math.sqrt(1.25) / 2.0))
    assert out["diversity"] == pytest.approx((5.0, 2 * 1.96 * math.sqrt(1.25) / 2.0))


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"values must have shape \(n,...\) with n >= 1"):
        confidence_interval([])
    with pytest.raises(ValueError, match="run 1 returned figures"):
        replicate(lambda s: {"a": 1.0} if s == 0 else {"b": 1.0}, n=2)
