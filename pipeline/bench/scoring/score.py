"""Scoring a predictions file (`pipeline.bench.scoring.predictions`) against the test split
of its task, with the benchmark's metric functions (`pipeline.bench.metrics`).

Kinematic figures are taken per sample over its scored frames (the valid frames; for p2f
the 25 future ones) and averaged over the samples. A group the task does not predict (its
condition: the object for o2h, the human for h2o) is the ground truth's.

- human (t2i, a2i, o2h, p2f): ``MPMPE_m``, ``local_MPMPE_m`` (each frame's ``root_marker``
  at the origin), ``foot_sliding_m`` (the marker set's foot-contact markers);
- object (t2i, a2i, h2o, p2f): ``T_err_m``, ``O_err``, ``quaternion_error``,
  ``rotation_angle_rad``;
- every task: contact of the fingertip markers with the posed object's sample points
  (`contact_frames`, 0.05 m) against the ground truth's, ``contact_precision`` /
  ``_recall`` / ``_accuracy`` / ``_F1``; ``penetration_m`` and ``contact_ratio`` of the
  markers where the release's objects carry an SDF grid;
- text metrics (t2i, a2i), in the trained evaluator's feature space (a checkpoint of
  `interact evaluator`): ``FID`` (predicted against true interactions), ``R@1..3`` (batch
  min(64, N)), ``MM_Dist``, ``Diversity`` (min(300, N) pairs). ``Multimodality`` needs
  several generations per text, which a predictions file does not hold.
A figure that cannot be taken is listed under ``not_computed`` with the reason.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from pipeline.bench.data.datasets import TaskDataset, task_dataset
from pipeline.bench.metrics import (
    R_PRECISION_BATCH,
    contact_frames,
    contact_scores,
    diversity,
    fid,
    foot_sliding,
    interaction_plausibility,
    local_mpmpe,
    mm_dist,
    mpmpe,
    orientation_error,
    quaternion_error,
    r_precision,
    rotation_angle_error,
    translation_error,
)
from pipeline.bench.metrics.variety import DIVERSITY_PAIRS
from pipeline.bench.scoring.predictions import PREDICTED, Layout, Predictions, layout_of
from pipeline.body.marker_sets import N_MARKERS, load_marker_set
from pipeline.geometry.frames import posed_object_points
from pipeline.geometry.rotations import matrix_to_quaternion, rotation_6d_to_matrix
from pipeline.quality.distances import ASSET_KEYS, ObjectSDF
from pipeline.store import StageReader

# marker k is the same place in every marker set, so the packaged set's roles hold for all
ROLES = load_marker_set("smplx").roles
HANDS = np.concatenate([ROLES["right_fingertips"], ROLES["left_fingertips"]])
FEET = ROLES["foot_contact"]
ROOT_MARKER = 65  # STRN, the sternum: a centre-line torso marker (the set has no pelvis marker)
OBJECT = ("features/object_rot6d", "features/object_translation")  # the object group's arrays, in order
SCALE = "object/scale"
TEXT_TASKS = ("t2i", "a2i")


class TextEmbedder(Protocol):
    def encode(self, texts: Sequence[str]) -> np.ndarray: ...


def sample_index(predictions: Predictions) -> dict[tuple[str, int], int]:
    """(seq_id, start) -> the sample's row in ``predictions``."""
    return {(s, int(f)): i for i, (s, f) in enumerate(zip(predictions.seq_id, predictions.start, strict=True))}


def scored_dataset(task: str, release_dir: str | os.PathLike, normalisation=None) -> TaskDataset:
    """The task's test-split dataset (ValueError naming release, task and split where it is empty)."""
    return task_dataset(task, release_dir, "test", normalisation=normalisation)


def ground_truth_predictions(task: str, release_dir: str | os.PathLike) -> Predictions:
    """The test split's own ground truth as predictions: scored, it gives the "Ground Truth" row."""
    dataset = scored_dataset(task, release_dir)
    values: dict[str, list[np.ndarray]] = {g: [] for g in PREDICTED[task]}
    for i in range(len(dataset)):
        groups = dataset.raw_sample(i)[0]
        for g in values:
            values[g].append(groups[g])
    layout = layout_of(dataset)
    text = tuple(dataset[i]["text"] for i in range(len(dataset))) if task in TEXT_TASKS else None
    return Predictions(task, tuple(s for s, _ in layout.samples), np.array([f for _, f in layout.samples],
                       dtype=np.int64), {g: np.stack(v) for g, v in values.items()}, text)


