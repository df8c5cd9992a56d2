"""The encoders: shapes, unit norm, padding frames ignored, seeded determinism."""

from __future__ import annotations

import pytest
import torch

from pipeline.bench.evaluator.model import PAPER, TINY, Evaluator, InteractionEncoder, TextEncoder

N, L, FEATURES = 3, 12, 10


def _inputs(seed: int = 0):
    generator = torch.Generator().manual_seed(seed)
    frames = torch.randn(N, L, FEATURES, generator=generator)
    mask = torch.zeros(N, L, dtype=torch.bool)
    for i, n in enumerate((12, 7, 1)):
        mask[i, :n] = True
    return torch.randn(N, TINY.sentence_dim, generator=generator), frames, mask


def test_shapes_and_unit_norm():
    torch.manual_seed(0)
    model = Evaluator(FEATURES).eval()
    text, interaction = model(*_inputs())
    assert text.shape == interaction.shape == (N, TINY.embed_dim)
    torch.testing.assert_close(text.norm(dim=1), torch.ones(N))
    torch.testing.assert_close(interaction.norm(dim=1), torch.ones(N))


def test_padding_frames_do_not_change_the_embedding():
    torch.manual_seed(0)
    encoder = InteractionEncoder(FEATURES).eval()
    _, frames, mask = _inputs()
    changed = frames.clone()
    changed[~mask] = 1e3 * torch.randn(int((~mask).sum()), FEATURES)
    torch.testing.assert_close(encoder(changed, mask), encoder(frames, mask))
    # the valid frames do count
    changed[0, 0] += 1.0
    assert not torch.allclose(encoder(changed, mask)[0], encoder(frames, mask)[0])
    # and a clip alone gives the same embedding as in a batch with longer ones
    torch.testing.assert_close(encoder(frames[1:2, :7], mask[1:2, :7]), encoder(frames, mask)[1:2])


def test_text_encoder_is_a_head_over_given_sentence_embeddings():
    torch.manual_seed(0)
    head = TextEncoder()
    sentence = torch.randn(4, TINY.sentence_dim)
    out = head(sentence)
    assert out.shape == (4, TINY.embed_dim)
    assert sum(p.numel() for p in head.parameters() if p.requires_grad) > 0


def test_same_seed_same_embeddings_other_seed_others():
    def run(seed):
        torch.manual_seed(seed)
        return Evaluator(FEATURES).eval()(*_inputs())

    for a, b in zip(run(3), run(3), strict=True):
        assert torch.equal(a, b)
    assert not torch.equal(run(3)[1], run(4)[1])


def test_a_sample_without_valid_frames_is_refused():
    _, frames, mask = _inputs()
    mask[2] = False
    with pytest.raises(ValueError, match="at least one valid frame"):
        InteractionEncoder(FEATURES)(frames, mask)


def test_paper_preset_is_larger_and_consistent():
    assert PAPER.d_model % PAPER.n_heads == 0 and TINY.d_model % TINY.n_heads == 0
    tiny = sum(p.numel() for p in Evaluator(FEATURES, TINY).parameters())
    paper = sum(p.numel() for p in Evaluator(FEATURES, PAPER).parameters())
    assert paper > 20 * tiny


def test_describe_records_what_rebuilds_the_model():
    description = Evaluator(FEATURES, PAPER).describe()
    assert description["feature_dim"] == FEATURES and description["d_model"] == PAPER.d_model
    rebuilt = Evaluator(description.pop("feature_dim"), type(PAPER)(**description))
    assert rebuilt.config == PAPER
