"""Session fixtures: the SYNTHETIC contact-exact scenes of tests/optim/scenes.py (60 frames),
and range-of-motion limits estimated the way the hand-limits stage does, from GRAB."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.optim.scenes import ball_scene, box_scene

N_FRAMES = 60


@pytest.fixture(scope="session", autouse=True)
def _two_threads():
    """The machine is shared: the optimisation tests run on at most two threads."""
    before = torch.get_num_threads()
    torch.set_num_threads(min(2, before))
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def grab_hand_limits(body_models_root):
    """Limits from the clean hands of the SYNTHETIC GRAB fixture clips (30 fps), as the
    hand-limits stage estimates them from data/align/grab (its defaults)."""
    from pipeline.optim.hand_limits import estimate_hand_limits
    from pipeline.synth.motions import fixture_clips

    clips = [spec.sample(30.0, body_models_root) for spec in fixture_clips("grab")]
    return estimate_hand_limits(np.concatenate([c.left_hand_pose for c in clips]),
                                np.concatenate([c.right_hand_pose for c in clips]),
                                source="SYNTHETIC: clean hands of the GRAB fixture clips")


@pytest.fixture(scope="session")
def ball(body_models_root):
    """SMPL-X, the right hand gripping a ball."""
    return ball_scene(body_models_root, "smplx", N_FRAMES)


@pytest.fixture(scope="session")
def box(body_models_root):
    """SMPL-X, both hands holding a box."""
    return box_scene(body_models_root, "smplx", N_FRAMES)


@pytest.fixture(scope="session")
def box_smplh(body_models_root):
    """SMPL-H, both hands holding a box."""
    return box_scene(body_models_root, "smplh", N_FRAMES)
