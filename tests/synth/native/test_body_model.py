"""The writers' window on smplx: PCA coefficients, rest joints, world joint rotations."""

from __future__ import annotations

import numpy as np

from pipeline.synth.native import body_model as bm

from .conftest import make_clip


def test_pca_coefficients_are_exact_in_the_span_and_report_the_rest():
    rng = np.random.default_rng(0)
    components = np.linalg.qr(rng.normal(size=(45, 45)))[0][:12]
    mean = rng.normal(0, 0.1, 45)
    coeffs = rng.normal(size=(5, 12))
    inside = (coeffs @ components + mean).reshape(5, 15, 3)
    got, residual = bm.hand_pca_coefficients(inside, components, mean)
    assert np.allclose(got, coeffs) and residual < 1e-9
    _, outside = bm.hand_pca_coefficients(inside + 0.1 * rng.normal(size=inside.shape), components, mean)
    assert outside > 1e-3


def test_world_joint_rotations_agree_with_the_posed_skeleton(body_models_root):
    clip = make_clip(body_models_root, name="rot", gender="male", n_frames=3, seed=22)
    model = bm.body_model(body_models_root, "smplx", "male", 16)
    rest = bm.rest_joints(model, clip.betas)
    _, joints = bm.posed(model, clip)
    world = bm.world_joint_rotations(model, clip)
    parents = model.parents.numpy()
    for j in (4, 20, 30):
        p = parents[j]
        expected = joints[:, p] + np.einsum("tij,j->ti", world[:, p], rest[j] - rest[p])
        assert np.allclose(joints[:, j], expected, atol=1e-9)
    assert np.allclose(rest[0], bm.rest_pelvis(model, clip.betas))
