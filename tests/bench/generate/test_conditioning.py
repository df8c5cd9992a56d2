"""Targets and conditions per task on a hand-made batch (SYNTHETIC numbers whose values say
where they came from), the 1-stage switch, the loss weights, and a real dataset's batch."""

from __future__ import annotations

import pytest
import torch

from pipeline.bench.data import task_dataset
from pipeline.bench.generate.conditioning import (
    Condition,
    TargetLayout,
    condition,
    group_weights,
    loss_mask,
    target,
    target_groups,
    target_layout,
)
from pipeline.bench.generate.diffusion import x0_loss

B, T, P, E = 2, 5, 4, 3
WIDTHS = {"human": 6, "object": 9, "contact": 3}  # 2 markers, 6D rotation + translation, 1 eta vector


def _batch() -> dict[str, torch.Tensor]:
    """Group g's entry [b, t, d] = 100 * (group number) + 10 * b + t + d / 100; clip 1 has 3 valid frames."""
    batch = {}
    for k, (g, w) in enumerate(WIDTHS.items(), start=1):
        b, t, d = torch.meshgrid(torch.arange(B), torch.arange(T), torch.arange(w), indexing="ij")
        batch[g] = (100.0 * k + 10 * b + t + d / 100).float()
    batch["mask"] = torch.tensor([[True] * 5, [True, True, True, False, False]])
    batch["bps"] = torch.arange(B * P * 3, dtype=torch.float32).reshape(B, P, 3)
    batch["past"] = torch.tensor([[True, True, False, False, False]] * B)
    return batch


@pytest.mark.parametrize("task, groups", [("t2i", ("human", "object", "contact")),
                                          ("a2i", ("human", "object", "contact")),
                                          ("o2h", ("human", "contact")), ("h2o", ("object", "contact")),
                                          ("p2f", ("human", "object", "contact"))])
def test_target_is_the_generated_groups_then_eta(task, groups):
    batch = _batch()
    layout = target_layout(task, WIDTHS)
    assert layout.groups == groups and layout.n_features == sum(WIDTHS[g] for g in groups)
    x = target(batch, layout)
    assert x.shape == (B, T, layout.n_features)
    for g, part in layout.split(x).items():
        assert torch.equal(part, batch[g])
    # the 1-stage baseline: the same groups without eta, nothing else changed
    one = target_layout(task, WIDTHS, one_stage=True)
    assert one.groups == groups[:-1] and one.n_features == layout.n_features - WIDTHS["contact"]
    assert torch.equal(target(batch, one), x[..., : one.n_features])
    assert target_groups(task, one_stage=True) == one.groups


def test_slices_and_weights_feed_the_x0_loss():
    """An error of 1 in eta alone costs eta's weight; in the object alone, the object's."""
    batch = _batch()
    layout = target_layout("t2i", WIDTHS)
    weights = group_weights(layout, object_weight=0.9, contact_weight=0.5)
    assert weights == {"human": 1.0, "object": 0.9, "contact": 0.5}
    assert group_weights(target_layout("h2o", WIDTHS), 0.5, 0.5) == {"object": 0.5, "contact": 0.5}
    x = target(batch, layout)
    for g, w in (("contact", 0.5), ("object", 0.9), ("human", 1.0)):
        pred = x.clone()
        pred[..., layout.slices[g]] += 1.0
        total, parts = x0_loss(pred, x, batch["mask"], layout.slices, weights)
        assert total.item() == pytest.approx(w)
        assert parts[g].item() == pytest.approx(1.0) and sum(p.item() for p in parts.values()) == pytest.approx(1.0)


def test_text_tasks_take_the_sentence_and_every_task_the_bps():
    batch = _batch()
    sentence = torch.randn(B, E)
    for task in ("t2i", "a2i"):
        cond = condition(task, batch, target_layout(task, WIDTHS), sentence)
        assert torch.equal(cond.text, sentence) and cond.frames is None and cond.known is None
        assert torch.equal(cond.shape, batch["bps"].reshape(B, 3 * P))
        assert cond.dims() == {"cond_dim": E, "seq_cond_dim": None, "shape_dim": 3 * P}
        with pytest.raises(ValueError, match=f"{task} condition: a sentence embedding is needed"):
            condition(task, batch, target_layout(task, WIDTHS))
    for task in ("o2h", "h2o", "p2f"):
        assert torch.equal(condition(task, batch, target_layout(task, WIDTHS)).shape, batch["bps"].reshape(B, -1))
        with pytest.raises(ValueError, match="not a condition"):
            condition(task, batch, target_layout(task, WIDTHS), sentence)


