from __future__ import annotations

import numpy as np
import pytest

from pipeline.optim.hand_limits import (
    estimate_hand_limits,
    hand_limits_from_stages,
    load_hand_limits,
    save_hand_limits,
    synthetic_hand_limits,
)
from pipeline.store.stage import StageWriter
from tests.store.factories import make_sequences


def test_packaged_limits_are_valid_and_labelled_synthetic():
    limits = load_hand_limits()
    assert limits.source.startswith("SYNTHETIC") and limits.n_frames > 1000
    assert (limits.upper - limits.lower).min() >= 0.2 - 1e-6  # at least the two margins
    # the fingers flex (the curl axis has the widest range) and do not flex backwards as far
    widest = (limits.upper - limits.lower)[:, :12].argmax(axis=-1)
    assert (widest == widest[0, 0]).all()


def test_estimate_is_percentiles_plus_margin_and_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    left, right = rng.uniform(-1, 1, (4000, 15, 3)), rng.uniform(0, 2, (4000, 15, 3))
    limits = estimate_hand_limits(left, right, percentile=0.5, margin=0.1, source="test data")
    assert np.allclose(limits.lower[0], -1.09, atol=0.02) and np.allclose(limits.upper[1], 2.09, atol=0.02)
    path = tmp_path / "limits.json"
    save_hand_limits(limits, path)
    again = load_hand_limits(path)
    assert np.allclose(again.lower, limits.lower, atol=1e-5) and again.source == "test data"


def test_bad_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.json"):
        load_hand_limits(tmp_path / "nope.json")
    path = tmp_path / "bad.json"
    path.write_text('{"source": "", "procedure": "", "n_frames": 1, "lower": [1], "upper": [2]}')
    with pytest.raises(ValueError, match=r"bad.json: hand limits: lower has shape \(1,\)"):
        load_hand_limits(path)


def test_re_estimate_from_stage_outputs(tmp_path):
    out = tmp_path / "align" / "grab"
    sequences = make_sequences(3, seed=1)
    with StageWriter(out, "align", "grab", synthetic=True) as writer:
        for row, frames, statics in sequences:
            writer.add_sequence(row, frames, statics)
    limits = hand_limits_from_stages([out], margin=0.0, percentile=0.0)
    left = np.concatenate([f["body/left_hand_pose"] for _, f, _ in sequences])
    assert np.allclose(limits.lower[0], left.min(axis=0), atol=1e-6)
    assert limits.n_frames == left.shape[0] and str(out) in limits.source


@pytest.mark.slow
def test_packaged_file_is_what_its_procedure_gives(body_models_root):
    """Re-runs the documented procedure on the synthetic fixtures (samples ~20 clips)."""
    packaged = load_hand_limits()
    again = synthetic_hand_limits(body_models_root)
    assert again.n_frames == packaged.n_frames
    assert np.allclose(again.lower, packaged.lower, atol=1e-4) and np.allclose(again.upper, packaged.upper, atol=1e-4)
