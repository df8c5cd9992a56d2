"""Full-body step alone (default iterations, 60-frame SYNTHETIC clips)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.optim.full_body import full_body_correction
from pipeline.optim.runtime import prepare
from pipeline.quality.clip import clip_quality
from pipeline.quality.surface import layer_surface
from schemas.optim import CorrectParams
from tests.optim.scenes import marker_error, object_error, with_artifacts

PARAMS = CorrectParams()
# the full-body step as it was: the object free per frame (a spline with a control point
# per frame can take any track), pulled by contact, with a weak reconstruction and the
# body's smoothness
OLD_OBJECT = dict(object_free=True, object_knot_frames=1, contact_moves_object=True,
                  object_reconstruction_weight=10.0, object_smooth_velocity_weight=1.0,
                  object_smooth_acceleration_weight=100.0)


def _run(scene, params: CorrectParams = PARAMS):
    ctx = prepare(scene.frames, scene.betas, scene.layer, scene.assets)
    full = layer_surface(scene.layer, params.surface_vertices)
    sample = layer_surface(scene.layer, params.surface_vertices, params.body_hand_vertices)
    body, obj, result = full_body_correction(ctx, sample, params, full.subset(full.hands))
    out = dict(scene.frames)
    out.update({k: v.numpy() for k, v in {**body.arrays(), **obj.arrays()}.items()})
    return out, result


@pytest.mark.slow
def test_contact_does_not_drag_the_object_after_noisy_hands(box):
    """Guards the object chasing the hands (fixture GRAB s3_cubesmall: object jitter 0.31 ->
    0.83 m/s^2, moved up to 43 mm): the body jitters, the object is clean. With the old
    object the correction drags it frame by frame; with a free object now (a smooth change,
    detached in the contact term) and with the default (the object kept), it stays."""
    noisy = with_artifacts(box, pose_noise=0.01, transl_noise=0.003, seed=3)
    before = clip_quality(noisy.frames, box.betas, box.layer, box.assets)
    figures = {}
    for name, params in (("old", CorrectParams(**OLD_OBJECT)), ("free", CorrectParams(object_free=True)),
                         ("default", PARAMS)):
        out, result = _run(noisy, params)
        assert result.diverged is None
        q = clip_quality(out, box.betas, box.layer, box.assets)
        figures[name] = (q["jitter_object"], object_error(out, box.frames, box),
                         float(np.abs(out["object/translation"] - box.frames["object/translation"]).max()),
                         marker_error(out, box.frames, box))
    print(f"\nnoisy body, clean box: object jitter {before['jitter_object']:.3f} m/s^2, markers off the truth "
          f"{marker_error(noisy.frames, box.frames, box) * 1000:.1f} mm")
    for name, (jit, err, moved, markers) in figures.items():
        print(f"  {name:8s} object jitter {jit:.3f} m/s^2, object off the truth {err * 1000:.2f} mm "
              f"(at most {moved * 1000:.1f} mm), markers {markers * 1000:.1f} mm")
    bound = 1.1 * before["jitter_object"] + 0.05
    assert figures["old"][0] > bound and figures["old"][2] > 0.002  # the old failure, reproduced
    for name in ("free", "default"):
        jit, err, moved, markers = figures[name]
        assert jit <= bound and err < 0.001 and markers < marker_error(noisy.frames, box.frames, box)
    assert figures["default"][2] == 0.0  # the default keeps the captured object track


@pytest.mark.parametrize("offset", [-0.015, 0.015])
def test_object_artifacts_are_mended_by_the_body(box, offset):
    """The box moved sideways: one palm inside it, the other off it. The body mends both,
    the captured object track is kept (object_free false)."""
    clip = with_artifacts(box, offset=offset)
    out, result = _run(clip)
    before = clip_quality(clip.frames, box.betas, box.layer, box.assets)
    after = clip_quality(out, box.betas, box.layer, box.assets)
    human = marker_error(out, box.frames, box)
    print(f"\nbox offset {offset}: penetration {before['penetration_m']:.4f} -> {after['penetration_m']:.4f}, "
          f"gap {before['hand_object_gap_m']:.4f} -> {after['hand_object_gap_m']:.4f}, markers moved "
          f"{human * 1000:.1f} mm")
    assert result.diverged is None and result.final < result.start
    assert np.array_equal(out["object/translation"], clip.frames["object/translation"])
    if offset < 0:
        assert after["penetration_m"] < 0.5 * before["penetration_m"]
    else:
        assert after["hand_object_gap_m"] < 0.5 * before["hand_object_gap_m"]
    assert human < abs(offset)  # the arms moved, not the whole body


def test_a_clean_clip_hardly_moves(ball):
    out, _ = _run(ball)
    moved, obj = marker_error(out, ball.frames, ball), object_error(out, ball.frames, ball)
    print(f"\nclean ball: markers {moved * 1000:.2f} mm, object {obj * 1000:.2f} mm")
    assert moved < 0.002 and obj < 0.003
    assert np.isfinite(np.concatenate([v.reshape(-1) for v in out.values()])).all()
