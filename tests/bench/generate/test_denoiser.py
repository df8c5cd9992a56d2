"""The denoiser: shapes, padding frames ignored, a dropped condition is a zero one, seeded
determinism, and that it can fit a few sequences."""

from __future__ import annotations

import pytest
import torch

from pipeline.bench.generate.denoiser import Denoiser
from pipeline.bench.generate.diffusion import cosine_schedule, q_sample

B, T, D, C, S = 3, 10, 6, 8, 4


def _inputs(seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    mask = torch.zeros(B, T, dtype=torch.bool)
    for i, n in enumerate((10, 6, 1)):
        mask[i, :n] = True
    return (torch.randn(B, T, D, generator=g), torch.tensor([0, 500, 999]), mask, torch.randn(B, C, generator=g),
            torch.randn(B, T, S, generator=g))


def _trained_like(model: Denoiser) -> Denoiser:
    """The model with a random output layer (it starts at zero), so that its inputs show."""
    torch.nn.init.normal_(model.output.weight, std=0.1)
    return model


def _model(**kwargs):
    torch.manual_seed(0)
    return _trained_like(Denoiser(D, latent=32, layers=2, heads=4, cond_dim=C, seq_cond_dim=S, max_frames=T,
                                  **kwargs)).eval()


def test_shape_and_unused_conditions():
    x_t, t, mask, cond, seq_cond = _inputs()
    assert _model()(x_t, t, mask, cond, seq_cond).shape == (B, T, D)
    torch.manual_seed(0)
    plain = _trained_like(Denoiser(D, latent=32, max_frames=T)).eval()
    assert plain(x_t, t, mask).shape == (B, T, D)
    with pytest.raises(ValueError):
        plain(x_t, t, mask, cond)
    with pytest.raises(ValueError):
        _model()(x_t, t, mask, cond)  # built with a per-frame condition
    with pytest.raises(ValueError):
        plain(torch.randn(1, T + 1, D), t[:1], torch.ones(1, T + 1, dtype=torch.bool))


def test_padding_frames_do_not_change_the_valid_frames():
    model = _model()
    x_t, t, mask, cond, seq_cond = _inputs()
    reference = model(x_t, t, mask, cond, seq_cond)
    changed_x, changed_seq = x_t.clone(), seq_cond.clone()
    changed_x[~mask] = 1e3 * torch.randn(int((~mask).sum()), D)
    changed_seq[~mask] = -1e3
    out = model(changed_x, t, mask, cond, seq_cond)
    torch.testing.assert_close(out[mask], reference[mask])
    torch.testing.assert_close(model(x_t, t, mask, cond, changed_seq)[mask], reference[mask])
    # a valid frame does count, for the other valid frames too
    changed_x = x_t.clone()
    changed_x[0, 0] += 1.0
    assert not torch.allclose(model(changed_x, t, mask, cond, seq_cond)[0, 1:], reference[0, 1:])
    # and a clip alone gives what it gives in a batch with longer ones
    torch.testing.assert_close(model(x_t[1:2, :6], t[1:2], mask[1:2, :6], cond[1:2], seq_cond[1:2, :6]),
                               reference[1:2, :6])


def test_timestep_and_conditions_count():
    model = _model()
    x_t, t, mask, cond, seq_cond = _inputs()
    reference = model(x_t, t, mask, cond, seq_cond)
    assert not torch.allclose(model(x_t, t.flip(0), mask, cond, seq_cond)[mask], reference[mask])
    assert not torch.allclose(model(x_t, t, mask, cond + 1, seq_cond)[mask], reference[mask])
    assert not torch.allclose(model(x_t, t, mask, cond, seq_cond + 1)[mask], reference[mask])


def test_a_dropped_condition_is_a_zero_condition():
    model = _model()
    x_t, t, mask, cond, seq_cond = _inputs()
    drop = torch.tensor([True, False, True])
    dropped = model(x_t, t, mask, cond, seq_cond, drop_cond=drop)
    zeroed = model(x_t, t, mask, torch.where(drop[:, None], 0.0, cond), seq_cond)
    torch.testing.assert_close(dropped, zeroed)
    assert not torch.allclose(dropped[0], model(x_t, t, mask, cond, seq_cond)[0])
    # in eval mode nothing is dropped unless asked
    torch.testing.assert_close(model(x_t, t, mask, cond, seq_cond),
                               model(x_t, t, mask, cond, seq_cond, drop_cond=torch.zeros(B, dtype=torch.bool)))


def test_training_drops_the_condition_at_the_given_rate():
    model = _model(cond_drop=1.0, dropout=0.0).train()
    x_t, t, mask, cond, seq_cond = _inputs()
    torch.testing.assert_close(model(x_t, t, mask, cond, seq_cond), model(x_t, t, mask, torch.zeros_like(cond), seq_cond))
    model.cond_drop = 0.0
    assert not torch.allclose(model(x_t, t, mask, cond, seq_cond), model(x_t, t, mask, torch.zeros_like(cond), seq_cond))


def test_same_seed_same_model_other_seed_other():
    x_t, t, mask, cond, seq_cond = _inputs()

    def run(seed):
        torch.manual_seed(seed)
        model = _trained_like(Denoiser(D, latent=32, cond_dim=C, seq_cond_dim=S, max_frames=T)).eval()
        return model(x_t, t, mask, cond, seq_cond)

    assert torch.equal(run(3), run(3)) and not torch.allclose(run(3), run(4))


def test_fits_four_sequences():
    """Trained 150 steps on 4 fixed sequences, each with its own condition vector, at random
    timesteps, it predicts their x0 from x_t far better than their mean does, from nearly
    clean x_t (t = 0) to nearly pure noise (t = 99, where only the condition tells them apart)."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(7)
    n, frames, features = 4, 8, 6
    x0, cond = torch.randn(n, frames, features, generator=g), torch.eye(n)
    mask = torch.ones(n, frames, dtype=torch.bool)
    a = cosine_schedule(100)
    model = Denoiser(features, latent=32, layers=1, heads=4, dropout=0.0, cond_dim=n, max_frames=frames, cond_drop=0.0)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(150):
        t = torch.randint(0, 100, (n,), generator=g)
        x_t = q_sample(x0, t, torch.randn(x0.shape, generator=g), a)
        loss = ((model(x_t, t, mask, cond) - x0) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    model.eval()
    with torch.no_grad():
        errors = []
        for t_value in (0, 50, 99):
            t = torch.full((n,), t_value)
            x_t = q_sample(x0, t, torch.randn(x0.shape, generator=g), a)
            errors.append(((model(x_t, t, mask, cond) - x0) ** 2).mean().item())
    variance = x0.var(dim=0, unbiased=False).mean().item()
    assert max(errors) < 0.3 * variance, (errors, variance)


def test_the_shape_code_counts_and_is_never_dropped():
    x_t, t, mask, cond, seq_cond = _inputs()
    shape = torch.randn(B, 12, generator=torch.Generator().manual_seed(1))
    torch.manual_seed(0)
    model = _trained_like(Denoiser(D, latent=32, cond_dim=C, seq_cond_dim=S, shape_dim=12, max_frames=T)).eval()
    reference = model(x_t, t, mask, cond, seq_cond, shape=shape)
    assert not torch.allclose(model(x_t, t, mask, cond, seq_cond, shape=shape + 1)[mask], reference[mask])
    # dropping the text leaves the shape: the dropped output still depends on it
    drop = torch.ones(B, dtype=torch.bool)
    dropped = model(x_t, t, mask, cond, seq_cond, drop_cond=drop, shape=shape)
    torch.testing.assert_close(dropped, model(x_t, t, mask, torch.zeros_like(cond), seq_cond, shape=shape))
    assert not torch.allclose(dropped, model(x_t, t, mask, cond, seq_cond, drop_cond=drop, shape=torch.zeros_like(shape)))
    with pytest.raises(ValueError, match="shape_dim=12"):
        model(x_t, t, mask, cond, seq_cond)
