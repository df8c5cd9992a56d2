"""correct_clip on SYNTHETIC clips with known truth (tests/optim/scenes.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.optim.correct import correct_clip, worse_figures
from pipeline.quality.posed import POSE_KEYS
from schemas.optim import CorrectParams
from tests.optim.scenes import marker_error, object_error, with_artifacts

ARTIFACTS = {
    "penetration": dict(offset=-0.02),
    "gap": dict(offset=0.03),
    "jitter": dict(pose_noise=0.02, transl_noise=0.005, object_noise=0.005),
    "flat hands": dict(flat_hands=True),
}


OPTIMISER_ONLY = CorrectParams(keep_if_worse=[])  # the optimisation's own result, never the kept input


def _truth_error(frames, scene) -> tuple[float, float]:
    return marker_error(frames, scene.frames, scene), object_error(frames, scene.frames, scene)


@pytest.mark.slow
@pytest.mark.parametrize("scene_name", ["ball", "box"])
def test_correction_figures_on_injected_artifacts(request, scene_name):
    """Default iterations. Penetration, gap, contact ratio and jitter move the right way; the
    clip comes closer to the clean truth for the body artifacts, and where the object was
    displaced the object is kept and the body moves to it by at most the displacement."""
    scene = request.getfixturevalue(scene_name)
    print(f"\n{scene_name}: figure before -> after (clean truth); truth error markers / object (mm)")
    for name, artifact in ARTIFACTS.items():
        clip = with_artifacts(scene, **artifact)
        if all(np.array_equal(clip.frames[k], scene.frames[k]) for k in scene.frames):
            # the box's clean hands are flat already: this is the clean clip, whose correction
            # (the same params) test_clean_clips_come_out_within_5_mm checks
            assert (name, scene_name) == ("flat hands", "box")
            print(f"  {name:11s} leaves the {scene_name} as it is: see the clean clip's test")
            continue
        out, r = correct_clip(clip.frames, scene.betas, scene.layer, scene.assets, OPTIMISER_ONLY)
        m0, o0 = _truth_error(clip.frames, scene)
        m1, o1 = _truth_error(out, scene)
        print(f"  {name:11s} pen {r['before_penetration_m']:.4f}->{r['after_penetration_m']:.4f}  "
              f"gap {r['before_hand_object_gap_m']:.4f}->{r['after_hand_object_gap_m']:.4f}  "
              f"contact {r['before_contact_ratio']:.4f}->{r['after_contact_ratio']:.4f}  "
              f"jitter {r['before_jitter_joints']:.2f}->{r['after_jitter_joints']:.2f} m/s^2  "
              f"truth error {m0 * 1000:.1f}/{o0 * 1000:.1f} -> {m1 * 1000:.1f}/{o1 * 1000:.1f}  ({r['seconds']:.1f} s)")
        assert r["status"] == "corrected"
        if name == "penetration":
            assert r["after_penetration_m"] < 0.3 * r["before_penetration_m"]
        if name == "gap":
            assert r["after_hand_object_gap_m"] < 0.3 * r["before_hand_object_gap_m"]
        elif r["before_hand_object_gap_m"] > 0.005:
            # An incidental gap of a jittering object: the object is kept, so a smoothed hand
            # closes it only where it can follow (measured 0.37x ball, 0.46x box); never wider.
            assert r["after_hand_object_gap_m"] < 0.7 * r["before_hand_object_gap_m"]
        if name == "flat hands" and scene_name == "ball":
            assert r["after_contact_ratio"] > 1.5 * r["before_contact_ratio"]
        if name == "gap":
            assert r["after_contact_ratio"] > r["before_contact_ratio"]
        if name == "jitter":
            assert r["after_jitter_joints"] < 0.25 * r["before_jitter_joints"] and m1 < 0.7 * m0
        if name == "flat hands":  # a body-only artifact
            assert m1 < m0
        elif "offset" in artifact:
            # The object is kept (issue 12: contact closes gaps by moving the body, never drags
            # the object), so a displaced object stays where it was captured and the body
            # follows it by no more than the displacement.
            assert abs(o1 - o0) < 1e-3 and m1 < abs(artifact["offset"]) + 0.005
        else:
            assert m1 + o1 < m0 + o0


@pytest.mark.parametrize("scene_name", ["ball", "box"])
def test_clean_clips_come_out_within_5_mm(request, scene_name):
    scene = request.getfixturevalue(scene_name)
    out, r = correct_clip(scene.frames, scene.betas, scene.layer, scene.assets, OPTIMISER_ONLY)
    moved, obj = marker_error(out, scene.frames, scene), object_error(out, scene.frames, scene)
    print(f"\nclean {scene_name}: markers moved {moved * 1000:.2f} mm, object {obj * 1000:.2f} mm, "
          f"penetration {r['after_penetration_m']:.4f} m, {r['seconds']:.1f} s")
    assert r["status"] == "corrected" and moved < 0.005 and obj < 0.005
    assert set(out) == set(POSE_KEYS) and all(v.dtype == np.float32 for v in out.values())


def test_worse_figures_names_what_got_worse():
    before = {"penetration_m": 0.010, "contact_ratio": 0.05, "jitter_object": 1.0}
    assert worse_figures(before, dict(before)) == []
    after = {"penetration_m": 0.011, "contact_ratio": 0.04, "jitter_object": 1.0 * 1.1 + 0.05 + 1e-6}
    assert worse_figures(before, after) == ["penetration_m 0.01 -> 0.011", "contact_ratio 0.05 -> 0.04",
                                            "jitter_object 1 -> 1.15"]
    assert worse_figures(before, {**after, "jitter_object": 1.15 - 1e-6}, ("jitter_object",)) == []
    with pytest.raises(ValueError, match="unknown figures"):
        worse_figures(before, after, ("foot_sliding_m",))


@pytest.mark.slow
def test_a_correction_that_makes_a_guarded_figure_worse_keeps_the_clip(ball):
    """Mending the ball's injected penetration lowers the contact ratio (penetrating vertices
    count as touching): guarding contact_ratio keeps the captured clip, bit for bit."""
    clip = with_artifacts(ball, **ARTIFACTS["penetration"])
    out, r = correct_clip(clip.frames, ball.betas, ball.layer, ball.assets, CorrectParams(keep_if_worse=["contact_ratio"]))
    print(f"\nkept: {r['kept']}")
    assert r["status"] == "kept" and r["kept"].startswith("contact_ratio ") and r["diverged"] == ""
    assert all(np.array_equal(out[k], clip.frames[k].astype(np.float32)) for k in POSE_KEYS)
    assert all(r[f"after_{k}"] == r[f"before_{k}"] for k in ("penetration_m", "contact_ratio", "jitter_joints"))
    assert r["body_loss_end"] < r["body_loss_start"]  # it did optimise; the result was refused


def test_a_clip_without_contact_passes_through_untouched(box):
    frames = {k: v.copy() for k, v in box.frames.items()}
    frames["object/translation"][:, 0] += 2.0  # two metres to the side
    out, r = correct_clip(frames, box.betas, box.layer, box.assets)
    assert r["status"] == "no_contact"
    assert all(np.array_equal(out[k], frames[k]) for k in POSE_KEYS)


@pytest.mark.parametrize("step", ["body", "hand"])
def test_a_diverging_optimisation_keeps_the_input_and_says_why(ball, step):
    clip = with_artifacts(ball, offset=-0.02)
    params = CorrectParams(body_lr=1e4, body_iterations=5) if step == "body" else \
        CorrectParams(body_iterations=0, hand_lr=1e4, hand_iterations=5, hand_prior_weight=1e4)
    out, r = correct_clip(clip.frames, ball.betas, ball.layer, ball.assets, params)
    print(f"\n{step}: {r['diverged']}")
    assert r["status"] == "diverged" and r["diverged"].startswith("full-body" if step == "body" else "hand")
    assert all(np.array_equal(out[k], clip.frames[k]) for k in POSE_KEYS)
    assert all(np.isfinite(v).all() for v in out.values())


def test_smplh_clips_are_corrected_too(box_smplh):
    clip = with_artifacts(box_smplh, offset=-0.02)
    out, r = correct_clip(clip.frames, clip.betas, clip.layer, clip.assets, CorrectParams(hand_iterations=50))
    print(f"\nSMPL-H box, 2 cm into the object: penetration {r['before_penetration_m']:.4f} -> "
          f"{r['after_penetration_m']:.4f} m, contact ratio {r['before_contact_ratio']:.4f} -> "
          f"{r['after_contact_ratio']:.4f} ({r['seconds']:.1f} s)")
    assert r["status"] == "corrected" and r["after_penetration_m"] < 0.3 * r["before_penetration_m"]


@pytest.mark.skipif(torch.cuda.is_available(), reason="a GPU is present: cuda runs")
def test_asking_for_cuda_without_a_gpu_runs_on_the_cpu(box):
    _, r = correct_clip(box.frames, box.betas, box.layer, box.assets,
                        CorrectParams(device="cuda", body_iterations=2, hand_iterations=2, keep_if_worse=[]))
    assert r["device"] == "cpu" and r["status"] == "corrected"
