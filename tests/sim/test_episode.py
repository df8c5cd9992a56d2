import numpy as np

from pipeline.sim.episode import OpenLoopPD, run_episode
from pipeline.sim.metrics import Limits, score
from pipeline.sim.reference import build_reference
from pipeline.sim.scene import clip_scene
from schemas.sim import Gain, SceneParams
from tests.sim.conftest import BOX, BOX_FACES
from tests.sim.walking import walking_clip


def test_a_diverging_simulation_is_stopped_with_the_reason(body_models_root):
    """Stiff PD at a 1/30 s step on rotor-less hinges: the integration blows up."""
    clip, frames = walking_clip(str(body_models_root))
    stiff = SceneParams(timestep=1 / 30, armature=0.0,
                        gains={part: Gain(kp=1e6, kd=0.0) for part in SceneParams().gains})
    scene = clip_scene(body_models_root, clip.body_model, clip.gender, np.asarray(clip.betas), "box", BOX,
                       BOX_FACES, stiff, what="synthetic/stiff")
    first_second = {k: v[:30] for k, v in frames.items()}
    ref = build_reference(scene.model, scene.skeleton, first_second, BOX, contact_distance=0.1)
    episode = run_episode(scene.model, ref, OpenLoopPD(ref), Limits(body_error=np.inf, object_error=np.inf))
    assert episode.unstable is not None and "t = " in episode.unstable
    assert len(episode.positions) < ref.n_frames and np.isfinite(episode.positions).all()
    assert not score(episode.positions, ref.positions, Limits()).success
