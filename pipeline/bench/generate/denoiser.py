"""The MDM-style denoiser (Tevet et al. 2023): a transformer encoder that predicts x0 from x_t.

The timestep, plus the vector condition (a sentence embedding) and the object's shape code
(its BPS), is one token ahead of the frame tokens; a per-frame condition (object motion + BPS for o2h, human motion for h2o) is
concatenated to each frame of x_t before the input projection. The vector condition is
dropped at random in training (``cond_drop``) so that one model also predicts
unconditionally, for classifier-free guidance (`pipeline.bench.generate.diffusion.guided`);
the shape code is never dropped (guidance is on the text, not on which object moves).
"""

from __future__ import annotations

import torch
from torch import nn

from pipeline.bench.evaluator.model import sinusoidal_positions


class Denoiser(nn.Module):
    """x_t (B, T, D), t (B,) long, mask (B, T) bool (True: a valid frame), cond (B, C),
    seq_cond (B, T, S), shape (B, P), drop_cond (B,) bool -> pred_x0 (B, T, D). Padding frames
    are not attended to; their outputs mean nothing."""

    def __init__(self, n_features: int, latent: int = 128, layers: int = 2, heads: int = 4, ff: int | None = None,
                 dropout: float = 0.1, cond_dim: int | None = None, seq_cond_dim: int | None = None,
                 max_frames: int = 300, cond_drop: float = 0.1, shape_dim: int | None = None):
        super().__init__()
        self.cond_dim, self.seq_cond_dim, self.max_frames, self.cond_drop = cond_dim, seq_cond_dim, max_frames, cond_drop
        self.shape_dim = shape_dim
        self.input = nn.Linear(n_features + (seq_cond_dim or 0), latent)
        self.timestep = nn.Sequential(nn.Linear(latent, latent), nn.SiLU(), nn.Linear(latent, latent))
        self.condition = nn.Linear(cond_dim, latent) if cond_dim is not None else None
        self.shape = nn.Linear(shape_dim, latent) if shape_dim is not None else None
        self.positions = nn.Parameter(0.02 * torch.randn(max_frames + 1, latent))  # token 0: the timestep
        layer = nn.TransformerEncoderLayer(latent, heads, 2 * latent if ff is None else ff, dropout,
                                           activation="gelu", batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.output = nn.Linear(latent, n_features)
        # zero: an untrained model predicts x0 = 0, the train split's mean (p2f: no change since
        # the last past frame), and training moves it from there rather than from random outputs
        nn.init.zeros_(self.output.weight)
        nn.init.zeros_(self.output.bias)

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, mask: torch.Tensor, cond: torch.Tensor | None = None,
                seq_cond: torch.Tensor | None = None, drop_cond: torch.Tensor | None = None,
                shape: torch.Tensor | None = None) -> torch.Tensor:
        """``drop_cond`` None: dropped with probability ``cond_drop`` in training, kept in eval."""
        given = {"cond": cond, "seq_cond": seq_cond, "shape": shape}
        built = {"cond": self.cond_dim, "seq_cond": self.seq_cond_dim, "shape": self.shape_dim}
        if any((given[k] is None) != (built[k] is None) for k in given):
            raise ValueError("Denoiser: built for " + ", ".join(f"{k}_dim={v}" for k, v in built.items()) + "; got "
                             + ", ".join(f"{k} {None if v is None else tuple(v.shape)}" for k, v in given.items()))
        n_frames = x_t.shape[1]
        if n_frames > self.max_frames:
            raise ValueError(f"Denoiser: {n_frames} frames, more than max_frames={self.max_frames}")
        latent = self.input.out_features
        # MDM's timestep embedding: the fixed sine table, read at the timesteps, through an MLP
        token = self.timestep(sinusoidal_positions(int(t.max()) + 1, latent).to(x_t)[t])
        if self.condition is not None:
            if drop_cond is None:
                drop_cond = (torch.rand(len(cond), device=cond.device) < self.cond_drop if self.training
                             else torch.zeros(len(cond), dtype=torch.bool, device=cond.device))
            token = token + self.condition(cond * (~drop_cond).to(cond)[:, None])
        if self.shape is not None:
            token = token + self.shape(shape)
        frames = self.input(x_t if seq_cond is None else torch.cat([x_t, seq_cond], dim=-1))
        x = torch.cat([token[:, None], frames], dim=1) + self.positions[: n_frames + 1]
        padding = torch.cat([torch.zeros_like(mask[:, :1]), ~mask], dim=1)
        return self.output(self.encoder(x, src_key_padding_mask=padding)[:, 1:])
