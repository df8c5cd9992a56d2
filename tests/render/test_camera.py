"""The pinhole camera and the path that follows the person."""

from __future__ import annotations

import numpy as np

from pipeline.render.camera import Camera, follow_path, heading, smooth


def test_target_projects_to_the_image_centre_and_up_is_up():
    cam = Camera(eye=np.array([1.0, 2.0, 3.0]), target=np.array([0.0, 1.0, 0.0]), width=200, height=100)
    x, y, d = cam.project(np.array([0.0, 1.0, 0.0]))
    assert abs(x - 100) < 1e-9 and abs(y - 50) < 1e-9 and abs(d - np.sqrt(11)) < 1e-9
    above = cam.project(np.array([0.0, 1.5, 0.0]))
    assert above[1] < 50, "a point above the target is drawn higher (smaller row)"
    # a point at the edge of the vertical field of view lands on the image's top row
    cam = Camera(eye=np.array([0.0, 0.0, 5.0]), target=np.zeros(3), width=100, height=100, fov_deg=90)
    assert abs(cam.project(np.array([0.0, 5.0, 0.0]))[1]) < 1e-9


def test_heading_of_a_turned_body():
    turned = np.array([[0.0, np.pi / 2, 0.0], [0.0, 0.0, 0.0]])  # 90 degrees about +y: +z -> +x
    assert np.allclose(heading(turned), [np.pi / 2, 0.0])


def test_follow_path_keeps_the_scene_in_view_and_does_not_shake():
    t = np.arange(90)
    pelvis = np.stack([0.01 * t, 0.9 + 0.02 * np.sin(t), np.zeros_like(t, dtype=float)], 1)  # bobbing walk
    eyes, targets = follow_path(pelvis, 0.0, radius=1.0, fov_deg=40, fps=30)
    assert np.abs(np.diff(targets[:, 1])).max() < 0.2 * np.abs(np.diff(pelvis[:, 1])).max()
    distance = np.linalg.norm(eyes - targets, axis=1)
    assert np.allclose(distance, 1.0 / np.sin(np.radians(20)))
    assert (eyes[:, 2] > targets[:, 2]).all(), "the camera is in front of a body facing +z"
    assert np.allclose(smooth(pelvis, 1), pelvis)
