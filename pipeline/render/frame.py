"""One picture: meshes over a checkered ground plane y = 0, seen by a camera, lit from it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.render.camera import UP, Camera
from pipeline.render.raster import downsample, rasterize, shade, shade_smooth

BODY_COLOUR = (0.45, 0.6, 0.85)
OBJECT_COLOUR = (0.85, 0.45, 0.15)
GROUND_COLOURS = ((0.86, 0.86, 0.82), (0.74, 0.74, 0.70))
BACKGROUND = (1.0, 1.0, 1.0)

# vertices (V,3), faces (F,3), colour (3,), and optionally smooth (bool, default False)
Mesh = tuple


def ground_mesh(centre: np.ndarray, half: float, tile: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checkered square of y = 0 around ``centre`` (3,): (vertices (V,3), faces (F,3), colours (F,3)).

    Tiles are fixed to the world grid (multiples of ``tile``), so the floor does not slide
    with a camera that follows the person.
    """
    lo = np.floor((np.asarray(centre)[[0, 2]] - half) / tile).astype(int)
    n = int(np.ceil(2 * half / tile)) + 1
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x0, z0 = (lo[0] + i.ravel()) * tile, (lo[1] + j.ravel()) * tile
    corners = np.stack([np.stack([x0, z0], 1), np.stack([x0 + tile, z0], 1),
                        np.stack([x0 + tile, z0 + tile], 1), np.stack([x0, z0 + tile], 1)], 1)  # (K,4,2)
    verts = np.zeros((len(x0) * 4, 3))
    verts[:, 0], verts[:, 2] = corners[..., 0].ravel(), corners[..., 1].ravel()
    base = 4 * np.arange(len(x0))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    parity = np.tile((lo[0] + i.ravel() + lo[1] + j.ravel()) % 2, 2)
    return verts, faces, np.asarray(GROUND_COLOURS)[parity]


def draw(meshes: list[Mesh], camera: Camera, supersample: int = 2, ground_half: float = 10.0) -> np.ndarray:
    """The picture (H,W,3) uint8 of ``meshes`` over the ground around the camera target.

    Rendered at ``supersample`` times the size and box-filtered down (anti-aliasing). The
    light comes from above the camera, so what the camera sees is lit. A mesh marked smooth
    (a body) is shaded through vertex normals, others flat (objects keep their edges).
    """
    big = replace(camera, width=camera.width * supersample, height=camera.height * supersample)
    light = np.asarray(camera.eye, float) - np.asarray(camera.target, float)
    light = light / np.linalg.norm(light) + 0.8 * UP
    tris, colours = [], []
    g_verts, g_faces, g_colours = ground_mesh(np.asarray(camera.target, float), ground_half)
    tris.append(big.project(g_verts[g_faces]))
    colours.append(np.repeat(g_colours[:, None], 3, axis=1))
    for vertices, faces, colour, *smooth in meshes:
        world = np.asarray(vertices, float)[np.asarray(faces)]
        tris.append(big.project(world))
        if smooth and smooth[0]:
            colours.append(shade_smooth(vertices, faces, np.asarray(colour, float), light))
        else:
            colours.append(np.repeat(shade(world, np.asarray(colour, float), light)[:, None], 3, axis=1))
    image, _ = rasterize(np.concatenate(tris), np.concatenate(colours), big.height, big.width, BACKGROUND)
    return np.round(downsample(image, supersample) * 255).astype(np.uint8)
