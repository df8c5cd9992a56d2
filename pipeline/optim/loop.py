"""The Adam loop every optimisation step runs, with its divergence guard.

A step diverges when its loss becomes NaN/inf or grows past ``factor`` times its
reference (the full-weight loss at the input): the caller then keeps its input and reports
the figure. Parameters are checked to be finite at the end as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

# torch.optim's first step imports torch._dynamo (~2.5 s): imported with this module, so that a
# process pool's forked workers inherit it instead of each importing it again
import torch._dynamo  # noqa: F401


@dataclass
class LoopResult:
    """start: the reference loss; final: the loss at the last iteration; terms: the last
    iteration's weighted terms; diverged: why the step failed (None when it did not)."""

    start: float
    final: float
    iterations: int
    terms: dict[str, float]
    diverged: str | None = None


def minimise(parameters: list[torch.Tensor], objective: Callable[[float], tuple[torch.Tensor, dict]],
             iterations: int, lr: float, divergence_factor: float, ramp_iterations: int = 0,
             anneal: bool = True, divergence_floor: float = 1.0, eps: float = 1e-8,
             gradient_scale: float = 1.0) -> LoopResult:
    """Run Adam on ``parameters``; ``objective(ramp)`` returns (loss, terms) with ramp in [0,1]
    scaling the terms that are ramped in over the first ``ramp_iterations``. With ``anneal``
    the learning rate follows a cosine from ``lr`` down to 0 at the last iteration: Adam's
    steps stay near ``lr`` on non-squared norms (reconstruction), so a constant rate would
    leave every pose chattering by about ``lr`` around its optimum. The divergence bound is
    ``divergence_factor * max(start, divergence_floor)``: a clean input starts near 0, and
    Adam's first steps (about ``lr`` on every parameter) cost more than that.

    ``gradient_scale`` multiplies the loss before ``backward`` (callers pass the frame count,
    so that per-frame parameters see per-frame forces whatever the clip length) and ``eps``
    is Adam's: parameters whose gradient stays well below it move in proportion to it
    rather than at the full rate, so near-zero forces do not send poses wandering."""
    with torch.no_grad():
        reference, terms = objective(1.0)
    start = float(reference)
    result = LoopResult(start=start, final=start, iterations=0, terms=_floats(terms))
    if not math.isfinite(start):
        result.diverged = f"loss is {start} at the input"
        return result
    bound = divergence_factor * max(start, divergence_floor)
    optimiser = torch.optim.Adam(parameters, lr=lr, eps=eps)
    for it in range(iterations):
        if anneal:
            optimiser.param_groups[0]["lr"] = 0.5 * lr * (1.0 + math.cos(math.pi * it / iterations))
        ramp = 1.0 if ramp_iterations <= 0 else min(1.0, (it + 1) / ramp_iterations)
        optimiser.zero_grad(set_to_none=True)
        loss, terms = objective(ramp)
        value = float(loss.detach())
        result.final, result.iterations = value, it + 1
        if not math.isfinite(value):
            result.diverged = f"loss is {value} at iteration {it}"
            return result
        if value > bound:
            result.diverged = (f"loss {value:.4g} at iteration {it} grew past {divergence_factor:g} x "
                               f"its start {start:.4g}")
            return result
        (loss * gradient_scale).backward()
        optimiser.step()
    with torch.no_grad():
        loss, terms = objective(1.0)
    result.final, result.terms = float(loss), _floats(terms)
    if not math.isfinite(result.final) or result.final > bound:
        result.diverged = f"final loss {result.final:.4g} (start {start:.4g})"
    elif not all(bool(torch.isfinite(p).all()) for p in parameters):
        result.diverged = "parameters became NaN/inf"
    return result


def _floats(terms: dict) -> dict[str, float]:
    return {k: float(v) for k, v in terms.items()}
