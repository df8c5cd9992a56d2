"""FID against the closed form of two Gaussians (computed independently of the code)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from pipeline.bench.metrics.frechet import fid, frechet_distance, gaussian_fit


def _random_spd(rng, d):
    a = rng.normal(size=(d, d))
    return a @ a.T + 0.1 * np.eye(d)


def test_diagonal_covariances_give_the_closed_form():
    rng = np.random.default_rng(0)
    mu1, mu2 = rng.normal(size=5), rng.normal(size=5)
    var1, var2 = rng.uniform(0.1, 3.0, 5), rng.uniform(0.1, 3.0, 5)
    # for commuting (diagonal) covariances Tr(S1 + S2 - 2 (S1 S2)^1/2) = sum (sqrt a - sqrt b)^2
    expected = np.sum((mu1 - mu2) ** 2) + np.sum((np.sqrt(var1) - np.sqrt(var2)) ** 2)
    assert frechet_distance(mu1, np.diag(var1), mu2, np.diag(var2)) == pytest.approx(expected, rel=1e-10)


def test_full_covariances_agree_with_scipy_sqrtm():
    rng = np.random.default_rng(1)
    mu1, mu2 = rng.normal(size=6), rng.normal(size=6)
    s1, s2 = _random_spd(rng, 6), _random_spd(rng, 6)
    root = scipy.linalg.sqrtm(s1 @ s2).real
    expected = np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * root)
    assert frechet_distance(mu1, s1, mu2, s2) == pytest.approx(expected, rel=1e-8)


def test_singular_covariances_where_sqrtm_has_no_clean_root():
    # N(0, diag(1, 0)) vs N(0, diag(0, 1)): S1 S2 = 0, so d^2 = Tr(S1) + Tr(S2) = 2
    assert frechet_distance(np.zeros(2), np.diag([1.0, 0.0]), np.zeros(2), np.diag([0.0, 1.0])) == pytest.approx(2.0)


def test_large_samples_approach_the_closed_form_and_a_set_against_itself_is_zero():
    rng = np.random.default_rng(2)
    mu1, mu2 = np.array([0.0, 1.0, -1.0, 0.5]), np.array([1.0, 1.0, 0.0, 0.0])
    s1, s2 = _random_spd(rng, 4), np.diag([1.0, 2.0, 0.5, 1.5])
    a = rng.multivariate_normal(mu1, s1, size=200_000)
    b = rng.multivariate_normal(mu2, s2, size=200_000)
    closed = np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * scipy.linalg.sqrtm(s1 @ s2).real)
    assert closed > 2.0
    assert fid(a, b) == pytest.approx(closed, rel=0.02)
    assert fid(a, a) == pytest.approx(0.0, abs=1e-8)
    mu, sigma = gaussian_fit(a)
    np.testing.assert_allclose(sigma, np.cov(a.T), rtol=1e-12)


def test_bad_shapes_name_the_argument():
    with pytest.raises(ValueError, match=r"fid: features_b must have shape \(M,D\) with D=3, got \(10, 4\)"):
        fid(np.zeros((10, 3)), np.zeros((10, 4)))
    with pytest.raises(ValueError, match=r"fid: features_a must have shape \(N,D\), got \(10,\)"):
        fid(np.zeros(10), np.zeros((10, 4)))
    with pytest.raises(ValueError, match="N >= 2"):
        gaussian_fit(np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"sigma2 must have shape \(D,D\) with D=2"):
        frechet_distance(np.zeros(2), np.eye(2), np.zeros(2), np.eye(3))
