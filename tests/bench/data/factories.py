"""A SYNTHETIC release for the task-dataset tests: random-walk bodies and objects (not
captured motion), written as split shards (tests/release/factories.py) and released by the
real `build_releases`. Markers, joints and features come from the library's
`derived_arrays` with a stand-in skinner (rigid marker and joint offsets turned by the
global orientation), so they agree with each other as the markers stage makes them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from pipeline.features.clip import derived_arrays
from pipeline.features.interaction import FeatureConfig
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.release.build import ReleaseConfig, build_releases
from schemas.split import TASKS
from tests.release.factories import Clip, write_split

N_JOINTS = 55  # smplx; derived_arrays keeps the 52 both families share
FEATURES = FeatureConfig(foot_markers=tuple(range(13)), contact_markers=tuple(range(10)))
BOX = np.array([[x, y, z] for x in (-0.2, 0.2) for y in (-0.15, 0.15) for z in (-0.1, 0.1)], dtype=np.float32)
BOX_FACES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.int64)
BPS_POINTS = 64
MARKER_SETS = {"smplh": "synthetic_smplh", "smplx": "synthetic_smplx"}  # named in the release's manifest


class RigidSkinner:
    """Stand-in for `SubsetSkinner`: fixed offsets (77 markers, 55 joints) from ``transl``,
    turned by the global orientation; joint 0 (the pelvis) sits at ``transl``."""

    def __init__(self, rng: np.random.Generator):
        body = np.array([0.3, 0.85, 0.15])
        self.markers = torch.as_tensor(rng.uniform(-1, 1, (77, 3)) * body + [0, -0.05, 0])
        joints = rng.uniform(-1, 1, (N_JOINTS, 3)) * body
        joints[0] = 0
        self.joints = torch.as_tensor(joints)

    def __call__(self, betas, pose, transl):
        R = axis_angle_to_matrix(pose[:, 0].double())
        tr = transl.double()[:, None]
        return ((self.markers @ R.transpose(1, 2) + tr).float(), (self.joints @ R.transpose(1, 2) + tr).float())


def clip_motion(clip: Clip, rng: np.random.Generator, points: dict[str, np.ndarray]):
    """(frame arrays, statics) of one SYNTHETIC clip: a body walking and turning somewhere in
    the world (start up to 3 m from the origin, any heading), the object in front of it."""
    n = clip.n_frames
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(rng.normal(0, 0.02, n))
    step = np.stack([np.sin(heading), np.zeros(n), np.cos(heading)], axis=1) * 0.01
    transl = np.array([rng.uniform(-3, 3), 0.9, rng.uniform(-3, 3)]) + np.cumsum(step, axis=0)
    tilt = rng.normal(0, 0.05, (n, 1))
    orient = np.concatenate([tilt, heading[:, None], np.zeros((n, 1))], axis=1)
    f32 = lambda x: np.asarray(x, dtype=np.float32)  # noqa: E731
    frames = {
        "body/transl": f32(transl), "body/global_orient": f32(orient),
        "body/body_pose": f32(rng.normal(0, 0.1, (n, 21, 3))),
        "body/left_hand_pose": f32(rng.normal(0, 0.1, (n, 15, 3))),
        "body/right_hand_pose": f32(rng.normal(0, 0.1, (n, 15, 3))),
        "object/rotation": f32(np.cumsum(rng.normal(0, 0.03, (n, 3)), axis=0)),
        "object/translation": f32(transl + 0.5 * step / 0.01 + [0, -0.1, 0]),
        "object/scale": f32(np.ones(n)), "time": f32(np.arange(n) / 30.0),
    }
    derived, statics = derived_arrays(frames, np.zeros(16, dtype=np.float32), RigidSkinner(rng), "smplx",
                                      points[clip.object], FEATURES)
    return {**frames, **derived}, {"betas": np.zeros(16, dtype=np.float32), **statics}


def object_assets(name: str, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A box template with SYNTHETIC surface points and a random stand-in BPS code."""
    return {"vertices": BOX, "faces": BOX_FACES,
            "sample_points": (BOX[rng.integers(0, 8, 40)] * rng.uniform(0.5, 1, (40, 1))).astype(np.float32),
            "bps": rng.normal(0, 0.1, (BPS_POINTS, 3)).astype(np.float32)}


def build_release(root: Path, clips: dict[str, list[Clip]], seed: int = 0) -> Path:
    """``root``/release/{InterAct,InterAct-X} from source -> clips; returns ``root``/release."""
    inputs = {}
    for k, (source, source_clips) in enumerate(sorted(clips.items())):
        rng = np.random.default_rng(seed + k)
        assets = {o: object_assets(o, rng) for o in sorted({c.object for c in source_clips})}
        points = {o: a["sample_points"] for o, a in assets.items()}
        inputs[source] = write_split(root / "split", source, source_clips, seed=seed + k,
                                     motion=lambda c, r, p=points: clip_motion(c, r, p),
                                     assets=lambda name, r, a=assets: a[name])
    config = ReleaseConfig(version="1.0", normalise=("markers", "features/*"), std_floor=1e-5, synthetic=True,
                           params_hash="0" * 64, marker_sets=MARKER_SETS, progress=False)
    build_releases(inputs, root / "release", config)
    return root / "release"


def splits(split: str, **per_task: str) -> dict[str, str]:
    """task -> split: ``split`` for every task but those given."""
    return {t: per_task.get(t, split) for t in TASKS}
