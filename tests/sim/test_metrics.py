import numpy as np
import pytest

from pipeline.sim.metrics import Limits, frame_errors, score


def _positions(n, body=0.0, obj=0.0):
    p = np.zeros((n, 23, 3))
    p[:, :22, 0] = body
    p[:, 22, 1] = obj
    return p


def test_frame_errors_are_mean_body_and_object_distances():
    ref = _positions(3)
    sim = _positions(3, body=0.2, obj=0.3)
    sim[:, 0, 0] = 2.4  # one joint far off: the mean over 22 moves by 0.1
    body, obj = frame_errors(sim, ref)
    np.testing.assert_allclose(body, 0.3)
    np.testing.assert_allclose(obj, 0.3)


def test_a_full_episode_within_bounds_succeeds():
    ref = _positions(10)
    sim = _positions(10, body=0.05, obj=0.25)
    s = score(sim, ref, Limits())
    assert s.success and s.frames == 10
    assert s.accuracy == 0.0  # object 0.25 m off: above the 0.2 m accuracy threshold
    assert s.body_error_mm == pytest.approx(50) and s.object_error_mm == pytest.approx(250)
    assert score(_positions(10, body=0.05, obj=0.1), ref, Limits()).accuracy == 1.0


def test_termination_ends_success_and_accuracy():
    ref = _positions(10)
    sim = _positions(10, body=0.05)
    sim[6:, :22, 0] = 0.6  # body error over 0.5 m from frame 6
    s = score(sim, ref, Limits())
    assert not s.success and s.frames == 7
    assert s.accuracy == pytest.approx(0.6)  # frames 0-5 of 10
    early = score(_positions(4, body=0.05), ref, Limits())  # stopped early (diverged)
    assert not early.success and early.accuracy == pytest.approx(0.4)
