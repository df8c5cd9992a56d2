from __future__ import annotations

import numpy as np
import pytest

from pipeline.optim.augment import augment_clip
from pipeline.optim.filter import filter_clip
from schemas.optim import AugmentParams, FilterParams

GOOD = {"origin": "augmented", "status": "augmented", "offset_m": 0.08, "object_min_height_m": 0.4,
        "penetration_m": 0.004, "parent_penetration_m": 0.003, "self_penetration_m": 0.0,
        "parent_self_penetration_m": 0.0, "align_error": 0.02, "jitter_joints": 0.5, "parent_jitter_joints": 0.3}
FRAMES = {"body/transl": np.zeros((4, 3), np.float32)}


def test_a_good_augmentation_passes():
    assert filter_clip(FRAMES, GOOD) is None


@pytest.mark.parametrize("change, reason", [
    ({"offset_m": 0.13}, "unreasonable displacement: offset_m=0.1300 > 0.12"),
    ({"object_min_height_m": -0.05}, "unreasonable displacement: object_min_height_m=-0.0500"),
    ({"penetration_m": 0.05}, "significant human-object penetration: penetration_m=0.0500 > 0.03"),
    ({"penetration_m": 0.02}, "significant human-object penetration: penetration_m=0.0200 exceeds the parent's"),
    ({"self_penetration_m": 0.04}, "self-penetration: self_penetration_m=0.0400"),
    ({"align_error": 0.2}, "failed alignment: align_error=0.2000 > 0.05"),
    ({"jitter_joints": 9.0}, "failed alignment: jitter_joints=9.000"),
    ({"align_error": float("nan")}, "failed alignment: align_error not finite"),
    ({"status": "diverged", "diverged": "loss is nan at iteration 3"}, "failed alignment: diverged (loss is nan"),
])
def test_each_rule_names_its_figure(change, reason):
    assert filter_clip(FRAMES, {**GOOD, **change}).startswith(reason)


def test_non_finite_frames_and_captured_clips():
    assert filter_clip({"body/transl": np.full((2, 3), np.nan)}, GOOD) == "non-finite values in body/transl"
    captured = {"status": "corrected", "after_penetration_m": 0.05}
    assert filter_clip(FRAMES, captured) is None  # captured clips are kept unless asked
    assert filter_clip(FRAMES, captured, FilterParams(captured=True)).startswith("significant human-object")
    with pytest.raises(KeyError, match="offset_m"):
        filter_clip(FRAMES, {"origin": "augmented", "status": "augmented"})


def test_the_filter_removes_a_planted_bad_augmentation(box):
    """An offset far beyond what the arms reach: the alignment cannot keep the contacts."""
    out, r = augment_clip(box.frames, box.betas, box.layer, box.assets,
                          AugmentParams(horizontal_range_m=0.6, vertical_range_m=0.3, iterations=100), seed=5)
    reason = filter_clip(out, r)
    print(f"\nplanted: offset {r['offset_m']:.3f} m, align error {r['align_error']:.3f}, penetration "
          f"{r['penetration_m']:.4f}: {reason}")
    assert reason is not None
