from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices, rest_pelvis
from pipeline.body.models import body_layer
from pipeline.motion.align import align_sequence, ground_candidates, setup_plane
from pipeline.motion.canonical import canonicalize
from pipeline.motion.world import object_vertices, transform_sequence


def _walk(n: int = 40, seed: int = 0) -> dict[str, np.ndarray]:
    """A synthetic standing/shuffling body with an object (random smooth params, not real data)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n)[:, None]
    arc = 2.5 * t  # walks along a curve, so foot contacts spread over the floor
    return {
        "body/transl": np.hstack([0.8 * np.sin(arc), 0.0 * t, 0.8 * np.cos(arc)]) + [0.2, 0.0, -0.1],
        "body/global_orient": np.tile([0.0, 0.4, 0.0], (n, 1)) + 0.05 * np.sin(6 * t),
        "body/body_pose": 0.1 * rng.standard_normal((1, 21, 3)) * np.ones((n, 1, 1)),
        "body/left_hand_pose": np.zeros((n, 15, 3)),
        "body/right_hand_pose": np.zeros((n, 15, 3)),
        "object/rotation": np.tile([0.1, 0.2, 0.3], (n, 1)) * t,
        "object/translation": np.hstack([t, 0.5 + 0 * t, 0 * t]),
        "time": np.arange(n) / 30.0,
    }


def test_world_change_moves_vertices_rigidly(body_models_root):
    layer = body_layer(body_models_root, "smplx", "female", num_betas=16, dtype=torch.float64)
    betas = np.linspace(-1, 1, 16)
    frames = _walk()
    R = Rotation.from_euler("xyz", [90, 20, -35], degrees=True).as_matrix()
    t = np.array([0.3, -1.2, 2.0])
    moved = transform_sequence(frames, R, t, rest_pelvis(layer, betas))
    before = body_vertices(layer, frames, betas)
    after = body_vertices(layer, moved, betas)
    assert np.abs(before @ R.T + t - after).max() < 1e-7  # smplx adds 1e-8 to rotation angles
    tpl = np.random.default_rng(1).normal(size=(20, 3)) * 0.1
    ob = object_vertices(tpl, frames["object/rotation"], frames["object/translation"])
    oa = object_vertices(tpl, moved["object/rotation"], moved["object/translation"])
    assert np.abs(ob @ R.T + t - oa).max() < 1e-12


def test_align_levels_a_tilted_camera_and_grounds_at_zero(body_models_root):
    layer = body_layer(body_models_root, "smplh", "male", num_betas=16, dtype=torch.float64)
    betas = np.zeros(16)
    truth = _walk(60)
    tilt = Rotation.from_euler("x", 12, degrees=True).as_matrix()
    flip = np.diag([1.0, -1.0, -1.0])  # camera y-down
    cam_from_world = flip.T @ tilt  # world -> camera: tilt then flip
    cam = transform_sequence(truth, cam_from_world, np.array([0.1, 1.4, 3.0]), rest_pelvis(layer, betas))
    candidates = ground_candidates(cam, betas, layer, None, flip, frame_count=60)
    plane = setup_plane([candidates])
    aligned, how = align_sequence(cam, betas, layer, None, flip, plane.normal, ground_frames=30)
    v = body_vertices(layer, aligned, betas)
    truth_v = body_vertices(layer, truth, betas)
    print(f"recovered tilt {how.tilt_deg:.4f} deg (applied 12)")
    # the synthetic walk's soles are not planted flat, so its contacts fix the floor to ~0.1 deg
    assert plane.determined and abs(how.tilt_deg - 12) < 0.2
    assert abs(v[:30, :, 1].min()) < 1e-6
    # up axis agrees with the truth's: head above pelvis
    assert np.all(v[:, :, 1].max(1) > aligned["body/transl"][:, 1])
    assert abs(truth_v[..., 1].max() - truth_v[..., 1].min() - (v[..., 1].max() - v[..., 1].min())) < 0.03


def test_canonical_puts_pelvis_at_origin_facing_z(body_models_root):
    layer = body_layer(body_models_root, "smplx", "male", num_betas=10, dtype=torch.float64)
    betas = np.zeros(10)
    frames = _walk()
    _, joints = body_vertices(layer, frames, betas, joints=True)
    canon, R, t = canonicalize(frames, joints[:, 0], rest_pelvis(layer, betas))
    _, cj = body_vertices(layer, canon, betas, joints=True)
    assert np.abs(cj[0, 0, [0, 2]]).max() < 1e-9
    assert abs(cj[0, 0, 1] - joints[0, 0, 1]) < 1e-9  # height kept
    r0 = Rotation.from_rotvec(canon["body/global_orient"][0]).as_matrix()
    forward = r0 @ [0, 0, 1.0]
    assert abs(np.arctan2(forward[0], forward[2])) < 1e-9
