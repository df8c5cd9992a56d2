"""`pipeline.interop.bvh`: the file parses with the `bvh` package, and forward kinematics of
what that reader returns reproduces the joints of smplx's forward pass."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices
from pipeline.interop.bvh import bvh_text, depth_first
from pipeline.interop.clip import read_clip
from pipeline.render.scene import POSE_ARRAYS, clip_layer_of
from pipeline.store import StageReader
from tests.interop.conftest import CLIPS

bvh = pytest.importorskip("bvh", reason="the `bvh` package reads the file back (the dev extra)")

AXIS = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}


def _fk(mocap, frame: int) -> dict[str, np.ndarray]:
    """World positions of every joint at ``frame`` from the parsed file alone."""
    world: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name in mocap.get_joints_names():
        channels = mocap.joint_channels(name)
        values = mocap.frame_joint_channels(frame, name, channels)
        rot_names = [c for c in channels if c in AXIS]
        rot = Rotation.from_euler("".join(AXIS[c] for c in rot_names),
                                  [values[channels.index(c)] for c in rot_names], degrees=True).as_matrix()
        offset = np.array(mocap.joint_offset(name), dtype=np.float64)
        if "Xposition" in channels:
            offset = offset + [values[channels.index(c)] for c in ("Xposition", "Yposition", "Zposition")]
        parent = mocap.joint_parent(name)
        if parent is None:
            world[name] = (rot, offset)
        else:
            p_rot, p_pos = world[parent.name]
            world[name] = (p_rot @ rot, p_pos + p_rot @ offset)
    return {name: pos for name, (_, pos) in world.items()}


@pytest.mark.parametrize("seq_id", list(CLIPS))
def test_bvh_forward_kinematics_reproduces_the_joints(release_dir, body_models_root, seq_id):
    reader = StageReader(release_dir)
    clip = read_clip(reader, seq_id, body_models_root)
    mocap = bvh.Bvh(bvh_text(clip.rig, clip.motion))
    n = int(reader.row(seq_id)["n_frames"])
    assert mocap.nframes == n and abs(mocap.frame_time - 1 / 30) < 1e-7
    assert mocap.get_joints_names() == [clip.rig.joint_names[j] for j in depth_first(clip.rig.parents)]
    frames = {k: np.asarray(v, dtype=np.float64) for k, v in reader.frames(seq_id, POSE_ARRAYS).items()}
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    _, joints = body_vertices(layer, frames, betas, joints=True)
    worst = 0.0
    for frame in (0, n // 2, n - 1):
        got = _fk(mocap, frame)
        want = joints[frame, : len(clip.rig.joint_names)]
        worst = max(worst, max(np.linalg.norm(got[name] - want[j]) for j, name in enumerate(clip.rig.joint_names)))
    print(f"{seq_id}: BVH forward kinematics vs smplx joints, worst {worst * 1e3:.4f} mm at 3 frames")
    assert worst < 1e-3


def test_depth_first_puts_parents_first():
    parents = np.array([-1, 0, 0, 1, 2, 3])
    order = depth_first(parents)
    assert order == [0, 1, 3, 5, 2, 4]
