"""Resample a sequence to a target frame rate (30 fps), handling gaps in its frame times.

Rotations (every axis-angle array) are interpolated spherically, never linearly on the
axis-angle vector; translations linearly. A gap longer than ``max_gap`` seconds splits the
sequence; shorter gaps are interpolated across.
"""

from __future__ import annotations

import numpy as np
import torch

from pipeline.geometry.rotations import resample_linear, resample_rotations

ROTATIONS = ("body/global_orient", "body/body_pose", "body/left_hand_pose",
             "body/right_hand_pose", "object/rotation")
TRANSLATIONS = ("body/transl", "object/translation")


def split_at_gaps(times: np.ndarray, fps: float, max_gap: float) -> list[tuple[int, int]]:
    """Row ranges [(start, stop)] of ``times`` (T,) s with no step longer than ``max_gap`` s.

    A step counts as a gap when it exceeds both ``max_gap`` and 1.5 nominal frames, so a
    sequence without missing frames is never split.
    """
    steps = np.diff(times)
    cut = np.flatnonzero(steps > max(max_gap, 1.5 / fps)) + 1
    bounds = [0, *cut.tolist(), len(times)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def resample_frames(frames: dict[str, np.ndarray], times: np.ndarray, fps_dst: float) -> dict[str, np.ndarray]:
    """Frame arrays at sample ``times`` (T,) s -> arrays on a regular ``fps_dst`` grid.

    The grid starts at times[0] and covers [times[0], times[-1]] without extrapolating.
    Arrays not listed as rotations or translations are interpolated linearly; 'time' is
    replaced by the new grid (from 0).
    """
    t_src = torch.as_tensor(times - times[0], dtype=torch.float64)
    n_dst = int(np.floor(float(t_src[-1]) * fps_dst + 1e-6)) + 1
    t_dst = torch.arange(n_dst, dtype=torch.float64) / fps_dst
    out: dict[str, np.ndarray] = {}
    for name, value in frames.items():
        if name == "time":
            continue
        v = torch.as_tensor(np.asarray(value, dtype=np.float64))
        fn = resample_rotations if name in ROTATIONS else resample_linear
        out[name] = fn(v, t_src, t_dst).numpy()
    out["time"] = t_dst.numpy()
    return out
