"""The preview picture: a labelled PNG with the body and the object drawn."""

from __future__ import annotations

import numpy as np
from PIL import Image

from pipeline.synth.clip import SYNTHETIC_LABEL
from pipeline.synth.motions import fixture_clips
from pipeline.synth.preview import render_preview

BODY_RGB = np.array([0.45, 0.6, 0.85])
OBJECT_RGB = np.array([0.85, 0.45, 0.15])


def _share_of_hue(pixels: np.ndarray, rgb: np.ndarray) -> float:
    """Share of pixels whose colour is a shade of ``rgb`` (shading scales all channels)."""
    p = pixels[..., :3].reshape(-1, 3).astype(float) / 255.0
    lit = p.sum(axis=1) > 0.15
    direction = rgb / np.linalg.norm(rgb)
    cos = (p[lit] @ direction) / np.linalg.norm(p[lit], axis=1)
    return float((cos > 0.995).mean())


def test_preview_draws_body_and_object_and_says_synthetic(body_models_root, tmp_path):
    scenes = [fixture_clips("behave")[0].sample_scene(30, body_models_root),
              fixture_clips("grab")[0].sample_scene(30, body_models_root)]
    out = render_preview([s.clip for s in scenes], body_models_root, tmp_path / "preview.png", frames=2,
                         sources=["behave", "grab"], supports=[s.support for s in scenes])
    image = Image.open(out)
    assert image.format == "PNG" and image.size[0] > 300 and image.size[1] > 400
    assert image.info.get("Description") == SYNTHETIC_LABEL
    pixels = np.asarray(image)
    body, obj = _share_of_hue(pixels, BODY_RGB), _share_of_hue(pixels, OBJECT_RGB)
    print(f"preview {image.size}: body pixels {body:.1%}, object pixels {obj:.1%}")
    assert body > 0.01 and obj > 0.001, "the body or the object is missing from the picture"
