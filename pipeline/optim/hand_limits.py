"""Range-of-motion limits of the finger joints: the hand step's prior, estimated from data.

The paper takes per-joint limits (hand_min, hand_max) from statistics of GRAB, a dataset
with captured hands. Here a limits file holds, per hand, the lower and upper bound of each
of the 15 x 3 axis-angle components (relative to the flat hand): a low and a high
percentile of the values in the data, widened by a margin. `estimate_hand_limits` does
the statistics on any hand poses, `hand_limits_from_stages` reads them from stage outputs
with captured hands (``data/align/grab``), `save_hand_limits` writes the file. The
``hand-limits`` stage (stages/hand_limits.py) writes it from the sources that
``hand_limits.sources`` names, and ``correct.hand_limits`` points the correction at it; on
the fixture build that is the SYNTHETIC GRAB fixture, and the file's ``source`` says so.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SIDES = ("left", "right")
HAND_KEYS = {"left": "body/left_hand_pose", "right": "body/right_hand_pose"}


@dataclass(frozen=True)
class HandLimits:
    """lower, upper (2,15,3) radians, [left, right]; where they came from."""

    lower: np.ndarray
    upper: np.ndarray
    source: str
    procedure: str
    n_frames: int

    def __post_init__(self):
        for name in ("lower", "upper"):
            if np.shape(getattr(self, name)) != (2, 15, 3):
                raise ValueError(f"hand limits: {name} has shape {np.shape(getattr(self, name))}, expected (2, 15, 3)")
        if not (np.asarray(self.lower) <= np.asarray(self.upper)).all():
            raise ValueError("hand limits: some lower bound exceeds its upper bound")


def estimate_hand_limits(left: np.ndarray, right: np.ndarray, percentile: float = 0.5, margin: float = 0.1,
                         source: str = "") -> HandLimits:
    """Limits from hand poses left, right (N,15,3): the ``percentile`` and ``100 - percentile``
    percentiles per component, widened by ``margin`` radians on each side."""
    poses = [np.asarray(left, dtype=np.float64).reshape(-1, 15, 3), np.asarray(right, dtype=np.float64).reshape(-1, 15, 3)]
    if min(p.shape[0] for p in poses) == 0:
        raise ValueError("estimate_hand_limits: no hand poses to estimate from")
    lower = np.stack([np.percentile(p, percentile, axis=0) for p in poses]) - margin
    upper = np.stack([np.percentile(p, 100 - percentile, axis=0) for p in poses]) + margin
    procedure = (f"per axis-angle component: percentiles {percentile:g} and {100 - percentile:g} over "
                 f"all frames, widened by {margin:g} rad")
    return HandLimits(lower, upper, source, procedure, int(poses[0].shape[0]))


def hand_limits_from_stages(stage_dirs: list[str | os.PathLike], percentile: float = 0.5,
                            margin: float = 0.1) -> HandLimits:
    """`estimate_hand_limits` over every sequence of the given stage outputs (their
    ``body/left_hand_pose``, ``body/right_hand_pose`` arrays); use sources with captured
    hands. The ``source`` field names the folders, and says SYNTHETIC when one is."""
    from pipeline.store.stage import StageReader

    left, right = [], []
    for folder in stage_dirs:
        reader = StageReader(folder)
        for seq_id in reader.seq_ids:
            frames = reader.frames(seq_id, [HAND_KEYS["left"], HAND_KEYS["right"]])
            left.append(frames[HAND_KEYS["left"]])
            right.append(frames[HAND_KEYS["right"]])
    if not left:
        raise ValueError(f"hand_limits_from_stages: no sequences in {[str(d) for d in stage_dirs]}")
    synthetic = any(StageReader(folder).synthetic for folder in stage_dirs)
    source = ("SYNTHETIC: " if synthetic else "") + "hand poses of every sequence in " + ", ".join(
        str(d) for d in stage_dirs)
    return estimate_hand_limits(np.concatenate(left), np.concatenate(right), percentile, margin, source)


def save_hand_limits(limits: HandLimits, path: str | os.PathLike) -> None:
    doc = {"source": limits.source, "procedure": limits.procedure, "n_frames": limits.n_frames,
           "layout": "[left, right] x 15 hand joints (smplx hand order) x 3 axis-angle components, radians",
           "lower": np.round(limits.lower, 5).tolist(), "upper": np.round(limits.upper, 5).tolist()}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")


def load_hand_limits(path: str | os.PathLike) -> HandLimits:
    """The limits in the file ``path`` (as `save_hand_limits` writes it)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"hand limits file {path} does not exist (the hand-limits stage writes it)")
    doc = json.loads(path.read_text())
    for key in ("source", "procedure", "n_frames", "lower", "upper"):
        if key not in doc:
            raise ValueError(f"{path}: missing field {key!r}")
    try:
        return HandLimits(np.asarray(doc["lower"], float), np.asarray(doc["upper"], float), doc["source"],
                          doc["procedure"], int(doc["n_frames"]))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
