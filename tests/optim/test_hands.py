"""Hand step alone (the full-body step switched off), on the one-hand ball grip."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.geometry.rotations import matrix_to_axis_angle
from pipeline.optim.correct import correct_clip
from pipeline.optim.hands import hand_correction, hand_surface
from pipeline.optim.runtime import prepare
from pipeline.quality.clip import clip_quality, marker_positions
from pipeline.quality.surface import hand_joint_ids, layer_surface
from schemas.optim import CorrectParams
from tests.optim.scenes import with_artifacts

HANDS_ONLY = CorrectParams(body_iterations=0, hand_iterations=150)


def _fingertips(frames, scene) -> torch.Tensor:
    roles = scene.markers.roles
    return marker_positions(frames, scene.betas, scene.layer, scene.markers.ids[roles["right_fingertips"]])


def _fingertip_error(a, b, scene) -> float:
    return float(torch.linalg.vector_norm(_fingertips(a, scene) - _fingertips(b, scene), dim=-1).mean())




def test_flat_hands_close_around_the_ball_within_their_range_of_motion(ball, grab_hand_limits):
    flat = with_artifacts(ball, flat_hands=True)
    out, report = correct_clip(flat.frames, ball.betas, ball.layer, ball.assets, HANDS_ONLY, grab_hand_limits)
    tips_before, tips_after = _fingertip_error(flat.frames, ball.frames, ball), _fingertip_error(out, ball.frames, ball)
    print(f"\nflat hands: contact ratio {report['before_contact_ratio']:.4f} -> {report['after_contact_ratio']:.4f}, "
          f"penetration {report['before_penetration_m']:.4f} -> {report['after_penetration_m']:.4f}, "
          f"gripping fingertips off the truth {tips_before * 1000:.1f} -> {tips_after * 1000:.1f} mm")
    assert report["status"] == "corrected" and report["hand_loss_end"] < report["hand_loss_start"]
    assert report["hand_prior"] == grab_hand_limits.source
    assert report["after_contact_ratio"] > 1.5 * report["before_contact_ratio"]
    assert tips_after < tips_before  # the right hand's, around the ball (the left one touches nothing)
    assert report["after_penetration_m"] < 0.005
    for side, key in enumerate(("body/left_hand_pose", "body/right_hand_pose")):
        lower, upper = grab_hand_limits.lower[side], grab_hand_limits.upper[side]
        assert (out[key] >= lower - 0.05).all() and (out[key] <= upper + 0.05).all()
    for key in ("body/transl", "body/body_pose", "object/translation"):  # nothing else moves
        assert np.array_equal(out[key], flat.frames[key]) or np.abs(out[key] - flat.frames[key]).max() < 1e-5


def _hand_step(clip, surface, iterations: int) -> dict[str, np.ndarray]:
    ctx = prepare(clip.frames, clip.betas, clip.layer, clip.assets)
    left, right = hand_joint_ids(ctx.rotations.shape[1])
    pose = matrix_to_axis_angle(ctx.rotations[:, left + right])
    new, _ = hand_correction(ctx, pose, ctx.rotations, ctx.tensors["body/transl"], ctx.object_rotation,
                             ctx.tensors["object/translation"], surface, None,
                             CorrectParams(hand_iterations=iterations))
    return {**clip.frames, "body/left_hand_pose": new[:, :15].numpy(), "body/right_hand_pose": new[:, 15:].numpy()}


@pytest.mark.slow
def test_penetration_sees_every_hand_vertex(ball):
    """Guards the sampled hand step: with contact and penetration on 400 farthest-point
    samples per hand (the old default), contact pulled the samples onto the ball and the
    vertices between them sank in, unseen (fixture GRAB s8_apple: 0.02 -> 1.57 mm). Here a
    1 cm gap under the palm: the sampled step sinks the hand into the ball, the step on
    every hand vertex does not. Penetration is measured on every hand vertex both times."""
    clip = with_artifacts(ball, offset=0.01)
    sample = layer_surface(ball.layer, 1000, 400)
    sampled = _hand_step(clip, sample.subset(sample.hands), 300)
    every = _hand_step(clip, hand_surface(ball.layer), 300)
    before, q_sampled, q_every = (clip_quality(f, ball.betas, ball.layer, ball.assets)
                                  for f in (clip.frames, sampled, every))
    print(f"\n1 cm gap: penetration {before['penetration_m'] * 1000:.2f} mm -> sampled hands "
          f"{q_sampled['penetration_m'] * 1000:.2f} mm, every hand vertex {q_every['penetration_m'] * 1000:.2f} mm; "
          f"contact ratio {before['contact_ratio']:.4f} -> {q_sampled['contact_ratio']:.4f} / "
          f"{q_every['contact_ratio']:.4f}")
    assert hand_surface(ball.layer).ids.size > 2 * sample.hands.sum() > 0
    assert q_sampled["penetration_m"] > 0.0005  # the old failure, reproduced
    assert q_every["penetration_m"] < 0.2 * q_sampled["penetration_m"]
    assert q_every["contact_ratio"] > 1.5 * before["contact_ratio"]  # the gap still closes
