from __future__ import annotations

import numpy as np
import pytest

from pipeline.motion.clips import even_cuts, segment_cuts
from pipeline.motion.ground import fit_ground_normal, lowest_points


@pytest.mark.parametrize("n", [1, 50, 299, 400, 401, 900, 1408, 5000])
def test_even_cuts_cover_and_respect_limits(n):
    cuts = even_cuts(n, 400, 300)
    assert cuts[0][0] == 0 and cuts[-1][1] == n
    assert all(b1 == a2 for (_, b1), (a2, _) in zip(cuts, cuts[1:], strict=False))
    lengths = [b - a for a, b in cuts]
    assert max(lengths) <= 400
    if n >= 600:
        assert 250 <= np.mean(lengths) <= 400


def test_segment_cuts_clip_to_sequence():
    assert segment_cuts([(-5, 20), (30, 30), (90, 500)], 100) == [(0, 20), (90, 100)]


def test_ground_normal_recovered_with_outliers():
    rng = np.random.default_rng(0)
    normal = np.array([0.1, 0.98, -0.15])
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    pts = rng.uniform(-2, 2, (300, 1)) * u + rng.uniform(-2, 2, (300, 1)) * w
    pts[::10] += normal * rng.uniform(0.1, 0.5, (30, 1))  # frames in the air
    got = fit_ground_normal(pts, np.array([0.0, 1.0, 0.0]))
    assert np.degrees(np.arccos(min(1.0, got @ normal))) < 1e-3


def test_lowest_points_per_frame():
    v = np.zeros((2, 3, 3))
    v[0, :, 1] = [0.5, -0.1, 0.2]
    v[1, :, 1] = [0.0, 0.3, -0.4]
    np.testing.assert_array_equal(lowest_points(v)[:, 1], [-0.1, -0.4])
