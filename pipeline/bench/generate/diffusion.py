"""Gaussian diffusion in x0 prediction (MDM, Tevet et al. 2023): the cosine schedule, the
forward noising, the per-group masked x0 loss, deterministic DDIM sampling with inpainting of
known entries, and classifier-free guidance.

A model is any ``denoise_fn(x_t (B, T, D), t (B,) long) -> pred_x0 (B, T, D)``. Timesteps run
0 .. N-1, ``alphas_cumprod[t]`` being the signal fraction of x_t; t = -1 stands for the clean x0.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import torch

DenoiseFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def cosine_schedule(n_steps: int, s: float = 0.008) -> torch.Tensor:
    """(N,) float64 alphas_cumprod of the cosine schedule (Nichol & Dhariwal 2021), betas
    clipped at 0.999 so that the last step does not divide by a zero alpha."""
    if n_steps < 1:
        raise ValueError(f"cosine_schedule: n_steps must be >= 1, got {n_steps}")
    f = torch.cos((torch.arange(n_steps + 1, dtype=torch.float64) / n_steps + s) / (1 + s) * math.pi / 2) ** 2
    betas = (1 - f[1:] / f[:-1]).clamp(max=0.999)
    return torch.cumprod(1 - betas, dim=0)


def _at(alphas_cumprod: torch.Tensor, t: torch.Tensor | int, x: torch.Tensor) -> torch.Tensor:
    """alphas_cumprod at t (an int or (B,) long; -1: 1.0) shaped to broadcast over x (B, T, D)."""
    t = torch.as_tensor(t, device=alphas_cumprod.device)
    a = torch.where(t >= 0, alphas_cumprod[t.clamp(min=0)], torch.ones((), dtype=alphas_cumprod.dtype,
                                                                       device=alphas_cumprod.device))
    return a.to(x).reshape(-1, *([1] * (x.dim() - 1)))


def q_sample(x0: torch.Tensor, t: torch.Tensor | int, noise: torch.Tensor,
             alphas_cumprod: torch.Tensor) -> torch.Tensor:
    """x0 (B, T, D), t (B,) long, noise (B, T, D) -> x_t (B, T, D) = sqrt(a) x0 + sqrt(1 - a) noise."""
    a = _at(alphas_cumprod, t, x0)
    return a.sqrt() * x0 + (1 - a).sqrt() * noise


def x0_loss(pred_x0: torch.Tensor, x0: torch.Tensor, mask: torch.Tensor, group_slices: Mapping[str, slice],
            group_weights: Mapping[str, float]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """pred_x0, x0 (B, T, D), mask (B, T) bool (True: a valid frame) -> (sum over groups of
    weight x the group's mean squared error over its valid frames and features, {group: that
    mean}). A batch without a valid frame gives 0."""
    valid = mask.to(pred_x0.dtype)[..., None]
    n_valid = valid.sum().clamp(min=1)
    losses = {}
    for g, columns in group_slices.items():
        squared = (pred_x0[..., columns] - x0[..., columns]) ** 2
        losses[g] = (squared * valid).sum() / (n_valid * squared.shape[-1])
    total = sum((group_weights[g] * loss for g, loss in losses.items()), pred_x0.new_zeros(()))
    return total, losses


def sampling_steps(n_train_steps: int, n_sample_steps: int) -> torch.Tensor:
    """(K,) long distinct timesteps, evenly spaced from N-1 down to 0."""
    if not 2 <= n_sample_steps <= n_train_steps:
        raise ValueError(f"sampling_steps: expected 2 <= n_sample_steps <= n_train_steps, "
                         f"got {n_sample_steps} of {n_train_steps}")
    return torch.linspace(n_train_steps - 1, 0, n_sample_steps, dtype=torch.float64).round().long()


def ddim_step(x_t: torch.Tensor, pred_x0: torch.Tensor, t: torch.Tensor | int, t_prev: torch.Tensor | int,
              alphas_cumprod: torch.Tensor) -> torch.Tensor:
    """x_t, pred_x0 (B, T, D), t > t_prev (ints or (B,) long; t_prev -1: the clean end) ->
    x_{t_prev} (B, T, D) by deterministic DDIM (Song et al. 2021, eta = 0): the noise implied by
    x_t and pred_x0, renoised to t_prev."""
    a, a_prev = _at(alphas_cumprod, t, x_t), _at(alphas_cumprod, t_prev, x_t)
    eps = (x_t - a.sqrt() * pred_x0) / (1 - a).sqrt()
    return a_prev.sqrt() * pred_x0 + (1 - a_prev).sqrt() * eps


@torch.no_grad()
def sample(denoise_fn: DenoiseFn, shape: tuple[int, int, int], alphas_cumprod: torch.Tensor, n_sample_steps: int,
           generator: torch.Generator,
           inpaint: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
    """x0 (B, T, D) of ``shape`` by `n_sample_steps` DDIM steps from Gaussian noise, on the
    generator's device.

    ``inpaint`` = (known (B, T, D), known_mask (B, T, D) bool): before each step the known
    entries of x_t are replaced by the known values noised to t (fresh noise each step), and in
    the returned x0 by the known values themselves (p2f: the past frames).
    """
    device = generator.device
    steps = sampling_steps(len(alphas_cumprod), n_sample_steps).tolist()
    x = torch.randn(shape, generator=generator, device=device)
    for t, t_prev in zip(steps, [*steps[1:], -1], strict=True):
        if inpaint is not None:
            known, known_mask = inpaint
            noise = torch.randn(shape, generator=generator, device=device)
            x = torch.where(known_mask, q_sample(known, t, noise, alphas_cumprod), x)
        pred_x0 = denoise_fn(x, torch.full((shape[0],), t, dtype=torch.long, device=device))
        x = ddim_step(x, pred_x0, t, t_prev, alphas_cumprod)
    if inpaint is not None:
        x = torch.where(inpaint[1], inpaint[0], x)
    return x


def guided(denoise_cond: DenoiseFn, denoise_uncond: DenoiseFn, scale: float) -> DenoiseFn:
    """Classifier-free guidance in x0 space (Ho & Salimans 2022): x0_u + scale (x0_c - x0_u)."""

    def denoise(x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        # lerp gives x0_u at scale 0 and x0_c at scale 1 exactly, and extrapolates beyond
        return torch.lerp(denoise_uncond(x_t, t), denoise_cond(x_t, t), scale)

    return denoise
