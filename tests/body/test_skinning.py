from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner, full_pose


def _random_frames(n: int, seed: int, dtype=torch.float64) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "body/global_orient": torch.randn(n, 3, generator=g, dtype=dtype) * 1.0,
        "body/body_pose": torch.randn(n, 21, 3, generator=g, dtype=dtype) * 0.4,
        "body/left_hand_pose": torch.randn(n, 15, 3, generator=g, dtype=dtype) * 0.4,
        "body/right_hand_pose": torch.randn(n, 15, 3, generator=g, dtype=dtype) * 0.4,
        "body/transl": torch.randn(n, 3, generator=g, dtype=dtype),
        "betas": torch.randn(n, 16, generator=g, dtype=dtype) * 1.5,
    }


def _smplx_forward(layer, fr, family):
    n = fr["body/transl"].shape[0]
    kw = dict(betas=fr["betas"], global_orient=fr["body/global_orient"],
              body_pose=fr["body/body_pose"].reshape(n, -1),
              left_hand_pose=fr["body/left_hand_pose"].reshape(n, -1),
              right_hand_pose=fr["body/right_hand_pose"].reshape(n, -1), transl=fr["body/transl"])
    if family == "smplx":
        z = torch.zeros(n, 3, dtype=fr["betas"].dtype)
        kw.update(jaw_pose=z, leye_pose=z, reye_pose=z, expression=torch.zeros(n, 10, dtype=z.dtype))
    return layer(**kw)


@pytest.mark.parametrize("family", ["smplx", "smplh"])
@pytest.mark.parametrize("gender", ["neutral", "female"])
def test_marker_skinning_agrees_with_smplx_full_pass(body_models_root, family, gender):
    layer = body_layer(body_models_root, family, gender, num_betas=16, dtype=torch.float64)
    assert layer.num_betas == 16  # 16-beta SMPL-H is not capped at 10
    ids = load_marker_set(f"synthetic_{family}", body_models_root).ids
    extra = np.arange(0, layer.v_template.shape[0], 997)  # any other vertex subset too
    subset = np.concatenate([ids, extra])
    skinner = SubsetSkinner(layer, subset)
    fr = _random_frames(48, seed=1)
    with torch.no_grad():
        ref = _smplx_forward(layer, fr, family)
        verts, joints = skinner(fr["betas"], full_pose(fr, family), fr["body/transl"])
    err = (ref.vertices[:, subset] - verts).abs().max().item()
    jerr = (ref.joints[:, : joints.shape[1]] - joints).abs().max().item()
    print(f"{family}/{gender}: max vertex error {err:.2e} m, joint error {jerr:.2e} m")
    assert err < 1e-5 and jerr < 1e-5


def test_correctives_used_when_present(body_models_root):
    layer = body_layer(body_models_root, "smplx", "male", num_betas=10, dtype=torch.float64)
    g = torch.Generator().manual_seed(0)
    layer.posedirs = torch.randn(layer.posedirs.shape, generator=g, dtype=torch.float64) * 1e-3
    ids = load_marker_set("synthetic_smplx", body_models_root).ids
    skinner = SubsetSkinner(layer, ids)
    assert skinner.has_correctives
    fr = _random_frames(8, seed=2)
    fr["betas"] = fr["betas"][:, :10]
    with torch.no_grad():
        ref = _smplx_forward(layer, fr, "smplx")
        verts, _ = skinner(fr["betas"], full_pose(fr, "smplx"), fr["body/transl"])
    assert (ref.vertices[:, ids] - verts).abs().max().item() < 1e-5


def test_differentiable_in_pose_and_shape(body_models_root):
    layer = body_layer(body_models_root, "smplh", "male", num_betas=16)
    skinner = SubsetSkinner(layer, load_marker_set("synthetic_smplh", body_models_root).ids)
    fr = _random_frames(4, seed=3, dtype=torch.float32)
    pose = full_pose(fr, "smplh").requires_grad_(True)
    betas = fr["betas"].requires_grad_(True)
    verts, _ = skinner(betas, pose, fr["body/transl"])
    verts.square().sum().backward()
    assert torch.isfinite(pose.grad).all() and pose.grad.abs().sum() > 0
    assert betas.grad.abs().sum() > 0


def test_joint_major_rodrigues_matches_geometry():
    from pipeline.body.kinematics import local_affine, local_affine_axis_angle
    from pipeline.geometry.rotations import axis_angle_to_matrix

    g = torch.Generator().manual_seed(4)
    aa = torch.randn(6, 5, 3, generator=g, dtype=torch.float64) * 2.0
    aa[0, 0] = 0.0  # the identity and a tiny angle: the sinc form stays exact there
    aa[0, 1] = torch.tensor([1e-9, -2e-9, 3e-9], dtype=torch.float64)
    offsets = torch.randn(5, 3, generator=g, dtype=torch.float64)
    expected = local_affine(axis_angle_to_matrix(aa), offsets)
    assert torch.allclose(local_affine_axis_angle(aa, offsets), expected, atol=1e-12)


@pytest.mark.parametrize("family", ["smplx", "smplh"])
def test_one_shape_path_with_correctives_and_gradients(body_models_root, family, monkeypatch):
    """betas (B,): the folded fast path, with stand-in correctives (real models have them);
    no_grad (joint-major Rodrigues, frame batches on the thread pool) and grad (geometry's
    Rodrigues, batches in turn) give the same result."""
    import pipeline.body.skinning as skinning

    monkeypatch.setattr(skinning, "FRAME_CHUNK", 8)  # 20 frames: three batches
    layer = body_layer(body_models_root, family, "neutral", num_betas=16, dtype=torch.float64)
    g = torch.Generator().manual_seed(5)
    layer.posedirs = torch.randn(layer.posedirs.shape, generator=g, dtype=torch.float64) * 1e-3
    ids = load_marker_set(f"synthetic_{family}", body_models_root).ids
    skinner = SubsetSkinner(layer, ids)
    fr = _random_frames(20, seed=6)
    betas = fr["betas"][0]
    fr["betas"] = betas.expand(20, -1)
    for key in ("body/global_orient", "body/body_pose", "body/left_hand_pose", "body/right_hand_pose"):
        fr[key][0] = 0.0  # rest pose: gradients must stay finite at zero angles
    pose = full_pose(fr, family)
    with torch.no_grad():
        ref = _smplx_forward(layer, fr, family)
        verts, joints = skinner(betas, pose, fr["body/transl"])
    assert (ref.vertices[:, ids] - verts).abs().max().item() < 1e-5
    assert (ref.joints[:, : joints.shape[1]] - joints).abs().max().item() < 1e-5
    pose = pose.clone().requires_grad_(True)
    b = betas.clone().requires_grad_(True)
    graded, _ = skinner(b, pose, fr["body/transl"])
    assert torch.allclose(graded.detach(), verts, atol=1e-10)
    graded.square().sum().backward()
    assert torch.isfinite(pose.grad).all() and pose.grad[0].abs().sum() > 0 and b.grad.abs().sum() > 0
