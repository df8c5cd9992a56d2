import numpy as np

from pipeline.release.moments import RunningMoments, combine, mean_std, moments


def test_combining_clips_gives_numpys_mean_and_std_of_all_frames():
    rng = np.random.default_rng(0)
    clips = [rng.normal(100.0, 0.01, (n, 4, 3)) for n in (1, 7, 30, 2)]  # far from 0: sum-of-squares would lose digits
    acc = RunningMoments((4, 3))
    for c in clips:
        acc.add(moments(c))
    mean, std = acc.result(floor=1e-12)
    every = np.concatenate(clips)
    assert acc.count == len(every)
    np.testing.assert_allclose(mean, every.mean(axis=0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(std, every.std(axis=0), rtol=1e-9)


def test_std_is_floored_and_an_empty_set_gives_nan():
    const = np.ones((5, 2))
    mean, std = mean_std(moments(const), floor=1e-5)
    assert np.all(std == 1e-5) and np.all(mean == 1)
    mean, std = mean_std(combine(moments(np.zeros((0, 2))), moments(np.zeros((0, 2)))), floor=1e-5)
    assert np.all(np.isnan(mean)) and np.all(np.isnan(std))