def prediction_layout(task: str, release_dir: str | os.PathLike) -> Layout:
    """What a predictions file of ``task`` on this release must hold."""
    return layout_of(scored_dataset(task, release_dir))


def score_predictions(task: str, release_dir: str | os.PathLike, predictions: Predictions,
                      checkpoint: str | os.PathLike | None = None, embedder: TextEmbedder | None = None,
                      root_marker: int = ROOT_MARKER) -> dict[str, Any]:
    """{"task", "n_samples", "metrics": name -> float, "not_computed": name -> reason} of
    ``predictions`` (read by `read_predictions`, so they fit the test split) on ``task``.

    The text metrics of t2i / a2i need ``checkpoint`` (an `interact evaluator` checkpoint)
    and ``embedder`` (the frozen sentence model it was trained on); without them they are
    listed as not computed."""
    if predictions.task != task:
        raise ValueError(f"predictions of task {predictions.task!r}; expected {task!r}")
    dataset = scored_dataset(task, release_dir)
    if dataset.representation.get("object") != OBJECT or "human" not in dataset.representation:
        raise ValueError(f"{release_dir}: scoring needs the groups human (markers) and object {OBJECT}; "
                         f"the dataset has {dataset.representation}")
    index = sample_index(predictions)
    missing = [(dataset.clips[c]["seq_id"], s) for c, s, _ in dataset.samples
               if (dataset.clips[c]["seq_id"], s) not in index]
    if missing or len(index) != len(dataset):
        raise ValueError(f"predictions of {len(index)} samples lack {len(missing)} of the {len(dataset)} {task} "
                         f"test samples (first {missing[:3]}); read them with read_predictions, which checks")
    objects = StageReader(release_dir).objects()
    has_sdf = all(all(k in objects[c["object"]] for k in ASSET_KEYS) for c in dataset.clips)
    sdf = {k: ObjectSDF(v, dtype=torch.float64) for k, v in objects.items()} if has_sdf else {}
    has_scale = SCALE in dataset.reader.array_names
    per_sample: dict[str, list[float]] = {}
    predicted = PREDICTED[task]
    for i, (c, start, n) in enumerate(dataset.samples):
        clip = dataset.clips[c]
        truth = dataset.raw_sample(i)[0]
        p = index[(clip["seq_id"], start)]
        pred = {g: (predictions.groups[g][p] if g in predicted else truth[g]) for g in ("human", "object")}
        frames = slice(dataset.spec.past, n)
        scale = (torch.as_tensor(dataset.read(clip["seq_id"], [SCALE], start, start + n)[SCALE][frames],
                                 dtype=torch.float64) if has_scale else None)
        figures = sample_figures({g: pred[g][frames] for g in pred}, {g: truth[g][frames] for g in pred},
                                 objects[clip["object"]]["sample_points"], scale, predicted, root_marker,
                                 sdf.get(clip["object"]))
        for k, v in figures.items():
            per_sample.setdefault(k, []).append(v)
    metrics = {k: float(np.mean(v)) for k, v in per_sample.items()}
    not_computed = {} if has_sdf else {
        "penetration_m": "the release's objects.zarr has no SDF grid",
        "contact_ratio": "the release's objects.zarr has no SDF grid"}
    if task in TEXT_TASKS:
        text, missing = text_metrics(task, release_dir, predictions, checkpoint, embedder)
        metrics.update(text)
        not_computed.update(missing)
    return {"task": task, "n_samples": len(dataset), "metrics": metrics, "not_computed": not_computed}


def sample_figures(pred: Mapping[str, np.ndarray], truth: Mapping[str, np.ndarray], object_points: np.ndarray,
                   scale: torch.Tensor | None, predicted: Sequence[str], root_marker: int,
                   sdf: ObjectSDF | None = None) -> dict[str, float]:
    """The kinematic figures of one sample: pred and truth ``human`` (T, 231) and ``object``
    (T, 9) over its scored frames, the object's points (P,3), its scale (T,) or None."""
    as64 = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float64)  # noqa: E731
    markers = {k: as64(v["human"]).reshape(len(v["human"]), N_MARKERS, 3) for k, v in (("pred", pred),
                                                                                      ("truth", truth))}
    rotation = {k: rotation_6d_to_matrix(as64(v["object"][:, :6])) for k, v in (("pred", pred), ("truth", truth))}
    translation = {k: as64(v["object"][:, 6:9]) for k, v in (("pred", pred), ("truth", truth))}
    out: dict[str, float] = {}
    if "human" in predicted:
        out["MPMPE_m"] = mpmpe(markers["pred"], markers["truth"])
        out["local_MPMPE_m"] = local_mpmpe(markers["pred"], markers["truth"], root_marker)
        out["foot_sliding_m"] = foot_sliding(markers["pred"][:, FEET])
    if "object" in predicted:
        out["T_err_m"] = translation_error(translation["pred"], translation["truth"])
        out["O_err"] = orientation_error(rotation["pred"], rotation["truth"])
        quaternion = {k: matrix_to_quaternion(r) for k, r in rotation.items()}
        out["quaternion_error"] = quaternion_error(quaternion["pred"], quaternion["truth"])
        out["rotation_angle_rad"] = rotation_angle_error(quaternion["pred"], quaternion["truth"])
    points = as64(object_points)
    contact = {k: contact_frames(markers[k][:, HANDS], posed_object_points(points, rotation[k], translation[k], scale))
               for k in ("pred", "truth")}
    out.update({f"contact_{k if k != 'f1' else 'F1'}": v for k, v in contact_scores(contact["pred"],
                                                                                    contact["truth"]).items()})
    if sdf is not None:
        out.update(interaction_plausibility(markers["pred"], rotation["pred"], translation["pred"], sdf, scale))
    return out


