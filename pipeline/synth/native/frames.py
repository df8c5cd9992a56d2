"""Rigid world-frame changes as the native writers need them.

A source's native frame is reached from the toolkit world (y-up, metres, ground y = 0) by
``x_native = rotation @ x_world + offset``. This module says what that map does to SMPL-family
root parameters and to object poses, and builds the frames the sources use (z-up, OpenCV
cameras, tilted and calibrated worlds). Written from sources.md alone: the readers in
``pipeline.sources`` keep their own versions on purpose (see the package docstring).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

# y-up -> z-up: a quarter turn about x, so +y becomes +z and +z becomes -y.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def rotation_matrices(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle (..., 3) -> rotation matrices (..., 3, 3)."""
    axis_angle = np.asarray(axis_angle, dtype=np.float64)
    flat = Rotation.from_rotvec(axis_angle.reshape(-1, 3)).as_matrix()
    return flat.reshape(*axis_angle.shape[:-1], 3, 3)


def axis_angles(matrices: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> axis-angle (..., 3)."""
    matrices = np.asarray(matrices, dtype=np.float64)
    flat = Rotation.from_matrix(matrices.reshape(-1, 3, 3)).as_rotvec()
    return flat.reshape(*matrices.shape[:-2], 3)


def body_root_to_frame(
    global_orient: np.ndarray,
    transl: np.ndarray,
    pelvis: np.ndarray,
    rotation: np.ndarray,
    offset: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """SMPL-family root parameters of the same posed body seen in another frame.

    smplx turns the body about its rest pelvis joint ``pelvis`` (J0, which depends on the
    shape) and adds ``transl`` afterwards, so under ``x -> rotation @ x + offset``:
    ``orient' = rotation @ orient`` and ``transl' = rotation @ (transl + J0) - J0 + offset``.

    global_orient (T,3) axis-angle, transl (T,3), pelvis (3,), rotation (3,3), offset (3,)
    -> global_orient (T,3), transl (T,3).
    """
    rotation = np.asarray(rotation, dtype=np.float64)
    pelvis = np.asarray(pelvis, dtype=np.float64)
    orient = axis_angles(rotation @ rotation_matrices(global_orient))
    moved = (np.asarray(transl, dtype=np.float64) + pelvis) @ rotation.T - pelvis + offset
    return orient, moved


def object_pose_to_frame(
    rotation: np.ndarray,
    translation: np.ndarray,
    template_shift: np.ndarray,
    frame_rotation: np.ndarray,
    frame_offset: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Pose of a shifted template in another frame.

    The clip poses the centred template ``v_c`` as ``R @ v_c + t``; a source poses its own
    template ``u = v_c + template_shift`` (a raw, uncentred file, or one centred by a
    different mean). Returns ``R', t'`` with
    ``frame_rotation @ (R @ v_c + t) + frame_offset == R' @ u + t'``.

    rotation (T,3,3), translation (T,3), template_shift (3,), frame_rotation (3,3),
    frame_offset (3,) -> rotation (T,3,3), translation (T,3).
    """
    frame_rotation = np.asarray(frame_rotation, dtype=np.float64)
    rotated = frame_rotation @ np.asarray(rotation, dtype=np.float64)
    base = np.asarray(translation, dtype=np.float64) - np.asarray(rotation) @ template_shift
    return rotated, base @ frame_rotation.T + frame_offset


def look_at_camera(eye: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World -> OpenCV camera extrinsic (x right, y down, z forward) of a camera at ``eye``
    looking at ``target`` in the y-up world.

    eye (3,), target (3,) -> rotation (3,3), offset (3,) with ``x_cam = rotation @ x + offset``.
    """
    forward = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward])
    return rotation, -rotation @ np.asarray(eye, dtype=np.float64)


def euler_frame(angles_xyz: np.ndarray) -> np.ndarray:
    """Rotation (3,3) from extrinsic x-y-z angles (3,) in radians: a tilted or calibrated world."""
    return Rotation.from_euler("xyz", angles_xyz).as_matrix()
