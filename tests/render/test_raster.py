"""The software z-buffer: coverage, nearest-first, cut-off of what is behind the eye."""

from __future__ import annotations

import numpy as np

from pipeline.render.raster import downsample, rasterize, shade


def test_a_triangle_covers_the_pixels_inside_it_and_no_others():
    tri = np.array([[[2.0, 2.0, 1.0], [12.0, 2.0, 1.0], [2.0, 12.0, 1.0]]])
    image, depth = rasterize(tri, np.array([[1.0, 0.0, 0.0]]), 16, 16, background=(0, 0, 0))
    rows, cols = np.mgrid[0:16, 0:16] + 0.5
    inside = (cols >= 2) & (rows >= 2) & (cols + rows <= 14)
    covered = image[..., 0] > 0.5
    assert covered[inside].all() and not covered[~inside].any()
    assert np.isinf(depth[~covered]).all() and np.allclose(depth[covered], 1.0)


def test_the_nearer_triangle_wins_whatever_the_drawing_order():
    near = [[0.0, 0.0, 1.0], [20.0, 0.0, 1.0], [0.0, 20.0, 1.0]]
    far = [[0.0, 0.0, 5.0], [20.0, 0.0, 5.0], [0.0, 20.0, 5.0]]
    colours = np.array([[1.0, 0, 0], [0, 0, 1.0]])
    a, _ = rasterize(np.array([near, far]), colours, 10, 10)
    b, _ = rasterize(np.array([far, near]), colours[::-1], 10, 10)
    assert np.allclose(a[2, 2], [1, 0, 0]) and np.allclose(b[2, 2], [1, 0, 0])


def test_depth_is_interpolated_perspective_correctly():
    # one corner far away: 1/depth is affine on screen, so mid-edge depth is the harmonic mean
    tri = np.array([[[0.0, 0.0, 1.0], [64.0, 0.0, 3.0], [0.0, 64.0, 1.0]]])
    _, depth = rasterize(tri, np.ones((1, 3)), 64, 64)
    u = 32.5 / 64  # pixel (0, 32) centre along the edge from corner 0 to corner 1
    want = 1.0 / ((1 - u) / 1.0 + u / 3.0)
    assert abs(depth[0, 32] - want) < 0.01


def test_triangles_behind_the_eye_and_large_ones_are_handled():
    behind = [[0.0, 0.0, -1.0], [50.0, 0.0, 2.0], [0.0, 50.0, 2.0]]
    huge = [[-500.0, -500.0, 4.0], [900.0, -500.0, 4.0], [-500.0, 900.0, 4.0]]
    image, _ = rasterize(np.array([behind, huge]), np.array([[1.0, 0, 0], [0, 1.0, 0]]), 40, 60)
    assert np.allclose(image[..., 1], 1.0), "the big triangle covers the whole image"


def test_shading_is_two_sided_and_downsampling_averages():
    tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 0, 1]]])  # normal along -y or +y
    up, down = shade(tri, np.ones(3), np.array([0, 1.0, 0])), shade(tri[:, ::-1], np.ones(3), np.array([0, 1.0, 0]))
    assert np.allclose(up, 1.0) and np.allclose(down, 1.0)
    assert np.allclose(shade(tri, np.ones(3), np.array([1.0, 0, 0]), ambient=0.35), 0.35)
    image = np.zeros((4, 4, 3))
    image[:2, :2] = 1.0
    small = downsample(image, 2)
    assert small.shape == (2, 2, 3) and small[0, 0, 0] == 1.0 and small[1, 1, 0] == 0.0


def test_corner_colours_blend_across_the_triangle():
    tri = np.array([[[0.0, 0.0, 2.0], [64.0, 0.0, 2.0], [0.0, 64.0, 2.0]]])
    corners = np.array([[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]])
    image, _ = rasterize(tri, corners, 64, 64)
    assert image[0, 0, 0] > 0.95 and image[0, 62, 1] > 0.9 and image[62, 0, 2] > 0.9
    mid = image[0, 32]
    assert abs(mid[0] - mid[1]) < 0.05 and mid[2] < 0.05, "half way along an edge: half of each end"
    assert np.allclose(image[image.sum(-1) < 2.5].sum(-1), 1.0), "weights sum to one inside"


def test_smooth_shading_of_a_flat_mesh_is_its_flat_shading():
    from pipeline.render.raster import shade_smooth

    verts = np.array([[0.0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    corners = shade_smooth(verts, faces, np.array([1.0, 0.5, 0.0]), np.array([0.0, 1.0, 1.0]))
    flat = shade(verts[faces], np.array([1.0, 0.5, 0.0]), np.array([0.0, 1.0, 1.0]))
    assert corners.shape == (2, 3, 3) and np.allclose(corners, flat[:, None])
