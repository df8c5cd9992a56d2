"""Frame-change math of the native writers."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.synth.native.frames import (
    Y_UP_TO_Z_UP,
    body_root_to_frame,
    euler_frame,
    look_at_camera,
    object_pose_to_frame,
    rotation_matrices,
)

RNG = np.random.default_rng(0)


def test_z_up_is_a_proper_rotation_taking_y_to_z():
    assert np.allclose(Y_UP_TO_Z_UP @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    assert np.isclose(np.linalg.det(Y_UP_TO_Z_UP), 1.0)


def test_body_root_keeps_the_posed_body_rigidly_moved():
    """A point p of the posed body is R0 (v - J0) + J0 + t; after the change it must be Q p + c."""
    t = 5
    orient = Rotation.random(t, random_state=1).as_rotvec()
    transl = RNG.normal(size=(t, 3))
    pelvis = np.array([0.01, 0.93, -0.02])
    rest_point = np.array([0.2, 1.4, 0.1])
    q, c = euler_frame((0.3, -1.2, 0.4)), np.array([0.5, -0.2, 2.0])
    new_orient, new_transl = body_root_to_frame(orient, transl, pelvis, q, c)

    def posed(o, tr):
        return np.einsum("tij,j->ti", rotation_matrices(o), rest_point - pelvis) + pelvis + tr

    assert np.allclose(posed(new_orient, new_transl), posed(orient, transl) @ q.T + c)


def test_object_pose_of_a_shifted_template():
    t = 4
    rot = Rotation.random(t, random_state=2).as_matrix()
    trans = RNG.normal(size=(t, 3))
    shift = np.array([0.3, -0.1, 0.7])
    q, c = euler_frame((1.0, 0.2, -0.5)), np.array([1.0, 2.0, 3.0])
    centred = RNG.normal(size=(10, 3))
    rot_n, trans_n = object_pose_to_frame(rot, trans, shift, q, c)
    expected = (np.einsum("tij,nj->tni", rot, centred) + trans[:, None]) @ q.T + c
    got = np.einsum("tij,nj->tni", rot_n, centred + shift) + trans_n[:, None]
    assert np.allclose(got, expected)


def test_look_at_camera_is_opencv():
    eye, target = np.array([2.0, 1.5, 2.5]), np.array([0.0, 0.9, 0.0])
    rot, offset = look_at_camera(eye, target)
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.isclose(np.linalg.det(rot), 1.0)
    seen = rot @ target + offset
    assert np.allclose(seen[:2], 0.0) and seen[2] > 0
    assert (rot @ [0.0, 1.0, 0.0])[1] < 0
