"""Imitation metrics (metrics.md, "Imitation"): per-frame key-body and object position errors,
termination (InterMimic's 0.5 m rules), success, per-frame accuracy (SkillMimic) and mean errors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.sim.skeleton import N_BODY


@dataclass(frozen=True)
class Limits:
    """Termination bounds and accuracy thresholds (metres)."""

    body_error: float = 0.5
    object_error: float = 0.5
    body_accuracy: float = 0.1
    object_accuracy: float = 0.2


def frame_errors(simulated: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, the mean key-body position error (K,) and the object position error (K,) of
    simulated (K,23,3) vs reference (K,23,3) positions (22 body joints, then the object)."""
    body = np.linalg.norm(simulated[:, :N_BODY] - reference[:, :N_BODY], axis=-1).mean(-1)
    obj = np.linalg.norm(simulated[:, N_BODY] - reference[:, N_BODY], axis=-1)
    return body, obj


def terminated(body: float, obj: float, limits: Limits) -> bool:
    """Whether a frame's errors end the episode."""
    return bool(body > limits.body_error or obj > limits.object_error)


@dataclass(frozen=True)
class ImitationScore:
    """success: the episode reached the reference's last frame; frames: frames simulated (of
    ``n_frames``); accuracy: the share of the reference's frames tracked within the accuracy
    thresholds (frames after a termination count as misses); body_error_mm / object_error_mm:
    the mean errors over the simulated frames."""

    success: bool
    frames: int
    n_frames: int
    accuracy: float
    body_error_mm: float
    object_error_mm: float


def score(simulated: np.ndarray, reference: np.ndarray, limits: Limits) -> ImitationScore:
    """The `ImitationScore` of an episode's positions (K,23,3), K <= T, against the reference
    (T,23,3); frame 0 is the shared start."""
    n = len(reference)
    body, obj = frame_errors(simulated, reference[: len(simulated)])
    over = np.flatnonzero((body > limits.body_error) | (obj > limits.object_error))
    frames = int(over[0]) + 1 if len(over) else len(simulated)
    accurate = (body[:frames] < limits.body_accuracy) & (obj[:frames] < limits.object_accuracy)
    return ImitationScore(
        success=not len(over) and len(simulated) == n, frames=frames, n_frames=n,
        accuracy=float(accurate.sum() / n), body_error_mm=float(body[:frames].mean() * 1000),
        object_error_mm=float(obj[:frames].mean() * 1000),
    )
