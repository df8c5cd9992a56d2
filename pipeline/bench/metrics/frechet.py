"""FID: the Frechet distance between Gaussian fits of two feature sets (Heusel et al. 2017).

    d^2 = ||mu1 - mu2||^2 + Tr(S1 + S2 - 2 (S1 S2)^(1/2))

Tr (S1 S2)^(1/2) is taken as the sum of the square roots of the eigenvalues of the
symmetric S1^(1/2) S2 S1^(1/2), which has the eigenvalues of S1 S2: real and
non-negative, where ``scipy.linalg.sqrtm`` of the non-symmetric product returns complex
round-off that has to be cut away (and fails on singular fits).
"""

from __future__ import annotations

import numpy as np

from pipeline.bench.metrics.shapes import check_shapes


def gaussian_fit(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (D,) and covariance (D,D) (unbiased, as ``np.cov``) of features (N,D), N >= 2."""
    check_shapes("gaussian_fit", features=(features, "N,D"))
    x = np.asarray(features, dtype=np.float64)
    if x.shape[0] < 2:
        raise ValueError(f"gaussian_fit: features must have shape (N,D) with N >= 2, got {x.shape}")
    return x.mean(axis=0), np.cov(x, rowvar=False).reshape(x.shape[1], x.shape[1])


def _psd_sqrt(matrix: np.ndarray) -> np.ndarray:
    """Square root (D,D) of a symmetric positive semi-definite matrix (D,D)."""
    w, v = np.linalg.eigh(0.5 * (matrix + matrix.T))
    return (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T


def frechet_distance(mu1: np.ndarray, sigma1: np.ndarray, mu2: np.ndarray, sigma2: np.ndarray) -> float:
    """Frechet distance between N(mu1 (D,), sigma1 (D,D)) and N(mu2 (D,), sigma2 (D,D))."""
    check_shapes("frechet_distance", mu1=(mu1, "D"), sigma1=(sigma1, "D,D"), mu2=(mu2, "D"),
                 sigma2=(sigma2, "D,D"))
    mu1, mu2, sigma1, sigma2 = (np.asarray(a, dtype=np.float64) for a in (mu1, mu2, sigma1, sigma2))
    root1 = _psd_sqrt(sigma1)
    cross = np.linalg.eigvalsh(root1 @ sigma2 @ root1)
    trace_sqrt = np.sqrt(np.clip(cross, 0.0, None)).sum()
    d2 = np.sum((mu1 - mu2) ** 2) + np.trace(sigma1) + np.trace(sigma2) - 2.0 * trace_sqrt
    return float(max(d2, 0.0))


def fid(features_a: np.ndarray, features_b: np.ndarray) -> float:
    """FID between feature sets (N,D) and (M,D), e.g. generated and real motion embeddings."""
    check_shapes("fid", features_a=(features_a, "N,D"), features_b=(features_b, "M,D"))
    return frechet_distance(*gaussian_fit(features_a), *gaussian_fit(features_b))
