from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.quality.clip import clip_quality
from tests.optim.scenes import with_artifacts

FIGURES = ("penetration_m", "contact_ratio", "hand_object_gap_m", "hand_contact_frames", "jitter_joints",
           "jitter_object", "jitter_object_rotation", "self_penetration_m", "foot_sliding_m", "jitter_markers")


def test_figures_of_a_clean_clip(ball):
    q = clip_quality(ball.frames, ball.betas, ball.layer, ball.assets, markers=ball.markers)
    assert set(q) == set(FIGURES)
    assert q["penetration_m"] < 0.001 and q["hand_object_gap_m"] < 0.002  # made contact-exact
    assert q["contact_ratio"] > 0 and q["hand_contact_frames"] == ball.n_frames  # only the right hand
    assert q["foot_sliding_m"] == pytest.approx(0.0, abs=1e-5) and q["self_penetration_m"] == 0.0
    assert all(math.isfinite(v) for v in q.values())


@pytest.mark.parametrize("offset", [-0.01, -0.02])
def test_penetration_follows_the_injected_depth(ball, offset):
    q = clip_quality(with_artifacts(ball, offset=offset).frames, ball.betas, ball.layer, ball.assets)
    assert q["penetration_m"] == pytest.approx(-offset, abs=0.003)  # SDF grid and contact-exactness error


def test_gap_contact_and_jitter_respond_to_their_artifacts(ball):
    clean = clip_quality(ball.frames, ball.betas, ball.layer, ball.assets, markers=ball.markers)
    gap = clip_quality(with_artifacts(ball, offset=0.03).frames, ball.betas, ball.layer, ball.assets)
    assert gap["hand_object_gap_m"] > clean["hand_object_gap_m"] + 0.005
    assert gap["contact_ratio"] < clean["contact_ratio"]
    noisy = with_artifacts(ball, pose_noise=0.02, transl_noise=0.005)
    q = clip_quality(noisy.frames, ball.betas, ball.layer, ball.assets, markers=ball.markers)
    assert q["jitter_joints"] > 20 * clean["jitter_joints"] and q["foot_sliding_m"] > clean["foot_sliding_m"]


def test_hand_contact_frames_can_be_given(ball):
    contact = np.zeros((ball.n_frames, 2), dtype=bool)
    q = clip_quality(ball.frames, ball.betas, ball.layer, ball.assets, hand_contact=contact)
    assert math.isnan(q["hand_object_gap_m"]) and q["hand_contact_frames"] == 0


def test_missing_arrays_are_named(ball):
    frames = {k: v for k, v in ball.frames.items() if k != "body/body_pose"}
    with pytest.raises(KeyError, match="body/body_pose"):
        clip_quality(frames, ball.betas, ball.layer, ball.assets)
