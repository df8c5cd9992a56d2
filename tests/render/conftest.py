"""A small stage folder written by the tests themselves: SYNTHETIC bodies and one box; a
SYNTHETIC release and predictions files of its clips' own motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from pipeline.bench.data import task_dataset
from pipeline.bench.scoring.predictions import Predictions, write_predictions
from pipeline.store import StageWriter
from schemas.shards import FRAME_ARRAYS
from tests.bench.data.factories import build_release, splits
from tests.release.factories import Clip

OBJECT_AT = np.array([0.8, 0.9, 0.5])   # the box's centre: at the body's left front, hand height


def write_stage(folder: Path, clips: list[tuple[str, int]], synthetic: bool = True,
                extra=None) -> Path:
    """A stage folder with clips (seq_id, n_frames): rest pose walking along +x, a box beside.

    ``extra(row, k)`` gives more index columns for the k-th clip (a dict).
    """
    box = trimesh.creation.box(extents=(0.3, 0.3, 0.3))
    with StageWriter(folder, "release", "test", synthetic=synthetic) as w:
        for k, (seq_id, n) in enumerate(clips):
            source = seq_id.partition("/")[0]
            frames = {name: np.zeros((n, *shape), np.float32) for name, shape in FRAME_ARRAYS.items()
                      if name.startswith(("body/", "object/"))}
            frames["body/transl"][:, 0] = np.linspace(0.0, 0.3, n)
            frames["body/transl"][:, 1] = 1.0
            frames["object/scale"][:] = 1.0  # the box at its template's size
            frames["object/translation"][:] = OBJECT_AT
            frames["object/translation"][:, 0] += np.linspace(0.0, 0.3, n)
            row = dict(seq_id=seq_id, source=source, subject="s1", object="box", gender="neutral",
                       body_model="smplx" if k % 2 == 0 else "smplh", fps=30.0, n_frames=n)
            row.update(extra(row, k) if extra else {})
            w.add_sequence(row, frames, {"betas": np.zeros(16, np.float32)})
            w.n_input += 1
        w.add_object("box", {"vertices": (box.vertices - box.vertices.mean(0)).astype(np.float32),
                             "faces": np.asarray(box.faces, np.int64)})
    return folder


@pytest.fixture(scope="session")
def small_stage(tmp_path_factory) -> Path:
    return write_stage(tmp_path_factory.mktemp("render") / "stage", [("grab/walk_box_0", 8), ("grab/walk_box_1", 6)])


PREDICTED_CLIPS = {"grab": [Clip("s1_mug_0", n_frames=70, splits=splits("train")),
                            Clip("s1_mug_1", n_frames=40, splits=splits("test")),
                            Clip("s1_mug_2", n_frames=130, splits=splits("test"))]}


@pytest.fixture(scope="session")
def predicted_release(tmp_path_factory) -> Path:
    """A SYNTHETIC release (random-walk clips, tests/bench/data/factories.py) whose clips predictions name."""
    return build_release(tmp_path_factory.mktemp("render-predicted"), PREDICTED_CLIPS) / "InterAct"


def truth_file(release, folder, task: str, groups: tuple[str, ...], n: int = 2, text: bool = False):
    """A predictions file of the first ``n`` test samples of ``task`` holding the release's own values
    of ``groups`` (metres, sample frame): what a perfect model writes. Returns (path, dataset)."""
    dataset = task_dataset(task, release, "test", normalisation=None)
    raw = [dataset.raw_sample(i)[0] for i in range(n)]
    samples = dataset.samples[:n]
    predictions = Predictions(task, tuple(dataset.clips[c]["seq_id"] for c, _, _ in samples),
                              np.array([s for _, s, _ in samples]),
                              {g: np.stack([r[g] for r in raw]) for g in groups},
                              tuple(f"SYNTHETIC text {i}" for i in range(n)) if text else None)
    path = folder / f"{task}.npz"
    write_predictions(path, predictions)
    return path, dataset
