"""A small SYNTHETIC release folder written by the tests: random poses on the synthetic body
models, one SMPL-X clip with a box whose size changes over the clip, one SMPL-H clip with the box
at its size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from pipeline.store import StageWriter
from schemas.shards import FRAME_ARRAYS

CLIPS = {"grab/s1_box_lift_0": ("smplx", "male", 12), "behave/s2_box_push_0": ("smplh", "female", 9)}


def random_pose_frames(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Contract pose arrays of n frames: joint rotations up to about 0.5 rad, a walk along x."""
    frames = {name: np.zeros((n, *shape), np.float32) for name, shape in FRAME_ARRAYS.items()
              if name.startswith(("body/", "object/"))}
    for name in ("body/global_orient", "body/body_pose", "body/left_hand_pose", "body/right_hand_pose",
                 "object/rotation"):
        frames[name][:] = rng.normal(0.0, 0.3, frames[name].shape)
    frames["body/transl"][:] = np.stack([np.linspace(0.0, 0.4, n), 0.9 + 0.02 * rng.standard_normal(n),
                                         0.1 * rng.standard_normal(n)], 1)
    frames["object/translation"][:] = frames["body/transl"] + np.array([0.4, 0.0, 0.3])
    frames["object/scale"][:] = np.linspace(0.9, 1.1, n)
    return frames


def write_release(folder: Path, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    box = trimesh.creation.box(extents=(0.3, 0.2, 0.4))
    with StageWriter(folder, "release", "test", synthetic=True) as w:
        for seq_id, (family, gender, n) in CLIPS.items():
            row = dict(seq_id=seq_id, source=seq_id.partition("/")[0], subject=seq_id.split("/")[1].split("_")[0],
                       object="box", gender=gender, body_model=family, fps=30.0, n_frames=n,
                       text=[f"a person moves the box ({seq_id})"], action="Lift")
            betas = np.zeros(16, np.float32)
            betas[:10] = rng.normal(0.0, 1.0, 10)
            frames = random_pose_frames(n, rng)
            if family == "smplh":  # one object of constant size (the official layout holds no scale)
                frames["object/scale"][:] = 1.0
            w.add_sequence(row, frames, {"betas": betas})
            w.n_input += 1
        w.add_object("box", {"vertices": (box.vertices - box.vertices.mean(0)).astype(np.float32),
                             "faces": np.asarray(box.faces, np.int64)})
    return folder


@pytest.fixture(scope="session")
def release_dir(tmp_path_factory) -> Path:
    return write_release(tmp_path_factory.mktemp("interop") / "InterAct-X")
