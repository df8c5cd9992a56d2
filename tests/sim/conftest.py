"""Scenes of the SYNTHETIC body models for the simulator tests."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.scene import ClipScene, clip_scene
from schemas.sim import SceneParams

BOX = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)])
BOX_FACES = np.array([[0, 1, 3], [0, 3, 2]])  # the hull is what collides; faces are not read


@pytest.fixture(scope="session", params=["smplh", "smplx"])
def scene(request, body_models_root) -> ClipScene:
    """A neutral-shaped humanoid of the synthetic ``family`` model and a 20 cm box."""
    betas = np.zeros(16)
    return clip_scene(body_models_root, request.param, "male", betas, "box", BOX, BOX_FACES, SceneParams(),
                      what=f"synthetic/{request.param}")
