"""dataset_figures: the Table-2 row of a set of clips, weighted by frames."""

from __future__ import annotations

import math

import pytest

from pipeline.quality.summary import TABLE_FIGURES, dataset_figures


def test_figures_are_means_over_all_frames():
    clips = [{"penetration_m": 0.01, "contact_ratio": 0.2, "hand_object_gap_m": 0.004, "hand_contact_frames": 10},
             {"penetration_m": 0.04, "contact_ratio": 0.5, "hand_object_gap_m": 0.010, "hand_contact_frames": 30}]
    out = dataset_figures(clips, [100, 50])
    assert out["clips"] == 2 and out["frames"] == 150
    assert out["penetration_m"] == pytest.approx((0.01 * 100 + 0.04 * 50) / 150)
    assert out["contact_ratio"] == pytest.approx((0.2 * 100 + 0.5 * 50) / 150)
    assert out["hand_object_gap_m"] == pytest.approx((0.004 * 10 + 0.010 * 30) / 40)  # over contact frames


def test_missing_figures_do_not_count():
    clips = [{"penetration_m": 0.02, "hand_object_gap_m": float("nan"), "hand_contact_frames": 0},
             {"penetration_m": None, "hand_object_gap_m": None}]
    out = dataset_figures(clips, [10, 30])
    assert out["penetration_m"] == pytest.approx(0.02) and out["hand_object_gap_m"] is None
    assert set(TABLE_FIGURES) <= set(out)
    empty = dataset_figures([], [])
    assert empty["clips"] == 0 and all(empty[k] is None for k in TABLE_FIGURES)
    assert not any(isinstance(v, float) and math.isnan(v) for v in out.values())
    with pytest.raises(ValueError, match="2 clips but 1 frame counts"):
        dataset_figures(clips, [10])