def text_metrics(task: str, release_dir: str | os.PathLike, predictions: Predictions,
                 checkpoint: str | os.PathLike | None, embedder: TextEmbedder | None
                 ) -> tuple[dict[str, float], dict[str, str]]:
    """(FID, R@1..3, MM_Dist, Diversity of ``predictions`` in the evaluator's features, the
    figures not computed with the reason)."""
    names = ("FID", "R@1", "R@2", "R@3", "MM_Dist", "Diversity")
    not_computed = {"Multimodality": "needs several generations per text; a predictions file holds one per sample"}
    if checkpoint is None or embedder is None:
        why = ("needs the trained evaluator: give its checkpoint (interact evaluator writes checkpoint.pt)"
               if checkpoint is None else "needs the sentence model the evaluator was trained on (embedder)")
        return {}, {**{n: why for n in names}, **not_computed}
    from pipeline.bench.evaluator.features import GROUPS, interaction_frames
    from pipeline.bench.evaluator.run import checkpoint_normalisation, load_checkpoint
    from pipeline.bench.evaluator.train import embed

    # real and generated clips alike in the statistics the evaluator was trained with (its
    # checkpoint's), not this release's: a checkpoint scores every release the same way
    dataset = scored_dataset(task, release_dir, normalisation=None)
    model, inputs = load_checkpoint(Path(checkpoint), {"representation": {g: list(dataset.representation[g])
                                                                          for g in GROUPS}, "marker_set": dataset.marker_sets,
                                                 "n_markers": N_MARKERS})
    norm = checkpoint_normalisation(inputs)

    def frames(groups, sample, mask):
        return interaction_frames({**{g: norm.normalise(g, groups[g]) * mask[:, None] for g in GROUPS},
                                   "bps": sample["bps"]})

    index = sample_index(predictions)
    texts, generated, real = [], [], []
    for i, (c, start, _) in enumerate(dataset.samples):
        sample = dataset[i]
        p = index[(dataset.clips[c]["seq_id"], start)]
        mask = sample["mask"]
        texts.append(predictions.text[p] if predictions.text is not None else sample["text"])
        generated.append((frames({g: predictions.groups[g][p] for g in GROUPS}, sample, mask), mask))
        real.append((frames(sample, sample, mask), mask))
    sentences = np.asarray(embedder.encode(texts), dtype=np.float32)
    text_features, generated_features = embed(model, [(s, f, m) for s, (f, m) in zip(sentences, generated,
                                                                                      strict=True)])
    _, real_features = embed(model, [(s, f, m) for s, (f, m) in zip(sentences, real, strict=True)])
    n = len(texts)
    out: dict[str, float] = {}
    figures = {
        "FID": lambda: {"FID": fid(generated_features, real_features)},
        "R@": lambda: dict(zip(("R@1", "R@2", "R@3"), r_precision(text_features, generated_features, 3,
                                                                  min(R_PRECISION_BATCH, n)).tolist(), strict=True)),
        "MM_Dist": lambda: {"MM_Dist": mm_dist(text_features, generated_features)},
        "Diversity": lambda: {"Diversity": diversity(generated_features, min(DIVERSITY_PAIRS, n))},
    }
    for name, figure in figures.items():
        try:
            out.update({k: float(v) for k, v in figure().items()})
        except ValueError as err:  # too few samples for the figure: the metric says which
            for k in (("R@1", "R@2", "R@3") if name == "R@" else (name,)):
                not_computed[k] = str(err)
    return out, not_computed
