"""Full-body step alone (default iterations, 60-frame SYNTHETIC clips)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.optim.full_body import full_body_correction
from pipeline.optim.runtime import prepare
from pipeline.quality import clip_quality
from pipeline.quality.surface import layer_surface
from schemas.optim import CorrectParams
from tests.optim.scenes import marker_error, object_error, with_artifacts

PARAMS = CorrectParams()


def _run(scene):
    ctx = prepare(scene.frames, scene.betas, scene.layer, scene.assets)
    full = layer_surface(scene.layer, PARAMS.surface_vertices)
    sample = layer_surface(scene.layer, PARAMS.surface_vertices, PARAMS.body_hand_vertices)
    body, obj, result = full_body_correction(ctx, sample, PARAMS, full.subset(full.hands))
    out = dict(scene.frames)
    out.update({k: v.numpy() for k, v in {**body.arrays(), **obj.arrays()}.items()})
    return out, result


@pytest.mark.parametrize("offset", [-0.02, 0.03])
def test_object_artifacts_are_mended_mostly_by_the_object(box, offset):
    """The box moved sideways: one palm inside it, the other off it."""
    clip = with_artifacts(box, offset=offset)
    out, result = _run(clip)
    before = clip_quality(clip.frames, box.betas, box.layer, box.assets)
    after = clip_quality(out, box.betas, box.layer, box.assets)
    obj_before, obj_after = object_error(clip.frames, box.frames, box), object_error(out, box.frames, box)
    human = marker_error(out, box.frames, box)
    print(f"\nbox offset {offset}: penetration {before['penetration_m']:.4f} -> {after['penetration_m']:.4f}, "
          f"gap {before['hand_object_gap_m']:.4f} -> {after['hand_object_gap_m']:.4f}, object error "
          f"{obj_before * 1000:.1f} -> {obj_after * 1000:.1f} mm, markers moved {human * 1000:.1f} mm")
    assert result.diverged is None and result.final < result.start
    assert after["penetration_m"] < 0.25 * before["penetration_m"]
    assert after["hand_object_gap_m"] < 0.25 * before["hand_object_gap_m"]
    assert obj_after + human < obj_before


def test_a_clean_clip_hardly_moves(ball):
    out, _ = _run(ball)
    moved, obj = marker_error(out, ball.frames, ball), object_error(out, ball.frames, ball)
    print(f"\nclean ball: markers {moved * 1000:.2f} mm, object {obj * 1000:.2f} mm")
    assert moved < 0.002 and obj < 0.003
    assert np.isfinite(np.concatenate([v.reshape(-1) for v in out.values()])).all()
