"""`pipeline.interop.amass`: the npz holds AMASS's keys and shapes, and smplx posed from those
keys alone (the way an AMASS reader poses them) gives the release's body."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.body.forward import body_vertices
from pipeline.interop.amass import amass_arrays, write_amass_npz
from pipeline.interop.clip import read_clip
from pipeline.render.scene import POSE_ARRAYS, clip_layer_of
from pipeline.sources.common import Z_UP_TO_Y_UP
from pipeline.store import StageReader
from tests.interop.conftest import CLIPS


def _posed_from_file(layer, data) -> np.ndarray:
    """smplx vertices from the AMASS keys, read as an AMASS loader reads them."""
    poses = torch.as_tensor(data["poses"], dtype=torch.float32)
    n = poses.shape[0]
    kwargs = dict(global_orient=poses[:, :3], body_pose=poses[:, 3:66], left_hand_pose=poses[:, -90:-45],
                  right_hand_pose=poses[:, -45:], transl=torch.as_tensor(data["trans"], dtype=torch.float32),
                  betas=torch.as_tensor(data["betas"][: layer.num_betas], dtype=torch.float32).expand(n, -1))
    if str(data["surface_model_type"]) == "smplx":
        kwargs.update(jaw_pose=poses[:, 66:69], leye_pose=poses[:, 69:72], reye_pose=poses[:, 72:75],
                      expression=torch.zeros(n, 10))
    with torch.no_grad():
        return layer(**kwargs).vertices.double().numpy()


@pytest.mark.parametrize("seq_id", list(CLIPS))
def test_npz_poses_the_same_body(release_dir, body_models_root, tmp_path, seq_id):
    reader = StageReader(release_dir)
    clip = read_clip(reader, seq_id, body_models_root)
    path = write_amass_npz(clip, tmp_path / "clip.npz")
    data = dict(np.load(path, allow_pickle=False))
    family, gender, n = CLIPS[seq_id]
    width = {"smplx": 165, "smplh": 156}[family]
    assert data["poses"].shape == (n, width) and data["trans"].shape == (n, 3) and data["betas"].shape == (16,)
    assert str(data["gender"]) == gender and float(data["mocap_frame_rate"]) == 30.0
    assert float(data["mocap_framerate"]) == 30.0 and str(data["surface_model_type"]) == family
    assert bool(data["synthetic"]) is True
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    frames = {k: np.asarray(v, dtype=np.float64) for k, v in reader.frames(seq_id, POSE_ARRAYS).items()}
    want = body_vertices(layer, frames, betas)
    assert np.abs(_posed_from_file(layer, data) - want).max() < 1e-4


def test_z_up_turns_the_body_about_the_world_origin(release_dir, body_models_root):
    seq_id = next(iter(CLIPS))
    reader = StageReader(release_dir)
    clip = read_clip(reader, seq_id, body_models_root)
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    y_up = _posed_from_file(layer, amass_arrays(clip, "y"))
    z_up = _posed_from_file(layer, amass_arrays(clip, "z"))
    assert np.abs(z_up - y_up @ Z_UP_TO_Y_UP).max() < 1e-4  # x' = R^T x with R = Z_UP_TO_Y_UP
    assert z_up[..., 2].mean() > 0.5  # standing: the body is up along +z
    with pytest.raises(ValueError, match="up axis"):
        amass_arrays(clip, "x")
