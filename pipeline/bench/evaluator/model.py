"""The evaluator's two encoders, both ending in L2-normalised ``embed_dim`` embeddings.

`TextEncoder` is a trainable MLP head over frozen Sentence-BERT sentence embeddings, given
precomputed (the transformer never runs in the training loop). `InteractionEncoder` is a
transformer encoder over per-frame features (`pipeline.bench.evaluator.features`), masked
mean-pooled over the valid frames.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

SENTENCE_DIM = 384  # all-MiniLM-L6-v2 (pipeline.text.embedding)


@dataclass(frozen=True)
class EvaluatorConfig:
    d_model: int = 64
    n_layers: int = 2
    n_heads: int = 4
    ff_dim: int = 128  # the transformer's feed-forward width
    embed_dim: int = 128  # the shared text / interaction embedding
    text_hidden: int = 256  # the text head's hidden width
    dropout: float = 0.0
    sentence_dim: int = SENTENCE_DIM


TINY = EvaluatorConfig()
# TMR's encoder size (latent 256, 6 layers, 4 heads, feed-forward 1024): 5.1 M parameters
# against TINY's 0.21 M, plus the input projection (d_model x (3P + 240) per frame). Timed on
# the fixture release (22 train clips of 300 frames, batch 32, one CPU thread): an epoch 7.5 s
# against TINY's 0.4 s (19x), i.e. about 1 h per epoch of the full InterAct on one thread:
# a GPU job, not a CI one.
PAPER = EvaluatorConfig(d_model=256, n_layers=6, n_heads=4, ff_dim=1024, embed_dim=256, text_hidden=512,
                        dropout=0.1)
PRESETS = {"tiny": TINY, "paper": PAPER}  # the evaluator.preset param


class TextEncoder(nn.Module):
    """sentence (N, sentence_dim) -> (N, embed_dim), unit norm."""

    def __init__(self, config: EvaluatorConfig = TINY):
        super().__init__()
        self.head = nn.Sequential(nn.Linear(config.sentence_dim, config.text_hidden), nn.GELU(),
                                  nn.Linear(config.text_hidden, config.embed_dim))

    def forward(self, sentence: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.head(sentence), dim=-1)


def sinusoidal_positions(length: int, dim: int) -> torch.Tensor:
    """(length, dim) fixed sine / cosine frame positions (Vaswani et al. 2017)."""
    position = torch.arange(length, dtype=torch.float32)[:, None]
    frequency = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    out = torch.zeros(length, dim)
    out[:, 0::2] = torch.sin(position * frequency)
    out[:, 1::2] = torch.cos(position * frequency[: dim // 2])
    return out


class InteractionEncoder(nn.Module):
    """frames (N, L, feature_dim), mask (N, L) bool (True: a valid frame, at least one per row)
    -> (N, embed_dim), unit norm. Padding frames are neither attended to nor pooled."""

    def __init__(self, feature_dim: int, config: EvaluatorConfig = TINY):
        super().__init__()
        self.project = nn.Linear(feature_dim, config.d_model)
        layer = nn.TransformerEncoderLayer(config.d_model, config.n_heads, config.ff_dim, config.dropout,
                                           activation="gelu", batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, config.n_layers, enable_nested_tensor=False)
        self.out = nn.Linear(config.d_model, config.embed_dim)

    def forward(self, frames: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        if not bool(mask.any(dim=1).all()):
            raise ValueError("InteractionEncoder: every sample needs at least one valid frame (mask row all False)")
        x = self.project(frames) + sinusoidal_positions(frames.shape[1], self.project.out_features).to(frames)
        x = self.encoder(x, src_key_padding_mask=~mask)
        weight = mask.to(x.dtype)[..., None]
        pooled = (x * weight).sum(dim=1) / weight.sum(dim=1)
        return F.normalize(self.out(pooled), dim=-1)


class Evaluator(nn.Module):
    """Both encoders, so that one state_dict is the checkpoint."""

    def __init__(self, feature_dim: int, config: EvaluatorConfig = TINY):
        super().__init__()
        self.config, self.feature_dim = config, feature_dim
        self.text = TextEncoder(config)
        self.interaction = InteractionEncoder(feature_dim, config)

    def forward(self, sentence: torch.Tensor, frames: torch.Tensor, mask: torch.Tensor):
        """(text (N, embed_dim), interaction (N, embed_dim)) embeddings."""
        return self.text(sentence), self.interaction(frames, mask)

    def describe(self) -> dict:
        """What a checkpoint must record to be rebuilt: the config and the input width."""
        return {**asdict(self.config), "feature_dim": self.feature_dim}
