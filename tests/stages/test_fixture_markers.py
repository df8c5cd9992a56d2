"""Markers over a joint of their own (ankles, heels, knees, elbows, wrists, shoulders) lie
within 10 cm of that joint in every frame: on the shards of the fixture `dvc repro`
(marked fixture_build; skipped until that build exists) and, in the normal run, on the
session's synthetic models at rest and in random poses.

Guards the packaged synthetic marker sets of old, picked on another machine's synthetic
surfaces: on a second machine they put shoulder markers 0.57 m from the shoulder joint,
wrists 0.11 m and heels 0.17 m while the fixture build still exited 0; on this one (the
models test with those files, 0cf0f73) shoulders 0.66 m, wrists 0.13 m, heels 0.15 m
(SMPL-H). Run with ``-s`` to see the figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from smplx.joint_names import JOINT_NAMES

from pipeline.body.forward import body_vertices
from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.features.clip import body_shape, clip_layer
from pipeline.store import StageReader
from schemas.params import load_params

REPO = Path(__file__).resolve().parents[2]
LIMIT_M = 0.10

# group -> (joint, label suffixes after L/R): MoSh++ labels of markers that sit over that
# joint alone (the labels of the marker sets' `names`, reference/markers.md)
JOINT_MARKERS = {
    "ankles": ("ankle", ("ANK",)),
    "heels": ("ankle", ("HEE",)),
    "knees": ("knee", ("KNE", "KNI")),
    "elbows": ("elbow", ("ELB", "ELBIN")),
    "wrists": ("wrist", ("IWR", "OWR")),
    "shoulders": ("shoulder", ("SHO",)),
}


def joint_marker_distances(markers: np.ndarray, joints: np.ndarray, names: tuple[str, ...]
                           ) -> dict[str, np.ndarray]:
    """group -> (T, M) distances of its markers to their joint.

    markers (T,77,3); joints (T,J,3), J >= 22, the body joints first in smplx's order
    (`JOINT_NAMES`, the same for SMPL-H and SMPL-X); names (77,) the marker set's labels.
    """
    out = {}
    for group, (joint, suffixes) in JOINT_MARKERS.items():
        columns = [np.linalg.norm(markers[:, names.index(f"{s[0].upper()}{suffix}")]
                                  - joints[:, JOINT_NAMES.index(f"{s}_{joint}")], axis=-1)
                   for s in ("left", "right") for suffix in suffixes]
        out[group] = np.stack(columns, axis=1)
    return out


def _worst(distances: dict[str, np.ndarray], what: str) -> dict[str, float]:
    worst = {g: float(d.max()) for g, d in distances.items()}
    print(f"\n{what}: max marker-to-joint distance " + ", ".join(f"{g} {100 * m:.1f} cm" for g, m in worst.items()))
    return worst


@pytest.mark.parametrize("family", ["smplh", "smplx"])
def test_joint_markers_near_their_joints_on_the_models(body_models_root, family):
    """The session's marker set on its own models: rest pose and 32 random poses and shapes."""
    layer = body_layer(body_models_root, family, "neutral", num_betas=16, dtype=torch.float64)
    markers = load_marker_set(f"synthetic_{family}", body_models_root)
    g = torch.Generator().manual_seed(0)
    n = 33
    frames = {
        "body/global_orient": torch.randn(n, 3, generator=g, dtype=torch.float64),
        "body/body_pose": 0.4 * torch.randn(n, 21, 3, generator=g, dtype=torch.float64),
        "body/left_hand_pose": 0.4 * torch.randn(n, 15, 3, generator=g, dtype=torch.float64),
        "body/right_hand_pose": 0.4 * torch.randn(n, 15, 3, generator=g, dtype=torch.float64),
        "body/transl": torch.randn(n, 3, generator=g, dtype=torch.float64),
    }
    betas = 1.5 * torch.randn(n, 16, generator=g, dtype=torch.float64)
    for key in ("body/global_orient", "body/body_pose", "body/left_hand_pose", "body/right_hand_pose"):
        frames[key][0] = 0.0  # frame 0: the rest pose
    betas[0] = 0.0
    with torch.no_grad():
        points, joints = SubsetSkinner(layer, markers.ids)(betas, full_pose(frames, family), frames["body/transl"])
    worst = _worst(joint_marker_distances(points.numpy(), joints.numpy(), markers.names),
                   f"{family} rest + {n - 1} random poses")
    assert all(m < LIMIT_M for m in worst.values()), worst


def _fixture_params():
    params = load_params(REPO / "params.yaml")
    root = params.body_models.root if params.body_models.root.is_absolute() else REPO / params.body_models.root
    data = params.data_dir if params.data_dir.is_absolute() else REPO / params.data_dir
    return params, root, data


@pytest.mark.fixture_build
@pytest.mark.slow
@pytest.mark.parametrize("source", sorted(load_params(REPO / "params.yaml").sources))
def test_joint_markers_near_their_joints_on_the_fixture_build(fixture_build, source):
    """Every frame of data/markers/<source>/: the stage's markers against the joints of the
    clip's own body model (smplx's full forward pass, subject template included)."""
    params, root, data = _fixture_params()
    stage = data / "markers" / source
    if not (stage / "sequences.parquet").is_file():
        pytest.skip(f"{stage} is absent: run the fixture build (`dvc repro markers@{source}`) first")
    reader = StageReader(stage)
    statics = reader.statics()
    template_keys = sorted(f"{g}/{k}" for g, sub in statics.groups() for k, _ in sub.arrays())
    per_group: dict[str, list[np.ndarray]] = {}
    n_frames = 0
    for seq_id in reader.seq_ids:
        row = reader.row(seq_id)
        family = row["body_model"]
        num_betas, key = body_shape(row, template_keys)
        layer = clip_layer(str(root), family, row["gender"], num_betas, key, str(stage))
        frames = reader.frames(seq_id)
        _, joints = body_vertices(layer, frames, reader.static(seq_id, "betas")[:num_betas], joints=True)
        names = load_marker_set(params.markers.sets[family], root).names
        for group, d in joint_marker_distances(np.asarray(frames["markers"]), joints, names).items():
            per_group.setdefault(group, []).append(d.max(axis=1))
        n_frames += len(joints)
    assert n_frames > 0, f"{stage}: no frames"
    worst = _worst({g: np.concatenate(d) for g, d in per_group.items()},
                   f"{source}: {len(reader.seq_ids)} clips, {n_frames} frames")
    assert all(m < LIMIT_M for m in worst.values()), worst
