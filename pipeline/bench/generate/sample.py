"""Sampling a trained generator for the conditions of a split, as a predictions file
(`pipeline.bench.scoring.predictions`) that the scoring reads like any outside model's.

Each sample is drawn by DDIM (`pipeline.bench.generate.diffusion.sample`) from its task's
condition (`pipeline.bench.generate.conditioning`): classifier-free guidance on the text for
t2i / a2i, the past frames inpainted for p2f. The generated groups are denormalised with the
checkpoint's train-split statistics; frames past a clip's end are zero.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.utils.data

from pipeline.bench.data.datasets import TaskDataset, task_dataset
from pipeline.bench.data.representation import Normalisation
from pipeline.bench.generate.conditioning import INPAINT_TASKS, TEXT_TASKS, TargetLayout, condition
from pipeline.bench.generate.denoiser import Denoiser
from pipeline.bench.generate.diffusion import cosine_schedule, guided, sample
from pipeline.bench.generate.presets import GeneratorConfig
from pipeline.bench.generate.train import (
    TextEmbedder,
    build_denoiser,
    load_checkpoint,
    seed_of,
    sentences,
    text_table,
)
from pipeline.bench.scoring.predictions import PREDICTED, Predictions, write_predictions


def load_generator(path: str | os.PathLike, device: str | torch.device = "cpu") -> tuple[Denoiser, dict[str, Any]]:
    """(the checkpoint's Denoiser in eval mode on ``device``, the checkpoint dict without its
    model and optimiser states)."""
    saved = load_checkpoint(path)
    config = GeneratorConfig(**saved["config"])
    model = build_denoiser(config, TargetLayout.from_dict(saved["layout"]), saved["dims"], int(saved["max_frames"]))
    model.load_state_dict(saved["model"])
    return model.to(device).eval(), {k: v for k, v in saved.items() if k not in ("model", "optimiser")}


@torch.no_grad()
def generate(model: Denoiser, run: Mapping[str, Any], dataset: TaskDataset, *, embedder: TextEmbedder | None = None,
             seed: int = 0, batch_size: int = 16, guidance: float | None = None,
             sample_steps: int | None = None) -> Predictions:
    """One generated clip per sample of ``dataset`` (in its order) from a trained ``model`` and
    its checkpoint dict ``run`` (`load_generator`). ``guidance`` and ``sample_steps`` default
    to the checkpoint's config; batch k draws its noise from seed (``seed``, k)."""
    task = run["task"]
    config = GeneratorConfig(**run["config"])
    layout = TargetLayout.from_dict(run["layout"])
    norm = Normalisation.from_dict(run["normalisation"])
    if dataset.task != task:
        raise ValueError(f"checkpoint of task {task!r}; the dataset is task {dataset.task!r}")
    if dataset.normalisation is None or dataset.normalisation.as_dict() != run["normalisation"]:
        raise ValueError(f"{dataset.release} (task {task!r}, split {dataset.split!r}): the dataset must be "
                         f"normalised with the checkpoint's train-split statistics (normalisation=<its "
                         f"Normalisation.from_dict(checkpoint['normalisation'])>)")
    scale = config.guidance if guidance is None else guidance
    steps = config.sample_steps if sample_steps is None else sample_steps
    device = next(model.parameters()).device
    alphas = cosine_schedule(config.diffusion_steps).to(device)
    table = text_table(dataset, embedder)
    values: dict[str, list[np.ndarray]] = {g: [] for g in PREDICTED[task]}
    texts: list[str] = []
    for k, rows in enumerate(torch.arange(len(dataset)).split(batch_size)):
        items = [dataset[int(i)] for i in rows]
        batch = {key: v.to(device) if isinstance(v, torch.Tensor) else v
                 for key, v in torch.utils.data.default_collate(items).items()}
        text = sentences(table, batch.get("text"))
        cond = condition(task, batch, layout, None if text is None else text.to(device))
        mask = batch["mask"].bool()
        n = len(rows)

        def denoiser(drop: bool, cond=cond, mask=mask, n=n):
            dropped = torch.full((n,), drop, dtype=torch.bool, device=device)
            return lambda x_t, t: model(x_t, t, mask, cond.text, cond.frames, drop_cond=dropped, shape=cond.shape)

        denoise = (guided(denoiser(False), denoiser(True), scale) if task in TEXT_TASKS and scale != 1
                   else denoiser(False))
        inpaint = (cond.known, cond.known_mask) if task in INPAINT_TASKS else None
        generator = torch.Generator(device).manual_seed(seed_of(seed, k))
        x = cond.absolute(sample(denoise, (n, dataset.spec.length, layout.n_features), alphas, steps, generator,
                                 inpaint))
        groups = layout.split(x)
        keep = mask[..., None].cpu().numpy()
        for g in values:
            values[g].append(norm.denormalise(g, groups[g].cpu().numpy()) * keep)
        texts += list(batch.get("text", []))
    return Predictions(task, tuple(dataset.clips[c]["seq_id"] for c, _, _ in dataset.samples),
                       np.array([s for _, s, _ in dataset.samples], dtype=np.int64),
                       {g: np.concatenate(v).astype(np.float32) for g, v in values.items()},
                       tuple(texts) if task in TEXT_TASKS else None)


def sample_split(checkpoint: str | os.PathLike, release: str | os.PathLike, out: str | os.PathLike, *,
                 split: str = "test", embedder: TextEmbedder | None = None, seed: int = 0, batch_size: int = 16,
                 guidance: float | None = None, sample_steps: int | None = None,
                 device: str | torch.device = "cpu") -> Predictions:
    """Generate every sample of a release's ``split`` of the checkpoint's task and write them
    to ``out`` as a predictions file (format 1); returns them."""
    model, run = load_generator(checkpoint, device)
    dataset = task_dataset(run["task"], release, split, normalisation=Normalisation.from_dict(run["normalisation"]))
    predictions = generate(model, run, dataset, embedder=embedder, seed=seed, batch_size=batch_size,
                           guidance=guidance, sample_steps=sample_steps)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_predictions(out, predictions)
    return predictions
