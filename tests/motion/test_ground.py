from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.motion.align import CANDIDATE_BAND, GroundCandidates, setup_plane
from pipeline.motion.ground import (
    UP,
    contact_mask,
    fit_ground_plane,
    grouped,
    lowest_points,
    refine_ground,
)

TILT = Rotation.from_euler("xz", [9.0, -6.0], degrees=True).as_matrix()  # a camera tilted ~11 deg


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def _feet(centres: np.ndarray, seed: int = 0) -> np.ndarray:
    """Synthetic 'bodies' (T,V,3) on the floor y = 0: per frame two flat soles (25 x 10 cm)
    under a box of points above them (legs), at ``centres`` (T,2) on the floor."""
    rng = np.random.default_rng(seed)
    frames = []
    for cx, cz in centres:
        sole = rng.uniform([-0.05, 0, -0.12], [0.05, 0, 0.13], (60, 3))
        soles = np.concatenate([sole + [cx - 0.12, 0, cz], sole + [cx + 0.12, 0, cz]])
        ring = soles[:40] + [0, 0.004, 0]  # vertices just above the sole: must not win
        legs = rng.uniform([cx - 0.2, 0.01, cz - 0.1], [cx + 0.2, 1.0, cz + 0.1], (200, 3))
        frames.append(np.concatenate([soles, ring, legs]))
    return np.stack(frames)


def test_lowest_points_per_frame():
    v = np.zeros((2, 3, 3))
    v[0, :, 1] = [0.5, -0.1, 0.2]
    v[1, :, 1] = [0.0, 0.3, -0.4]
    np.testing.assert_array_equal(lowest_points(v)[:, 1], [-0.1, -0.4])


def test_contact_mask_is_per_group():
    points = np.array([[0, 0.0, 0], [0, 0.02, 0], [0, 1.0, 0], [0, 1.005, 0], [0, 1.2, 0]])
    groups = np.array([0, 0, 1, 1, 1])
    np.testing.assert_array_equal(contact_mask(points, groups, UP, 0.01), [True, False, True, True, False])


def test_plane_recovered_with_points_in_the_air_and_under_it():
    rng = np.random.default_rng(0)
    normal = TILT @ UP
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    pts = rng.uniform(-2, 2, (300, 1)) * u + rng.uniform(-2, 2, (300, 1)) * w + 0.3 * normal
    pts[::10] += normal * rng.uniform(0.1, 0.5, (30, 1))  # frames in the air
    pts[5::50] -= normal * 0.02  # a few penetrations
    plane = fit_ground_plane(pts, UP)
    assert plane.determined and _angle_deg(plane.normal, normal) < 1e-6
    assert abs(plane.height - 0.3) < 1e-9


def test_points_along_a_line_leave_the_tilt_undetermined():
    pts = np.c_[np.linspace(0, 2, 50), 0.1 * np.linspace(0, 2, 50), np.zeros(50)]
    plane = fit_ground_plane(pts, UP)
    assert not plane.determined and np.array_equal(plane.normal, UP)


def test_refine_levels_a_tilted_camera_from_flat_soles():
    walk = np.c_[np.linspace(-1, 1, 30), 0.5 * np.sin(np.linspace(0, 3, 30))]
    cam = _feet(walk) @ TILT.T  # world -> tilted camera frame (rough up = +y)
    points, groups = grouped(cam)
    plane = refine_ground(points, groups, UP)
    print(f"tilt {plane.tilt_deg():.4f} deg, truth {_angle_deg(TILT @ UP, UP):.4f}")
    assert _angle_deg(plane.normal, TILT @ UP) < 1e-4


def test_pooling_fixes_what_one_still_sequence_cannot():
    # a person standing still on one spot, facing one way, with one foot barely touching:
    # its contacts lie near a line, so its own plane is undetermined; the set-up's other
    # sequence (walking about) fixes the plane for both
    still = _feet(np.zeros((20, 2)), seed=1)[:, 60:120]  # one sole only
    still[:, :, 2] *= 0.05  # a narrow strip: contacts along a line
    walk = _feet(np.c_[np.linspace(-1, 1, 20), np.linspace(0.5, -0.5, 20)], seed=2)

    def candidates(bodies):
        points, groups = grouped(bodies @ TILT.T)
        plane = refine_ground(points, groups, UP)
        keep = contact_mask(points, groups, plane.normal, CANDIDATE_BAND)  # as ground_candidates hands on
        return GroundCandidates(points[keep].astype(np.float32), groups[keep], plane), plane

    c_still, own = candidates(still)
    c_walk, _ = candidates(walk)
    pooled = setup_plane([c_still, c_walk])
    assert not own.determined
    assert pooled.determined and _angle_deg(pooled.normal, TILT @ UP) < 1e-3
