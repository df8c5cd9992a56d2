from __future__ import annotations

import numpy as np
import pytest

from pipeline.quality.posed import check_frames, family_of


def test_family_from_the_joint_count(ball, box_smplh):
    assert family_of(ball.layer) == "smplx" and family_of(box_smplh.layer) == "smplh"


def test_frame_shapes_are_checked(ball):
    assert check_frames(ball.frames) == ball.n_frames
    bad = dict(ball.frames, **{"body/left_hand_pose": np.zeros((ball.n_frames, 45), np.float32)})
    with pytest.raises(ValueError, match=r"body/left_hand_pose has shape \(60, 45\), expected \(60, 15, 3\)"):
        check_frames(bad)


def test_non_finite_poses_are_refused(ball):
    bad = {k: v.copy() for k, v in ball.frames.items()}
    bad["object/translation"][3, 1] = np.nan
    with pytest.raises(ValueError, match="object/translation holds NaN"):
        check_frames(bad)
