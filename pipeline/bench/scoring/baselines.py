"""The trivial baselines a trained model must beat, per task, as predictions files that the
scoring reads like a model's (`pipeline.bench.scoring.predictions`):

- t2i, a2i: ``random train clips`` (each test sample gets a train clip drawn at random, its
  text ignored);
- o2h, h2o: ``train-mean motion`` (the predicted group's per-frame mean over the train
  samples, in each sample's canonical frame: the same motion for every condition);
- p2f: ``constant velocity`` (each feature goes on at the velocity of its last two past
  frames).

The math is pure functions of (N, L, D) arrays; `baseline_predictions` applies the task's
one to a release's train and test splits; `versus` sets a model's main figures against it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from pipeline.bench.scoring.predictions import PREDICTED, Predictions

BASELINES: dict[str, str] = {"t2i": "random train clips", "a2i": "random train clips",
                             "o2h": "train-mean motion", "h2o": "train-mean motion", "p2f": "constant velocity"}
# each task's main figures (`pipeline.bench.scoring.score`) and which way is better
MAIN_METRICS: dict[str, dict[str, str]] = {
    "t2i": {"FID": "lower", "R@3": "higher"},
    "a2i": {"FID": "lower", "R@3": "higher"},
    "o2h": {"MPMPE_m": "lower"},
    "h2o": {"T_err_m": "lower"},
    "p2f": {"MPMPE_m": "lower", "T_err_m": "lower"},
}


def versus(task: str, model: Mapping[str, float], baseline: Mapping[str, float]) -> dict[str, dict]:
    """name -> {"model", "baseline", "better": lower|higher, "beats": bool} for each main
    figure of ``task`` that both metric dicts hold."""
    out = {}
    for name, better in MAIN_METRICS[task].items():
        if name in model and name in baseline:
            a, b = float(model[name]), float(baseline[name])
            out[name] = {"model": a, "baseline": b, "better": better, "beats": a < b if better == "lower" else a > b}
    return out


def random_clips(train: np.ndarray, n: int, seed: int) -> np.ndarray:
    """(n, L, D): ``n`` rows of the train samples ``train`` (N, L, D) drawn with replacement by
    a generator seeded with ``seed`` (the same rows for arrays of the same N)."""
    if len(train) < 1:
        raise ValueError("random_clips: no train samples to draw from")
    return train[np.random.default_rng(seed).integers(len(train), size=n)]


def mean_motion(train: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(L, D): per frame, the mean of the train samples ``train`` (N, L, D) over those whose
    ``mask`` (N, L) holds that frame; zero on a frame no sample holds."""
    mask = np.asarray(mask, dtype=bool)
    counts = mask.sum(axis=0)[:, None]
    sums = (np.asarray(train, dtype=np.float64) * mask[..., None]).sum(axis=0)
    return np.where(counts > 0, sums / np.maximum(counts, 1), 0.0).astype(np.float32)


def constant_velocity(x: np.ndarray, past: int) -> np.ndarray:
    """(N, L, D): ``x`` (N, L, D) with its frames from ``past`` on replaced by the linear
    extrapolation of frames past-2 and past-1: x[past-1] + k * (x[past-1] - x[past-2]) at
    frame past-1+k. The first ``past`` frames are kept."""
    if past < 2:
        raise ValueError(f"constant_velocity: {past} past frames; a velocity needs at least 2")
    x = np.asarray(x, dtype=np.float32)
    last, velocity = x[:, past - 1], x[:, past - 1] - x[:, past - 2]
    k = np.arange(1, x.shape[1] - past + 1, dtype=np.float32)[None, :, None]
    return np.concatenate([x[:, :past], last[:, None] + k * velocity[:, None]], axis=1)


def _raw(dataset) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(group -> (N, L, D) in metres, mask (N, L)) of every sample of an unnormalised dataset."""
    rows = [dataset.raw_sample(i) for i in range(len(dataset))]
    groups = {g: np.stack([r[0][g] for r in rows]) for g in rows[0][0]}
    return groups, np.stack([r[1] for r in rows])


def baseline_predictions(task: str, release: str | os.PathLike, seed: int = 0) -> Predictions:
    """The task's baseline (`BASELINES`) on the release's test split, from its train split;
    frames past a clip's end are zero."""
    from pipeline.bench.data.datasets import task_dataset  # here: the math above needs no torch

    if task not in BASELINES:
        raise ValueError(f"task {task!r}: expected one of {list(BASELINES)}")
    test = task_dataset(task, release, "test", normalisation=None)
    truth, mask = _raw(test)
    n = len(test)
    if task == "p2f":
        values = {g: constant_velocity(truth[g], test.spec.past) for g in PREDICTED[task]}
    else:
        train, train_mask = _raw(task_dataset(task, release, "train", normalisation=None))
        if task in ("t2i", "a2i"):
            # one seed for every group: each sample's human and object come from the same clip
            values = {g: random_clips(train[g], n, seed) for g in PREDICTED[task]}
        else:
            values = {g: np.broadcast_to(mean_motion(train[g], train_mask), truth[g].shape) for g in PREDICTED[task]}
    values = {g: (v * mask[..., None]).astype(np.float32) for g, v in values.items()}
    text = tuple(test[i]["text"] for i in range(n)) if task in ("t2i", "a2i") else None
    return Predictions(task, tuple(test.clips[c]["seq_id"] for c, _, _ in test.samples),
                       np.array([s for _, s, _ in test.samples], dtype=np.int64), values, text)
