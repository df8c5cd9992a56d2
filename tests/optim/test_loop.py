from __future__ import annotations

import math

import pytest
import torch

from pipeline.optim.loop import minimise


def _quadratic(x: torch.Tensor, target: float):
    def objective(ramp: float):
        loss = ((x - target) ** 2).sum()
        return loss, {"quadratic": loss}
    return objective


def test_adam_with_annealing_settles_on_the_minimum():
    x = torch.nn.Parameter(torch.zeros(3))
    result = minimise([x], _quadratic(x, 1.0), iterations=300, lr=0.05, divergence_factor=10)
    assert result.diverged is None and result.iterations == 300
    assert torch.allclose(x.detach(), torch.ones(3), atol=1e-3)
    assert result.final < result.start


def test_a_huge_learning_rate_is_caught_as_divergence():
    x = torch.nn.Parameter(torch.zeros(3))
    result = minimise([x], _quadratic(x, 1.0), iterations=50, lr=1e4, divergence_factor=10)
    assert result.diverged is not None and "grew past" in result.diverged
    assert math.isfinite(result.start)


def test_nan_is_caught():
    x = torch.nn.Parameter(torch.ones(2))

    def objective(ramp: float):
        loss = torch.log(x - 2.0).sum()  # NaN at the start
        return loss, {}

    result = minimise([x], objective, iterations=5, lr=0.1, divergence_factor=10)
    assert result.diverged is not None and "nan" in result.diverged.lower()


def test_ramp_rises_linearly_to_one():
    seen = []
    x = torch.nn.Parameter(torch.zeros(1))

    def objective(ramp: float):
        seen.append(ramp)
        return (x**2).sum(), {}

    minimise([x], objective, iterations=4, lr=0.1, divergence_factor=10, ramp_iterations=2)
    assert seen[1:5] == pytest.approx([0.5, 1.0, 1.0, 1.0])
