"""Where the samples of each task lie in a clip."""

from __future__ import annotations

import pytest

from pipeline.bench.data.tasks import TASK_SPECS, TaskSpec, sample_windows


def test_text_tasks_take_each_clip_once_from_its_first_frame_cropped_or_padded():
    spec = TASK_SPECS["t2i"]
    assert spec.length == 300 and TASK_SPECS["a2i"] == spec
    assert sample_windows(320, spec) == [(0, 300)]
    assert sample_windows(90, spec) == [(0, 90)]
    assert sample_windows(0, spec) == []


def test_windows_cover_the_clip_and_end_at_its_last_frame():
    spec = TASK_SPECS["o2h"]
    assert (spec.length, spec.stride) == (120, 60)
    assert sample_windows(240, spec) == [(0, 120), (60, 120), (120, 120)]
    assert sample_windows(200, spec) == [(0, 120), (60, 120), (80, 120)]  # the last one ends at frame 200
    assert sample_windows(50, spec) == [(0, 50)]  # padded


def test_p2f_futures_cover_every_frame_after_the_first_past_once():
    spec = TASK_SPECS["p2f"]
    assert (spec.length, spec.past) == (35, 10)
    windows = sample_windows(85, spec)
    futures = [f for s, n in windows for f in range(s + spec.past, s + n)]
    assert sorted(futures) == list(range(10, 85))
    assert sample_windows(30, spec) == []  # no full future: not a sample
    assert sample_windows(35, spec) == [(0, 35)]


@pytest.mark.parametrize("bad", [dict(length=0), dict(length=10, stride=0), dict(length=10, past=10)])
def test_a_spec_that_gives_no_samples_is_refused(bad):
    with pytest.raises(ValueError, match="expected length >= 1"):
        TaskSpec(**bad)
