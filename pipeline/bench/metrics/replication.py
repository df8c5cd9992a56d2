"""Repeated evaluations and their 95 % confidence intervals (the HumanML3D protocol).

Each figure is reported as mean +- 1.96 std / sqrt(n) over n replications, with the
population std (ddof 0, as HumanML3D's evaluation code).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

REPLICATIONS = 20  # HumanML3D's replication_times
Z_95 = 1.96


def confidence_interval(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (...) and 95 % half-width (...) of replications values (n,...), n >= 1."""
    x = np.asarray(values, dtype=np.float64)
    if x.ndim < 1 or x.shape[0] < 1:
        raise ValueError(f"confidence_interval: values must have shape (n,...) with n >= 1, got {x.shape}")
    return x.mean(axis=0), Z_95 * x.std(axis=0) / np.sqrt(x.shape[0])


def replicate(evaluate: Callable[[int], Mapping[str, float]], n: int = REPLICATIONS,
              seed: int = 0) -> dict[str, tuple[float, float]]:
    """Run ``evaluate(seed + i)`` for i < n (each returns figures by name); per name the mean
    and 95 % half-width over the runs. Every run must return the same names."""
    if n < 1:
        raise ValueError(f"replicate: n must be >= 1, got {n}")
    runs = [dict(evaluate(seed + i)) for i in range(n)]
    names = list(runs[0])
    for i, run in enumerate(runs):
        if list(run) != names:
            raise ValueError(f"replicate: run {i} returned figures {list(run)}, expected {names}")
    out = {}
    for name in names:
        mean, half = confidence_interval([run[name] for run in runs])
        out[name] = (float(mean), float(half))
    return out
