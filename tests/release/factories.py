"""SYNTHETIC split-stage shards (random arrays, not motion) for release tests: the columns
and frame arrays that data/split/<source> holds, written with the real StageWriter."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.store import StageWriter
from schemas.shards import FRAME_ARRAYS
from schemas.split import TASKS

SHAPES = {**{k: v for k, v in FRAME_ARRAYS.items() if k != "markers"}, "markers": (77, 3), "joints": (52, 3),
          "features/eta_distance": (78,), "features/foot_contact": (10,)}


@dataclass
class Clip:
    name: str
    subject: str = "s1"
    object: str = "mug"
    parent: str | None = None  # native name of the parent: the clip is augmented
    n_frames: int = 20
    splits: dict[str, str] = field(default_factory=dict)  # task -> split (default train)
    texts: int = 1
    action: str | None = "Lift"


# (clip, rng) -> (frame arrays, per-clip statics) of a clip; name, rng -> an object's arrays
Motion = Callable[[Clip, np.random.Generator], tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
Assets = Callable[[str, np.random.Generator], dict[str, np.ndarray]]


def write_split(folder: Path, source: str, clips: list[Clip], seed: int = 0,
                objects: tuple[str, ...] | None = None, motion: Motion | None = None,
                assets: Assets | None = None) -> Path:
    """data/split/<source> with ``clips``; ``objects``: the templates written (default: all used).

    ``motion`` and ``assets`` replace the random frame arrays and object templates."""
    rng = np.random.default_rng(seed)
    out = Path(folder) / source
    with StageWriter(out, "split", source, synthetic=True) as w:
        w.n_input = len(clips)
        for c in clips:
            n = c.n_frames
            row = dict(
                seq_id=f"{source}/{c.name}", source=source, subject=c.subject, object=c.object,
                gender="male", body_model="smplx", fps=30.0, n_frames=n,
                origin="augmented" if c.parent else "mocap",
                parent_id=f"{source}/{c.parent}" if c.parent else None,
                text=[f"a person lifts the {c.object} {i}" for i in range(c.texts)],
                text_rephrased=[f"someone raises the {c.object}"] * c.texts,
                text_simplified=[f"lift {c.object}"] * c.texts,
                action=c.action, text_backend="offline", text_origin=["synthetic"] * c.texts,
                sequence=f"{source}/{c.name.split('_')[0]}", clip_start=0, clip_stop=n,
                penetration_mm=float(rng.uniform(0, 5)), file=f"/home/someone/{source}/{c.name}.npz",
                **{f"split_{t}": c.splits.get(t, "train") for t in TASKS},
            )
            if motion is None:
                frames = {k: (rng.standard_normal((n, *s)) * 0.3 + 1.0).astype(np.float32) for k, s in SHAPES.items()}
                frames["time"] = (np.arange(n) / 30.0).astype(np.float32)
                statics = {"betas": rng.standard_normal(16).astype(np.float32),
                           "canonical_rotation": np.eye(3)}
            else:
                frames, statics = motion(c, rng)
            w.add_sequence(row, frames, statics)
        for name in objects or sorted({c.object for c in clips}):
            if assets is None:
                w.add_object(name, {"vertices": rng.standard_normal((8, 3)).astype(np.float32),
                                    "faces": np.array([[0, 1, 2], [2, 3, 4]], dtype=np.int64)})
            else:
                w.add_object(name, assets(name, rng))
        for subject in sorted({c.subject for c in clips}):
            w.add_static(f"v_template/{subject}", rng.standard_normal((30, 3)).astype(np.float32))
    return out
