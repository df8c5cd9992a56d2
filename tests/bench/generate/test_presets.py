"""The generator presets: the paper's sizes, the loss weights per task, and refused settings."""

from __future__ import annotations

from dataclasses import asdict, replace

import pytest

from pipeline.bench.generate.presets import PAPER, PRESETS, TINY, GeneratorConfig


def test_the_paper_preset_has_the_papers_sizes_and_tiny_is_smaller():
    assert PRESETS == {"tiny": TINY, "paper": PAPER}
    assert (PAPER.latent, PAPER.layers, PAPER.heads, PAPER.ff, PAPER.diffusion_steps) == (512, 8, 4, 1024, 1000)
    assert TINY.diffusion_steps == 1000 and TINY.latent < PAPER.latent and TINY.layers < PAPER.layers
    assert not TINY.one_stage and not PAPER.one_stage
    # a baseline is a switch of the same record; p2f's larger models a replace of the latent
    assert asdict(replace(PAPER, one_stage=True)) == {**asdict(PAPER), "one_stage": True}
    assert replace(PAPER, latent=1536).latent == 1536


@pytest.mark.parametrize("task, weights", [("t2i", (0.9, 0.9)), ("a2i", (0.9, 0.9)), ("o2h", (0.5, 0.5)),
                                           ("h2o", (0.5, 0.5)), ("p2f", (0.9, 0.9))])
def test_loss_weights_are_the_papers_unless_given(task, weights):
    assert TINY.loss_weights(task) == weights
    assert replace(TINY, object_weight=0.3).loss_weights(task) == (0.3, weights[1])
    assert replace(TINY, contact_weight=0.0).loss_weights(task) == (weights[0], 0.0)


def test_settings_that_cannot_run_are_refused():
    with pytest.raises(ValueError, match="latent=0"):
        GeneratorConfig(latent=0)
    with pytest.raises(ValueError, match=r"sample_steps=20 \(expected 2 .. diffusion_steps=10\)"):
        GeneratorConfig(diffusion_steps=10, sample_steps=20)
    with pytest.raises(ValueError, match="latent=30 .expected a multiple of heads=4"):
        GeneratorConfig(latent=30)
    with pytest.raises(ValueError, match="dropout=1.0"):
        GeneratorConfig(dropout=1.0)
    with pytest.raises(ValueError, match="task 'dance'"):
        TINY.loss_weights("dance")


def test_some_tasks_train_their_own_step_counts():
    config = GeneratorConfig(steps=200, task_steps={"p2f": 600})
    assert (config.steps_for("p2f"), config.steps_for("t2i")) == (600, 200)
    assert GeneratorConfig(**asdict(config)) == config  # what a checkpoint stores rebuilds it
    with pytest.raises(ValueError, match=r"task_steps\['o2h'\]=0"):
        GeneratorConfig(task_steps={"o2h": 0})
    with pytest.raises(ValueError, match=r"tasks \['dance'\]"):
        GeneratorConfig(task_steps={"dance": 5})
