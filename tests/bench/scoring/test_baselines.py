"""The trivial baselines: the pure math on hand-made arrays, and each task's baseline on the
SYNTHETIC release read back by the scoring reader and scored."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.bench.data import task_dataset
from pipeline.bench.scoring.baselines import (
    BASELINES,
    baseline_predictions,
    constant_velocity,
    mean_motion,
    random_clips,
    versus,
)
from pipeline.bench.scoring.predictions import PREDICTED, read_predictions, write_predictions
from pipeline.bench.scoring.score import prediction_layout, score_predictions


def test_random_clips_draws_train_rows_seeded():
    train = np.arange(5 * 2 * 1, dtype=np.float32).reshape(5, 2, 1)
    picked = random_clips(train, 7, seed=3)
    assert picked.shape == (7, 2, 1)
    assert all(any(np.array_equal(row, t) for t in train) for row in picked)
    np.testing.assert_array_equal(picked, random_clips(train, 7, seed=3))
    assert not np.array_equal(picked, random_clips(train, 7, seed=4))
    with pytest.raises(ValueError, match="no train samples"):
        random_clips(train[:0], 1, 0)


def test_mean_motion_averages_the_samples_that_hold_each_frame():
    train = np.array([[[1.0], [2.0], [9.0]], [[3.0], [4.0], [0.0]]], dtype=np.float32)
    mask = np.array([[True, True, True], [True, True, False]])
    np.testing.assert_allclose(mean_motion(train, mask), [[2.0], [3.0], [9.0]])  # frame 2: the first alone
    np.testing.assert_array_equal(mean_motion(train, np.zeros_like(mask)), np.zeros((3, 1)))


def test_constant_velocity_keeps_the_past_and_goes_on_linearly():
    x = np.zeros((1, 6, 2), dtype=np.float32)
    x[0, :3] = [[0, 5], [1, 5], [3, 4]]  # last past velocity (2, -1)
    x[0, 3:] = 99  # the future is not looked at
    out = constant_velocity(x, past=3)
    np.testing.assert_array_equal(out[0, :3], x[0, :3])
    np.testing.assert_allclose(out[0, 3:], [[5, 3], [7, 2], [9, 1]])
    with pytest.raises(ValueError, match="at least 2"):
        constant_velocity(x, past=1)


def test_versus_says_which_way_is_better():
    rows = versus("t2i", {"FID": 1.0, "R@3": 0.5}, {"FID": 2.0, "R@3": 0.75, "MPMPE_m": 1.0})
    assert rows["FID"] == {"model": 1.0, "baseline": 2.0, "better": "lower", "beats": True}
    assert rows["R@3"]["beats"] is False and set(rows) == {"FID", "R@3"}
    assert versus("o2h", {}, {"MPMPE_m": 1.0}) == {}  # a figure one side lacks is left out


@pytest.mark.parametrize("task", ["t2i", "o2h", "h2o", "p2f"])
def test_each_baseline_is_a_valid_predictions_file_and_scores(release, tmp_path, task):
    predictions = baseline_predictions(task, release, seed=0)
    write_predictions(tmp_path / "b.npz", predictions)
    back = read_predictions(tmp_path / "b.npz", prediction_layout(task, release))
    assert set(back.groups) == set(PREDICTED[task])
    test = task_dataset(task, release, "test", normalisation=None)
    truth = [test.raw_sample(i) for i in range(len(test))]
    for i, (_, mask, _, _) in enumerate(truth):
        for g in PREDICTED[task]:
            assert not back.groups[g][i, ~mask].any()  # zero past the clip's end
    if task == "p2f":  # the past is the truth's, the future extrapolated
        np.testing.assert_array_equal(back.groups["human"][:, :10], np.stack([t[0]["human"][:10] for t in truth]))
    if task in ("o2h", "h2o"):  # one motion for every sample, where the frames are valid
        g = PREDICTED[task][0]
        full = [i for i, t in enumerate(truth) if t[1].all()]
        assert all(np.array_equal(back.groups[g][full[0]], back.groups[g][i]) for i in full)
    figures = score_predictions(task, release, back)["metrics"]
    main = {"t2i": "MPMPE_m", "o2h": "MPMPE_m", "h2o": "T_err_m", "p2f": "MPMPE_m"}[task]
    assert np.isfinite(figures[main]) and figures[main] > 0
    assert BASELINES[task]
