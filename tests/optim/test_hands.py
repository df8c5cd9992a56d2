"""Hand step alone (the full-body step switched off), on the one-hand ball grip."""

from __future__ import annotations

import numpy as np
import torch

from pipeline.optim import CorrectParams, correct_clip
from pipeline.optim.hand_limits import load_hand_limits
from pipeline.quality.clip import marker_positions
from tests.optim.scenes import with_artifacts

HANDS_ONLY = CorrectParams(body_iterations=0, hand_iterations=150)


def _fingertip_error(a, b, scene) -> float:
    roles = scene.markers.roles
    ids = scene.markers.ids[np.r_[roles["right_fingertips"], roles["left_fingertips"]]]
    pa, pb = (marker_positions(f, scene.betas, scene.layer, ids) for f in (a, b))
    return float(torch.linalg.vector_norm(pa - pb, dim=-1).mean())


def test_flat_hands_close_around_the_ball_within_their_range_of_motion(ball):
    flat = with_artifacts(ball, flat_hands=True)
    out, report = correct_clip(flat.frames, ball.betas, ball.layer, ball.assets, HANDS_ONLY)
    tips_before, tips_after = _fingertip_error(flat.frames, ball.frames, ball), _fingertip_error(out, ball.frames, ball)
    print(f"\nflat hands: contact ratio {report['before_contact_ratio']:.4f} -> {report['after_contact_ratio']:.4f}, "
          f"penetration {report['before_penetration_m']:.4f} -> {report['after_penetration_m']:.4f}, "
          f"fingertip error {tips_before * 1000:.1f} -> {tips_after * 1000:.1f} mm")
    assert report["status"] == "corrected" and report["hand_loss_end"] < report["hand_loss_start"]
    assert report["after_contact_ratio"] > 1.5 * report["before_contact_ratio"]
    assert tips_after < tips_before
    assert report["after_penetration_m"] < 0.005
    limits = load_hand_limits()
    for side, key in enumerate(("body/left_hand_pose", "body/right_hand_pose")):
        assert (out[key] >= limits.lower[side] - 0.05).all() and (out[key] <= limits.upper[side] + 0.05).all()
    for key in ("body/transl", "body/body_pose", "object/translation"):  # nothing else moves
        assert np.array_equal(out[key], flat.frames[key]) or np.abs(out[key] - flat.frames[key]).max() < 1e-5
