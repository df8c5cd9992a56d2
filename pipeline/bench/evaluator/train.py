"""Training the evaluator (a plain Adam loop) and its retrieval scores.

An item is (sentence embedding (E,), frames (L, F), mask (L,) bool), as
`pipeline.bench.evaluator.features.training_item` builds it; all items share L and F.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch

from pipeline.bench.evaluator.loss import DUPLICATE_COSINE, TEMPERATURE, text_interaction_loss
from pipeline.bench.evaluator.model import TINY, Evaluator, EvaluatorConfig
from pipeline.bench.metrics.retrieval import R_PRECISION_BATCH, r_precision

Item = tuple[np.ndarray, np.ndarray, np.ndarray]


def stacked(items: Sequence[Item]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Items -> sentence (N, E) float32, frames (N, L, F) float32, mask (N, L) bool."""
    if len(items) == 0:
        raise ValueError("evaluator: no items (an empty split?)")
    sentence, frames, mask = zip(*items, strict=True)
    return (torch.as_tensor(np.stack(sentence), dtype=torch.float32),
            torch.as_tensor(np.stack(frames), dtype=torch.float32), torch.as_tensor(np.stack(mask), dtype=torch.bool))


def train_evaluator(train_items: Sequence[Item], config: EvaluatorConfig = TINY, seed: int = 0, epochs: int = 10,
                    batch_size: int = 32, log: Callable[[int, float], None] | None = None, *,
                    learning_rate: float = 1e-3, temperature: float = TEMPERATURE,
                    threshold: float = DUPLICATE_COSINE) -> tuple[dict[str, torch.Tensor], list[float]]:
    """(state_dict of an `Evaluator`, the mean training loss of each epoch).

    The same items, config and seed give the same weights (on the same device and torch
    build). Batches are drawn by a seeded shuffle each epoch; a last batch of one item (no
    negatives) is skipped. ``log(epoch, loss)`` is called after each epoch.
    """
    sentence, frames, mask = stacked(train_items)
    if batch_size < 2 or len(sentence) < 2:
        raise ValueError(f"evaluator: need batch_size >= 2 and >= 2 items for negatives, got batch_size={batch_size}"
                         f", {len(sentence)} items")
    torch.manual_seed(seed)
    model = Evaluator(frames.shape[2], config)
    optimiser = torch.optim.Adam(model.parameters(), lr=learning_rate)
    shuffle = torch.Generator().manual_seed(seed)
    history = []
    model.train()
    for epoch in range(epochs):
        order = torch.randperm(len(sentence), generator=shuffle)
        losses, weights = [], []
        for rows in order.split(batch_size):
            if len(rows) < 2:
                continue
            text, interaction = model(sentence[rows], frames[rows], mask[rows])
            loss = text_interaction_loss(text, interaction, sentence[rows], temperature, threshold)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            losses.append(float(loss.detach()))
            weights.append(len(rows))
        history.append(float(np.average(losses, weights=weights)))
        if log is not None:
            log(epoch, history[-1])
    return model.state_dict(), history


@torch.no_grad()
def embed(model: Evaluator, items: Sequence[Item], batch_size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """(text (N, embed_dim), interaction (N, embed_dim)) embeddings of items, in eval mode."""
    sentence, frames, mask = stacked(items)
    model.eval()
    text, interaction = [], []
    for rows in torch.arange(len(sentence)).split(batch_size):
        t, m = model(sentence[rows], frames[rows], mask[rows])
        text.append(t.numpy())
        interaction.append(m.numpy())
    return np.concatenate(text), np.concatenate(interaction)


def retrieval_scores(text_emb: np.ndarray, inter_emb: np.ndarray, batch: int = R_PRECISION_BATCH) -> dict[str, float]:
    """R@1/2/3 text -> interaction of paired embeddings text_emb (N,D), inter_emb (N,D):
    R-Precision in batches of ``batch`` (pipeline.bench.metrics.retrieval)."""
    top = r_precision(np.asarray(text_emb), np.asarray(inter_emb), top_k=3, batch_size=batch)
    return {f"R@{k}": float(top[k - 1]) for k in (1, 2, 3)}