@pytest.mark.parametrize("task, given", [("o2h", "object"), ("h2o", "human")])
def test_o2h_and_h2o_are_given_the_other_side_per_frame(task, given):
    batch = _batch()
    cond = condition(task, batch, target_layout(task, WIDTHS))
    assert cond.text is None and cond.known is None
    assert cond.dims() == {"cond_dim": None, "seq_cond_dim": WIDTHS[given], "shape_dim": 3 * P}
    assert torch.equal(cond.frames[0], batch[given][0])
    assert torch.equal(cond.frames[1, :3], batch[given][1, :3])
    assert bool((cond.frames[1, 3:] == 0).all())  # padding is zero, not the group's values there
    assert torch.equal(loss_mask(task, batch), batch["mask"])


def test_p2f_knows_its_past_frames_relative_to_the_last_one():
    batch = _batch()
    layout = target_layout("p2f", WIDTHS)
    x = target(batch, layout)
    D = layout.n_features
    cond = condition("p2f", batch, layout)
    # the model generates x - (the last past frame, frame 1): entry t - 1 in every column here
    assert torch.equal(cond.origin, x[:, 1:2])
    relative = cond.relative(x)
    assert torch.allclose(relative, (torch.arange(T) - 1.0)[None, :, None].expand(B, T, D))
    assert torch.equal(cond.absolute(relative), x)
    assert cond.text is None and torch.equal(cond.known[:, :2], relative[:, :2])
    assert cond.known_mask.shape == x.shape
    assert bool(cond.known_mask[:, :2].all()) and not bool(cond.known_mask[:, 2:].any())
    # per frame: the past frames' change, zero on the future ones; the past flag; the last past
    # frame; the constant-velocity continuation (frame t: (t - 1) x the last step of 1)
    assert cond.frames.shape == (B, T, 3 * D + 1)
    past, flag, origin, ahead = cond.frames.split([D, 1, D, D], dim=-1)
    assert torch.equal(past[:, :2], relative[:, :2]) and bool((past[:, 2:] == 0).all())
    assert torch.equal(flag[..., 0], batch["past"].float())
    assert torch.equal(origin[0], x[0, 1:2].expand(T, D)) and bool((origin[1, 3:] == 0).all())  # padding: 0
    assert torch.allclose(ahead[0], relative[0].clamp(min=0))  # linear motion: the continuation is exact
    # the loss counts the valid future frames only
    assert loss_mask("p2f", batch).tolist() == [[False, False, True, True, True], [False, False, True, False, False]]
    # a 1-stage p2f knows its past motion without eta
    one = condition("p2f", batch, target_layout("p2f", WIDTHS, one_stage=True))
    assert one.known.shape[-1] == layout.n_features - WIDTHS["contact"]
    part = one.rows(slice(1, 2))
    assert isinstance(part, Condition) and torch.equal(part.known, one.known[1:2])
    assert torch.equal(part.origin, one.origin[1:2])
    # the other tasks generate x itself
    o2h = condition("o2h", batch, target_layout("o2h", WIDTHS))
    assert o2h.origin is None and o2h.relative(x) is x and o2h.absolute(x) is x


def test_layout_errors_name_what_was_expected():
    with pytest.raises(ValueError, match="unknown|expected one of"):
        target_groups("dance")
    with pytest.raises(ValueError, match=r"lack the groups \['contact'\]"):
        target_layout("t2i", {"human": 6, "object": 9})
    with pytest.raises(ValueError, match=r"lack the groups \['object'\]"):
        target_layout("o2h", {"human": 6, "contact": 3})  # o2h is given the object
    layout = target_layout("t2i", WIDTHS)
    with pytest.raises(ValueError, match="17 features; expected 18"):
        layout.split(torch.zeros(1, 1, 17))
    assert TargetLayout.from_dict(layout.as_dict()) == layout


@pytest.mark.parametrize("task", ["t2i", "o2h", "h2o", "p2f"])
def test_a_release_batch_conditions_with_the_release_widths(release, task):
    """On the SYNTHETIC release: 77 markers (231), the object (9), eta for 77 markers and the
    ground point (234), the object's BPS code (64 points here) as the release stores it."""
    dataset = task_dataset(task, release, "train")
    items = [dataset[i] for i in range(2)]
    batch = torch.utils.data.default_collate(items)
    layout = target_layout(task, {g: batch[g].shape[-1] for g in ("human", "object", "contact")})
    sentence = torch.zeros(2, 8) if task == "t2i" else None
    cond = condition(task, batch, layout, sentence)
    widths = {"human": 231, "object": 9, "contact": 234}
    assert layout.n_features == sum(widths[g] for g in layout.groups)
    assert torch.equal(cond.shape[1], torch.as_tensor(dataset.bps[items[1]["object_id"]]).reshape(-1))
    assert cond.shape.shape == (2, 64 * 3)
    if task in ("o2h", "h2o"):
        assert cond.frames.shape == (2, dataset.spec.length, widths["object" if task == "o2h" else "human"])
    if task == "p2f":
        assert int(cond.known_mask[0, :, 0].sum()) == dataset.spec.past == 10
