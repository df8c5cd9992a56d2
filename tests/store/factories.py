"""Synthetic random sequences for store tests (not real data)."""

from __future__ import annotations

import numpy as np

from schemas.shards import FRAME_ARRAYS

# the body and object arrays of the contract, with their trailing shapes
SHAPES = {k: v for k, v in FRAME_ARRAYS.items() if k.startswith(("body/", "object/"))}


def make_sequences(n_seq: int = 4, seed: int = 0, min_frames: int = 50, max_frames: int = 400):
    """Synthetic random sequences (rows, frames, statics) for store tests."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_seq):
        n = int(rng.integers(min_frames, max_frames))
        row = dict(seq_id=f"grab/s{i}_mug_lift", source="grab", subject=f"s{i % 2}", object="mug",
                   gender="male" if i % 2 else "female", body_model="smplx", fps=30.0, n_frames=n,
                   text=[f"a person lifts the mug {i}"], origin="mocap")
        frames = {k: rng.standard_normal((n, *s)).astype(np.float32) for k, s in SHAPES.items()}
        statics = {"betas": rng.standard_normal(16).astype(np.float32)}
        out.append((row, frames, statics))
    return out

