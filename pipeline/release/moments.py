"""Mean and standard deviation over many clips in one pass, per feature element.

Each clip gives (count, mean, M2) with M2 the sum of squared deviations from its mean, in
float64; two such triples combine exactly (Chan, Golub & LeVeque 1979), so the result does
not depend on how frames were grouped and does not lose precision the way sum / sum-of-
squares does on features far from zero (marker positions in metres).
"""

from __future__ import annotations

import numpy as np

Moments = tuple[int, np.ndarray, np.ndarray]


def moments(x: np.ndarray) -> Moments:
    """x (n, *f) -> (n, mean (*f), M2 (*f)), float64."""
    x = np.asarray(x, dtype=np.float64)
    mean = x.mean(axis=0) if len(x) else np.zeros(x.shape[1:])
    return len(x), mean, ((x - mean) ** 2).sum(axis=0)


def combine(a: Moments, b: Moments) -> Moments:
    """The moments of the union of the two frame sets that gave ``a`` and ``b``."""
    na, ma, m2a = a
    nb, mb, m2b = b
    n = na + nb
    if n == 0:
        return 0, ma, m2a
    delta = mb - ma
    return n, ma + delta * (nb / n), m2a + m2b + delta**2 * (na * nb / n)


def mean_std(m: Moments, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """(mean (*f), population std (*f) floored at ``floor``); NaN for both when n == 0,
    so statistics of an empty train split cannot be used by accident."""
    n, mean, m2 = m
    if n == 0:
        return np.full_like(mean, np.nan), np.full_like(mean, np.nan)
    return mean, np.maximum(np.sqrt(m2 / n), floor)


class RunningMoments:
    """Accumulate clips (n_i, *f) of one feature; `result` gives mean and floored std."""

    def __init__(self, trailing: tuple[int, ...]):
        self.value: Moments = (0, np.zeros(trailing), np.zeros(trailing))

    @property
    def count(self) -> int:
        return self.value[0]

    def add(self, m: Moments) -> None:
        self.value = combine(self.value, m)

    def result(self, floor: float) -> tuple[np.ndarray, np.ndarray]:
        return mean_std(self.value, floor)
