from __future__ import annotations

import torch

from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.optim.parametrisation import BODY_JOINTS, BodyPose, ObjectPose, cubic_bspline_basis
from pipeline.quality.metrics import jitter


def test_body_and_object_round_trip_to_the_contract_arrays():
    g = torch.Generator().manual_seed(0)
    aa = torch.randn(5, 55, 3, generator=g) * 0.5
    transl = torch.randn(5, 3, generator=g)
    body = BodyPose(axis_angle_to_matrix(aa), transl)
    assert torch.allclose(body.rotations(), axis_angle_to_matrix(aa), atol=1e-5)
    arrays = body.arrays()
    assert torch.allclose(arrays["body/global_orient"], aa[:, 0], atol=1e-4)
    assert torch.allclose(arrays["body/body_pose"], aa[:, 1:BODY_JOINTS], atol=1e-4)
    obj = ObjectPose(axis_angle_to_matrix(aa[:, 0]), transl)
    assert torch.allclose(obj.arrays()["object/rotation"], aa[:, 0], atol=1e-4)


def test_step_scales_slow_the_joints_down():
    aa = torch.zeros(2, 52, 3)
    scale = torch.ones(BODY_JOINTS)
    scale[0] = 0.1
    body = BodyPose(axis_angle_to_matrix(aa), torch.zeros(2, 3), scale, transl_scale=0.5)
    with torch.no_grad():
        body.delta.fill_(1.0)
        body.delta_transl.fill_(1.0)
    moved = body.rot6d - body.anchor
    assert torch.allclose(moved[:, 0], torch.full((2, 6), 0.1)) and torch.allclose(moved[:, 1], torch.ones(2, 6))
    assert torch.allclose(body.transl, torch.full((2, 3), 0.5))


def test_the_object_moves_only_along_a_smooth_curve():
    """Guards the per-frame object of the full-body step (free per frame, it chased noisy
    hands): the best the spline can do towards white noise is smooth."""
    n, knots = 120, 10
    basis = cubic_bspline_basis(n, knots)
    assert torch.allclose(basis.sum(1), torch.ones(n), atol=1e-6) and basis.shape[1] == 12 + 3
    g = torch.Generator().manual_seed(0)
    noise = torch.randn(n, 3, generator=g) * 0.005
    fit = basis @ torch.linalg.lstsq(basis, noise).solution
    assert jitter(fit[:, None], 30.0) < 0.05 * jitter(noise[:, None], 30.0)
    obj = ObjectPose(torch.eye(3).expand(n, 3, 3), torch.zeros(n, 3), knot_frames=knots)
    with torch.no_grad():
        obj.delta_translation.fill_(0.01)  # one value on every control point: a constant offset
    assert torch.allclose(obj.translation, torch.full((n, 3), 0.01), atol=1e-6)
    assert torch.allclose(obj.rotation(), torch.eye(3).expand(n, 3, 3))
