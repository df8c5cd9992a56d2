import numpy as np
import pytest

from pipeline.sim.episode import OpenLoopPD, run_episode
from pipeline.sim.metrics import Limits, score
from pipeline.sim.mpc import PredictiveSampling, tracking_cost
from pipeline.sim.reference import build_reference
from pipeline.sim.scene import clip_scene
from schemas.sim import MPCParams, SceneParams
from tests.sim.conftest import BOX, BOX_FACES
from tests.sim.walking import N_FRAMES, walking_clip


def test_tracking_cost_weighs_body_object_and_contact():
    ref = np.zeros((2, 23, 3))
    contact = np.array([[True, False], [False, False]])
    pred = np.zeros((4, 2, 23, 3))
    pred[1, :, :22, 0] = 0.1  # body 0.1 m off on both frames (the left hand's contact vector too)
    pred[2, :, 22, 1] = 0.2  # object 0.2 m off, hands in place: the hand-object vector is off too
    pred[3, 1, 20, 2] = 0.3  # left hand off where the reference has no contact
    cost = tracking_cost(pred, ref, contact, MPCParams())
    np.testing.assert_allclose(cost, [0.0, 2 * 0.01 + 0.01, 2 * 0.04 + 0.04, 0.3 ** 2 / 22])


@pytest.fixture(scope="module")
def walk(body_models_root):
    clip, frames = walking_clip(str(body_models_root))
    scene = clip_scene(body_models_root, clip.body_model, clip.gender, np.asarray(clip.betas), "box", BOX,
                       BOX_FACES, SceneParams(), what="synthetic/walk")
    return scene, build_reference(scene.model, scene.skeleton, frames, BOX, contact_distance=0.1)


@pytest.mark.slow
def test_mpc_keeps_a_walk_within_the_termination_bound(walk):
    scene, ref = walk
    limits = Limits()
    with PredictiveSampling(scene.model, ref, MPCParams()) as mpc:
        episode = run_episode(scene.model, ref, mpc, limits)
    assert episode.unstable is None and len(episode.positions) == N_FRAMES
    root_error = np.linalg.norm(episode.positions[:, 0] - ref.positions[:, 0], axis=-1)
    assert root_error.max() < 0.5
    assert score(episode.positions, ref.positions, limits).success
    assert episode.targets.shape == (N_FRAMES - 1, 63 + 2)
    assert not episode.targets[:, 63:].any()  # the box is 3 m away: no grip, none sampled
    lo, hi = scene.model.actuator_ctrlrange.T
    assert ((episode.targets >= lo) & (episode.targets <= hi)).all()


def test_open_loop_pd_replays_the_reference_targets(walk):
    scene, ref = walk
    episode = run_episode(scene.model, ref, OpenLoopPD(ref), Limits(body_error=10.0))
    np.testing.assert_array_equal(episode.targets, ref.targets[1:len(episode.targets) + 1])
    assert len(episode.positions) == N_FRAMES and episode.unstable is None
