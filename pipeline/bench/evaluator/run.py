"""Fitting the evaluator on a release (t2i train split) and scoring it (t2i test split), and
its checkpoint file.

A checkpoint is ``torch.save`` of a dict: ``format`` (CHECKPOINT_FORMAT), ``state_dict``,
``config`` (`Evaluator.describe`: the EvaluatorConfig fields and ``feature_dim``, the input
width) and ``inputs`` (what the input frames were made of: ``representation``, group ->
release arrays; ``marker_set``, the release's marker sets (body family -> name, its manifest's
``marker_sets``); ``n_markers``, the number of markers in the human group; ``normalisation``,
the t2i train split's mean and std per input group, which scoring applies to every clip it
embeds, so that a checkpoint scores any release on the statistics it was trained with).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from pipeline.bench.checkpoint import CheckpointError, read_checkpoint
from pipeline.bench.data.datasets import T2IDataset
from pipeline.bench.data.representation import Normalisation
from pipeline.bench.evaluator.features import GROUPS, training_item
from pipeline.bench.evaluator.model import Evaluator, EvaluatorConfig
from pipeline.bench.evaluator.train import Item, embed, retrieval_scores, train_evaluator
from pipeline.bench.metrics.retrieval import R_PRECISION_BATCH

CHECKPOINT_FORMAT = 2  # 2: inputs carry the train split's normalisation and the marker sets' names


class TextEmbedder(Protocol):
    def encode(self, texts: Sequence[str]) -> np.ndarray: ...


def release_items(release_dir: str | os.PathLike, split: str, embedder: TextEmbedder,
                  seed: int = 0) -> tuple[list[Item], dict[str, Any]]:
    """(training items of the t2i ``split``, the inputs they were made of (see the module
    docstring)). Raises ValueError naming the release and split where the split is empty."""
    dataset = T2IDataset(release_dir, split, seed=seed)
    samples = [dataset[i] for i in range(len(dataset))]
    sentences = np.asarray(embedder.encode([s["text"] for s in samples]), dtype=np.float32)
    items = [training_item(s, e) for s, e in zip(samples, sentences, strict=True)]
    inputs = {"representation": {g: list(dataset.representation[g]) for g in GROUPS},
              "marker_set": dict(dataset.marker_sets), "n_markers": int(samples[0]["human"].shape[1] // 3),
              "normalisation": dataset.normalisation.as_dict(GROUPS)}
    return items, inputs


def checkpoint_normalisation(inputs: Mapping[str, Any]) -> Normalisation:
    """The input statistics a checkpoint's evaluator was trained with (its ``inputs``)."""
    return Normalisation.from_dict(inputs["normalisation"])


def fit_evaluator(release_dir: str | os.PathLike, config: EvaluatorConfig, seed: int, epochs: int,
                  batch_size: int, embedder: TextEmbedder, log: Callable[[int, float], None] | None = None
                  ) -> tuple[dict[str, torch.Tensor], dict[str, Any], list[float]]:
    """(state_dict, scores, per-epoch training loss) of an evaluator trained on the t2i train
    split of ``release_dir`` and scored on its test split.

    scores: R@1/2/3 text -> interaction in batches of min(R_PRECISION_BATCH, n_test),
    ``batch`` (that size), ``chance`` (1/batch), ``n_train``, ``n_test``, ``inputs`` and
    ``config`` (for `save_checkpoint`). ``log(epoch, loss)`` after each epoch.
    """
    train, inputs = release_items(release_dir, "train", embedder, seed)
    test, _ = release_items(release_dir, "test", embedder, seed)
    if len(test) < 3:
        raise ValueError(f"{release_dir} (task 't2i', split 'test'): {len(test)} usable clips; "
                         "R@3 needs at least 3")
    state, history = train_evaluator(train, config, seed=seed, epochs=epochs, batch_size=batch_size,
                                     log=log)
    model = Evaluator(train[0][1].shape[1], config)
    model.load_state_dict(state)
    batch = min(R_PRECISION_BATCH, len(test))
    scores = {**retrieval_scores(*embed(model, test), batch=batch), "batch": batch, "chance": 1.0 / batch,
              "n_train": len(train), "n_test": len(test), "inputs": inputs, "config": model.describe()}
    return state, scores, history


def save_checkpoint(path: str | os.PathLike, state_dict: Mapping[str, torch.Tensor], config: Mapping[str, Any],
                    inputs: Mapping[str, Any]) -> None:
    """Write the checkpoint (module docstring); ``config`` is `Evaluator.describe()`."""
    torch.save({"format": CHECKPOINT_FORMAT, "state_dict": dict(state_dict), "config": dict(config),
                "inputs": dict(inputs)}, Path(path))


def load_checkpoint(path: str | os.PathLike, expected: Mapping[str, Any]) -> tuple[Evaluator, dict[str, Any]]:
    """(the Evaluator of a checkpoint, its ``inputs``), checked against ``expected``: any of
    ``representation``, ``marker_set`` (names), ``n_markers``, ``feature_dim`` (the input width) and ``config`` (an
    EvaluatorConfig). Raises CheckpointError naming the file and the field that differs."""
    saved = read_checkpoint(path, "an evaluator", CHECKPOINT_FORMAT, "train one with `interact evaluator`")
    config, inputs = saved["config"], saved["inputs"]
    found = {"representation": inputs.get("representation"), "marker_set": inputs.get("marker_set"),
             "n_markers": inputs.get("n_markers"), "feature_dim": config.get("feature_dim"),
             "config": {k: v for k, v in config.items() if k != "feature_dim"}}
    wanted = {k: (asdict(v) if k == "config" and isinstance(v, EvaluatorConfig) else v) for k, v in expected.items()}
    for field, value in wanted.items():
        if field not in found:
            raise CheckpointError(f"{path}: cannot check {field!r}; expected one of {sorted(found)}")
        if found[field] != value:
            raise CheckpointError(f"{path}: {field} is {found[field]!r}; expected {value!r}")
    model = Evaluator(int(config["feature_dim"]), EvaluatorConfig(**found["config"]))
    model.load_state_dict(saved["state_dict"])
    return model, dict(inputs)
