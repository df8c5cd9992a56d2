"""A clip from shards drawn: the body where its pelvis projects, the object drawn, same bytes."""

from __future__ import annotations

import numpy as np

from pipeline.render.clip import View, clip_cameras, pictures, render_clip, strip
from pipeline.render.frame import BODY_COLOUR, OBJECT_COLOUR
from pipeline.render.scene import clip_geometry
from pipeline.store import StageReader

VIEW = View(width=96, height=72, supersample=1)


def _hue_of(pixel: np.ndarray, rgb) -> bool:
    """Whether an 8-bit pixel is a shade (any brightness) of ``rgb``."""
    p = pixel[:3].astype(float)
    rgb = np.asarray(rgb)
    return bool(p.sum() > 20 and (p @ rgb) / (np.linalg.norm(p) * np.linalg.norm(rgb)) > 0.995)


def test_body_is_drawn_at_the_projected_pelvis_and_the_object_is_drawn(small_stage, body_models_root):
    reader = StageReader(small_stage)
    geometry = clip_geometry(reader, "grab/walk_box_0", body_models_root, frames=np.array([0, 7]))
    assert geometry.body_vertices.shape == (2, 10475, 3) and geometry.object_vertices.shape == (2, 8, 3)
    cameras = clip_cameras(geometry, VIEW)
    for k, image in enumerate(pictures(geometry, VIEW)):
        assert image.shape == (72, 96, 3) and image.dtype == np.uint8
        x, y, _ = cameras[k].project(geometry.pelvis[k])
        assert _hue_of(image[int(y), int(x)], BODY_COLOUR), f"frame {k}: no body at the pelvis ({x:.0f}, {y:.0f})"
        ox, oy, _ = cameras[k].project(geometry.object_vertices[k].mean(0))
        assert _hue_of(image[int(oy), int(ox)], OBJECT_COLOUR), f"frame {k}: no object at its centre"
        away = image[:4, :4].reshape(-1, 3)
        assert not any(_hue_of(p, BODY_COLOUR) for p in away), "the body fills the corner: camera too close"


def test_rendering_is_deterministic_and_captioned(small_stage, body_models_root):
    reader = StageReader(small_stage)
    geometry = clip_geometry(reader, "grab/walk_box_1", body_models_root, frames=np.arange(3))
    a = list(render_clip(geometry, VIEW))
    b = list(render_clip(geometry, VIEW))
    assert len(a) == 3 and all((x == y).all() for x, y in zip(a, b, strict=True))
    assert not (a[0] == a[1]).all(), "frames differ (caption time, time bar, motion)"
    bare = list(pictures(geometry, VIEW))
    assert (a[0][:12] != bare[0][:12]).any(), "the caption is written at the top"
    assert strip(geometry, VIEW).shape == (72, 3 * 96, 3)
