"""A pinhole camera in the y-up world, and a camera path that follows the person.

Camera frame: x right, y up, looking along -z; a point's view depth is -z_cam. Pixel
rows grow downwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pipeline.geometry.rotations import axis_angle_to_matrix

UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class Camera:
    """Eye and target (3,) in world metres, vertical field of view, image size in pixels."""

    eye: np.ndarray
    target: np.ndarray
    width: int
    height: int
    fov_deg: float = 40.0

    @property
    def focal(self) -> float:
        """Focal length in pixels (from the vertical field of view)."""
        return 0.5 * self.height / np.tan(np.radians(self.fov_deg) / 2)

    def rotation(self) -> np.ndarray:
        """World-to-camera rotation (3,3): rows are the camera's right, up and back axes."""
        return look_at(np.asarray(self.eye, float), np.asarray(self.target, float))

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (...,3) -> (...,3): pixel column x, pixel row y, view depth."""
        cam = (np.asarray(points, float) - np.asarray(self.eye, float)) @ self.rotation().T
        depth = -cam[..., 2]
        safe = np.where(np.abs(depth) < 1e-9, 1e-9, depth)
        x = 0.5 * self.width + self.focal * cam[..., 0] / safe
        y = 0.5 * self.height - self.focal * cam[..., 1] / safe
        return np.stack([x, y, depth], axis=-1)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """World-to-camera rotation (3,3) of an eye (3,) looking at target (3,), y up on screen."""
    back = eye - target
    back = back / np.linalg.norm(back)
    right = np.cross(up, back)
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up
        right = np.array([1.0, 0.0, 0.0])
    right = right / np.linalg.norm(right)
    return np.stack([right, np.cross(back, right), back])


def heading(global_orient: np.ndarray) -> np.ndarray:
    """Body facing angle (T,) about +y: the body's +z axis turned by its root rotation.

    ``global_orient`` (T,3) axis-angle in the y-up world.
    """
    rot = axis_angle_to_matrix(torch.as_tensor(np.asarray(global_orient, float).reshape(-1, 3))).numpy()
    forward = rot[:, :, 2]
    return np.arctan2(forward[:, 0], forward[:, 2])


def smooth(track: np.ndarray, window: int) -> np.ndarray:
    """Moving average (T,D) of a track (T,D) over ``window`` frames, edges padded by repetition."""
    track = np.asarray(track, float)
    if window <= 1 or len(track) < 2:
        return track.copy()
    half = window // 2
    padded = np.concatenate([np.repeat(track[:1], half, 0), track, np.repeat(track[-1:], half, 0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.stack([np.convolve(padded[:, d], kernel, mode="valid") for d in range(track.shape[1])], axis=1)


def follow_path(pelvis: np.ndarray, facing: float, radius: float, fov_deg: float, fps: float,
                azimuth_deg: float = 40.0, elevation_deg: float = 15.0) -> tuple[np.ndarray, np.ndarray]:
    """Eyes (T,3) and targets (T,3) of a camera that follows the pelvis (T,3).

    ``fps`` is the rate of the track's samples. The target is the pelvis track smoothed over
    one second (so the picture does not shake with every step); the eye keeps a fixed offset: in
    front of the body's ``facing`` (radians about +y, at the clip's start), turned
    ``azimuth_deg`` to its right, raised ``elevation_deg``, and far enough that a sphere of
    ``radius`` about the target fills the vertical field of view.
    """
    target = smooth(pelvis, max(1, int(round(fps))))
    distance = radius / np.sin(np.radians(fov_deg) / 2)
    az, el = facing - np.radians(azimuth_deg), np.radians(elevation_deg)
    offset = distance * np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    return target + offset, target
