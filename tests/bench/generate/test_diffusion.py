"""The diffusion math: the cosine schedule's closed form, noising, the masked group loss,
DDIM's exactness under a perfect x0, inpainting and guidance."""

from __future__ import annotations

import math

import pytest
import torch

from pipeline.bench.generate.diffusion import (
    cosine_schedule,
    ddim_step,
    guided,
    q_sample,
    sample,
    sampling_steps,
    x0_loss,
)

B, T, D = 3, 7, 5


def test_cosine_schedule_falls_from_one_to_zero_by_the_closed_form():
    n, s = 1000, 0.008
    a = cosine_schedule(n, s)
    assert a.shape == (n,) and a.dtype == torch.float64
    assert bool((a[1:] < a[:-1]).all())
    assert a[0] > 0.9999 and a[-1] < 1e-4 and a[-1] > 0

    def f(t):
        return math.cos((t / n + s) / (1 + s) * math.pi / 2) ** 2

    for t in (0, 10, 250, 500, 900):  # the betas are clipped only at the very end
        assert a[t].item() == pytest.approx(f(t + 1) / f(0), rel=1e-9)
    betas = 1 - a[1:] / a[:-1]
    assert betas.max().item() == pytest.approx(0.999)


def test_q_sample_mixes_signal_and_noise_by_alphas_cumprod():
    g = torch.Generator().manual_seed(0)
    x0, noise = torch.randn(B, T, D, generator=g), torch.randn(B, T, D, generator=g)
    a = torch.tensor([1.0, 0.0, 0.25], dtype=torch.float64)
    t = torch.tensor([0, 1, 2])
    out = q_sample(x0, t, noise, a)
    torch.testing.assert_close(out[0], x0[0])
    torch.testing.assert_close(out[1], noise[1])
    torch.testing.assert_close(out[2], 0.5 * x0[2] + math.sqrt(0.75) * noise[2])


def test_x0_loss_weights_groups_over_valid_frames_only():
    pred = torch.zeros(1, 2, 3)
    x0 = torch.tensor([[[1.0, 2.0, 2.0], [9.0, 9.0, 9.0]]])
    mask = torch.tensor([[True, False]])
    slices, weights = {"human": slice(0, 1), "contact": slice(1, 3)}, {"human": 1.0, "contact": 0.5}
    total, losses = x0_loss(pred, x0, mask, slices, weights)
    assert losses["human"].item() == pytest.approx(1.0) and losses["contact"].item() == pytest.approx(4.0)
    assert total.item() == pytest.approx(1.0 + 0.5 * 4.0)
    changed = x0.clone()
    changed[0, 1] = -100.0
    assert x0_loss(pred, changed, mask, slices, weights)[0].item() == pytest.approx(3.0)
    # a valid frame does count
    assert x0_loss(pred, x0, torch.tensor([[True, True]]), slices, weights)[0].item() > 3.0


def test_x0_loss_has_gradients():
    pred = torch.randn(B, T, D, requires_grad=True)
    total, _ = x0_loss(pred, torch.randn(B, T, D), torch.ones(B, T, dtype=torch.bool),
                       {"human": slice(0, 2), "object": slice(2, 5)}, {"human": 1.0, "object": 0.9})
    total.backward()
    assert pred.grad is not None and bool((pred.grad != 0).all())


def test_sampling_steps_are_distinct_descending_and_end_at_zero():
    steps = sampling_steps(1000, 50)
    assert steps.shape == (50,) and steps.dtype == torch.long
    assert steps[0] == 999 and steps[-1] == 0
    assert bool((steps[1:] < steps[:-1]).all())
    assert len(set(steps.tolist())) == 50
    assert sampling_steps(10, 10).tolist() == list(range(9, -1, -1))
    with pytest.raises(ValueError):
        sampling_steps(10, 11)


def test_ddim_step_moves_along_the_noise_of_x_t():
    a = cosine_schedule(100)
    g = torch.Generator().manual_seed(1)
    x0, eps = torch.randn(B, T, D, generator=g, dtype=torch.float64), torch.randn(B, T, D, generator=g,
                                                                                 dtype=torch.float64)
    x_t = q_sample(x0, 80, eps, a)
    torch.testing.assert_close(ddim_step(x_t, x0, 80, 30, a), q_sample(x0, 30, eps, a))
    torch.testing.assert_close(ddim_step(x_t, x0, torch.full((B,), 80), torch.full((B,), 30), a),
                               q_sample(x0, 30, eps, a))
    torch.testing.assert_close(ddim_step(x_t, x0, 80, -1, a), x0)


def test_sample_with_the_true_x0_returns_it_on_one_noise_trajectory():
    a = cosine_schedule(1000)
    x0 = torch.randn(B, T, D, generator=torch.Generator().manual_seed(2))
    seen = []

    def oracle(x_t, t):
        assert t.shape == (B,) and t.dtype == torch.long
        seen.append((x_t, int(t[0])))
        return x0

    out = sample(oracle, (B, T, D), a, 20, torch.Generator().manual_seed(3))
    assert torch.equal(out, x0)
    assert [t for _, t in seen] == sampling_steps(1000, 20).tolist()
    # DDIM keeps the noise implied at the first step all the way down
    implied = [(x - a[t].sqrt().float() * x0) / (1 - a[t]).sqrt().float() for x, t in seen]
    for eps in implied[1:]:
        torch.testing.assert_close(eps, implied[0], atol=1e-3, rtol=1e-3)


def test_sample_is_seeded():
    a = cosine_schedule(100)

    def shrink(x_t, t):
        return 0.5 * x_t

    def run(seed):
        return sample(shrink, (B, T, D), a, 10, torch.Generator().manual_seed(seed))

    assert torch.equal(run(4), run(4)) and not torch.equal(run(4), run(5))


def test_inpainting_gives_back_the_known_entries_and_noises_them_to_t():
    a = cosine_schedule(1000)
    g = torch.Generator().manual_seed(5)
    known = torch.randn(B, T, D, generator=g)
    known_mask = torch.zeros(B, T, D, dtype=torch.bool)
    known_mask[:, :3] = True  # the past frames
    seen = []

    def shrink(x_t, t):
        seen.append((x_t.clone(), int(t[0])))
        return 0.5 * x_t

    out = sample(shrink, (B, T, D), a, 10, torch.Generator().manual_seed(6), inpaint=(known, known_mask))
    assert torch.equal(out[known_mask], known[known_mask])
    assert not torch.allclose(out[~known_mask], known[~known_mask])
    # at the last step (t = 0) the known entries of x_t are the known values barely noised
    x_last, t_last = seen[-1]
    assert t_last == 0
    torch.testing.assert_close(x_last[known_mask], known[known_mask], atol=0.1, rtol=0)
    # at the first (t = 999) they are nearly pure noise
    assert (seen[0][0][known_mask] - known[known_mask]).abs().mean() > 0.5


def test_guidance_interpolates_the_two_predictions_in_x0_space():
    x_t, t = torch.randn(B, T, D), torch.zeros(B, dtype=torch.long)
    cond, uncond = torch.randn(B, T, D), torch.randn(B, T, D)

    def denoise_cond(x, step):
        return cond

    def denoise_uncond(x, step):
        return uncond

    assert torch.equal(guided(denoise_cond, denoise_uncond, 1.0)(x_t, t), cond)
    assert torch.equal(guided(denoise_cond, denoise_uncond, 0.0)(x_t, t), uncond)
    torch.testing.assert_close(guided(denoise_cond, denoise_uncond, 2.5)(x_t, t), uncond + 2.5 * (cond - uncond))
