from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.optim.hand_limits import (
    estimate_hand_limits,
    hand_limits_from_stages,
    load_hand_limits,
    save_hand_limits,
)
from pipeline.store.stage import StageWriter
from tests.store.factories import make_sequences


def test_limits_of_the_synthetic_grab_fixture_are_valid(grab_hand_limits):
    limits = grab_hand_limits
    assert limits.n_frames > 500
    assert (limits.upper - limits.lower).min() >= 0.2 - 1e-6  # at least the two margins
    # the four fingers of a hand flex about one axis (its widest range)
    widest = (limits.upper - limits.lower)[:, :12].argmax(axis=-1)  # (2,12)
    assert (widest == widest[:, :1]).all()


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


@pytest.mark.parametrize("synthetic", [True, False])
def test_re_estimate_from_stage_outputs(tmp_path, synthetic):
    out = tmp_path / "align" / "grab"
    sequences = make_sequences(3, seed=1)
    with StageWriter(out, "align", "grab", synthetic=synthetic) as writer:
        for row, frames, statics in sequences:
            writer.add_sequence(row, frames, statics)
    limits = hand_limits_from_stages([out], margin=0.0, percentile=0.0)
    left = np.concatenate([f["body/left_hand_pose"] for _, f, _ in sequences])
    assert np.allclose(limits.lower[0], left.min(axis=0), atol=1e-6)
    assert limits.n_frames == left.shape[0] and str(out) in limits.source
    assert limits.source.startswith("SYNTHETIC") == synthetic  # the file says what it came from


def test_the_product_ships_no_limits_and_never_imports_the_fixture_generator():
    """The prior once came from a packaged file made by pipeline.synth (the fixture generator)."""
    import pipeline.optim.hand_limits as module

    root = Path(module.__file__).parent
    assert not list(root.rglob("*.json"))
    for path in root.glob("*.py"):
        assert "pipeline.synth" not in path.read_text(), path
