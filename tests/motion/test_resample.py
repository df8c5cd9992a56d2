from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.motion.resample import resample_frames, split_at_gaps


def _spin(times: np.ndarray, omega: float = 2.0) -> np.ndarray:
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    return axis[None] * (omega * times)[:, None]


@pytest.mark.parametrize("fps", [120.0, 60.0, 10.0, 29.97, 25.0])
def test_constant_angular_velocity_matches_analytic(fps):
    t = np.arange(int(3 * fps)) / fps
    frames = {"object/rotation": _spin(t), "body/transl": np.stack([t, 2 * t, -t], 1), "time": t}
    out = resample_frames(frames, t, 30.0)
    t30 = out["time"]
    assert t30[-1] <= t[-1] + 1e-9 and np.allclose(np.diff(t30), 1 / 30)
    err = (Rotation.from_rotvec(out["object/rotation"]).inv() * Rotation.from_rotvec(_spin(t30))).magnitude()
    print(f"{fps} fps -> 30: max rotation error {err.max():.2e} rad")
    assert err.max() < 1e-4
    np.testing.assert_allclose(out["body/transl"], np.stack([t30, 2 * t30, -t30], 1), atol=1e-9)


def test_slerp_not_linear_on_axis_angle():
    # a half turn between two samples: linear interpolation of axis-angle goes the wrong way
    t = np.array([0.0, 1.0])
    rot = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, -3.0]])  # +3 rad and -3 rad about z: 0.28 rad apart
    out = resample_frames({"object/rotation": rot, "time": t}, t, 2.0)
    mid = Rotation.from_rotvec(out["object/rotation"][1]).magnitude()
    assert abs(mid - np.pi) < 1e-6  # the short arc passes through pi, linear would give 0


def test_gaps_split_long_and_keep_short():
    fps = 30.0
    t = np.concatenate([np.arange(0, 60), np.arange(62, 120), np.arange(150, 200)]) / fps
    pieces = split_at_gaps(t, fps, max_gap=0.5)
    assert pieces == [(0, 118), (118, 168)]  # the 3-frame gap is kept, the 1 s gap splits
    assert split_at_gaps(np.arange(100) / fps, fps, 0.0) == [(0, 100)]
