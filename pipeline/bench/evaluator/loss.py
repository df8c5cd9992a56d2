"""Symmetric InfoNCE between text and interaction embeddings (TMR, Petrovich et al. 2023).

In a batch of B pairs, text i must pick interaction i among the B interactions and
interaction i text i among the B texts. Pairs whose texts say nearly the same thing are
not negatives of each other: a negative whose text has a frozen sentence-embedding cosine
above ``threshold`` to the positive's text is left out of the softmax denominator.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from pipeline.text.embedding import cosine_similarity

TEMPERATURE = 0.1
DUPLICATE_COSINE = 0.6


def near_duplicates(sentence: torch.Tensor | np.ndarray, threshold: float = DUPLICATE_COSINE) -> torch.Tensor:
    """(B,B) bool: True where pair i != j has sentence-embedding cosine > ``threshold``, from
    the frozen Sentence-BERT embeddings sentence (B,E) of the batch's texts."""
    sentence = sentence.detach().cpu().numpy() if isinstance(sentence, torch.Tensor) else sentence
    duplicate = torch.from_numpy(cosine_similarity(sentence, sentence) > threshold)
    duplicate.fill_diagonal_(False)
    return duplicate


def info_nce(text: torch.Tensor, interaction: torch.Tensor, temperature: float = TEMPERATURE,
             excluded: torch.Tensor | None = None) -> torch.Tensor:
    """Symmetric InfoNCE () of paired embeddings text (B,D), interaction (B,D), each L2-normalised
    here: the mean of the text -> interaction and interaction -> text cross-entropies of the
    cosine logits / ``temperature``. ``excluded`` (B,B) bool, symmetric: negatives left out of
    both denominators (its diagonal is ignored, a positive is always kept)."""
    if text.ndim != 2 or text.shape != interaction.shape:
        raise ValueError(f"info_nce: text and interaction must have the same shape (B,D), got "
                         f"{tuple(text.shape)} and {tuple(interaction.shape)}")
    logits = F.normalize(text, dim=1) @ F.normalize(interaction, dim=1).T / temperature
    if excluded is not None:
        off_diagonal = ~torch.eye(len(logits), dtype=torch.bool, device=logits.device)
        logits = logits.masked_fill(excluded.to(logits.device) & off_diagonal, float("-inf"))
    target = torch.arange(len(logits), device=logits.device)
    return (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target)) / 2


def text_interaction_loss(text: torch.Tensor, interaction: torch.Tensor, sentence: torch.Tensor | np.ndarray,
                          temperature: float = TEMPERATURE, threshold: float = DUPLICATE_COSINE) -> torch.Tensor:
    """`info_nce` of text (B,D), interaction (B,D) with the near-duplicates of the frozen
    sentence embeddings sentence (B,E) masked out of the negatives."""
    return info_nce(text, interaction, temperature, near_duplicates(sentence, threshold))
