"""Session fixtures: the SYNTHETIC contact-exact scenes of tests/optim/scenes.py (60 frames)."""

from __future__ import annotations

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
