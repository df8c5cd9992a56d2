"""The optimisation tests' SYNTHETIC scenes, shared with the quality tests."""

from __future__ import annotations

import pytest

from tests.optim.scenes import ball_scene, box_scene


@pytest.fixture(scope="session")
def ball(body_models_root):
    return ball_scene(body_models_root, "smplx", 60)


@pytest.fixture(scope="session")
def box_smplh(body_models_root):
    return box_scene(body_models_root, "smplh", 60)
