from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner
from pipeline.geometry.frames import object_frame
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.optim.skinning import FixedShapeSkinning, HandSkinning
from pipeline.quality.surface import hand_joint_ids


@pytest.mark.parametrize("family", ["smplx", "smplh"])
@pytest.mark.parametrize("correctives", [False, True])
def test_fast_paths_agree_with_subset_skinning(body_models_root, family, correctives):
    layer = body_layer(body_models_root, family, "neutral", num_betas=16, dtype=torch.float64)
    if correctives:  # the synthetic models have none; real ones do
        layer.posedirs = torch.randn_like(layer.posedirs) * 1e-3  # a new buffer: layers of one file share theirs
    n_joints = int(layer.J_regressor.shape[0])
    g = torch.Generator().manual_seed(0)
    n = 12
    pose = torch.randn(n, n_joints, 3, generator=g, dtype=torch.float64) * 0.4
    betas = torch.randn(16, generator=g, dtype=torch.float64)
    transl = torch.randn(n, 3, generator=g, dtype=torch.float64)
    ids = np.arange(0, layer.v_template.shape[0], 7)
    skinner = SubsetSkinner(layer, ids)
    assert skinner.has_correctives == correctives
    verts, joints = skinner(betas, pose, transl)
    fast_verts, fast_joints = FixedShapeSkinning(skinner, betas)(axis_angle_to_matrix(pose), transl)
    assert torch.allclose(fast_verts, verts, atol=1e-10) and torch.allclose(fast_joints, joints, atol=1e-10)
    left, right = hand_joint_ids(n_joints)
    hands = HandSkinning(skinner, betas, axis_angle_to_matrix(pose), transl)
    new = pose.clone()
    new[:, left + right] += torch.randn(n, 30, 3, generator=g, dtype=torch.float64) * 0.3
    expected, _ = skinner(betas, new, transl)
    assert torch.allclose(hands(axis_angle_to_matrix(new[:, left + right])), expected, atol=1e-10)
    # skinned straight into a posed, scaled object's frame: what object_frame makes of the world vertices
    obj_r = axis_angle_to_matrix(torch.randn(n, 3, generator=g, dtype=torch.float64))
    obj_t = torch.randn(n, 3, generator=g, dtype=torch.float64)
    obj_s = 0.5 + torch.rand(n, generator=g, dtype=torch.float64)
    for scale in (None, obj_s):
        in_frame = HandSkinning(skinner, betas, axis_angle_to_matrix(pose), transl, object_pose=(obj_r, obj_t, scale))
        assert torch.allclose(in_frame(axis_angle_to_matrix(new[:, left + right])),
                              object_frame(expected, obj_r, obj_t, scale), atol=1e-10)


def test_fast_paths_carry_gradients(body_models_root):
    layer = body_layer(body_models_root, "smplx", "neutral", num_betas=10, dtype=torch.float64)
    skinner = SubsetSkinner(layer, np.arange(0, layer.v_template.shape[0], 50))
    pose = (torch.randn(3, 55, 3, dtype=torch.float64) * 0.2).requires_grad_()
    transl = torch.zeros(3, 3, dtype=torch.float64)

    def via_fast(p):
        return FixedShapeSkinning(skinner, torch.zeros(10, dtype=torch.float64))(axis_angle_to_matrix(p), transl)[0]

    def via_subset(p):
        return skinner(torch.zeros(10, dtype=torch.float64), p, transl)[0]

    weights = torch.randn(3, skinner.v_template.shape[0], 3, dtype=torch.float64)
    (grad_fast,) = torch.autograd.grad((via_fast(pose) * weights).sum(), pose)
    (grad_subset,) = torch.autograd.grad((via_subset(pose) * weights).sum(), pose)
    assert torch.allclose(grad_fast, grad_subset, atol=1e-9)
