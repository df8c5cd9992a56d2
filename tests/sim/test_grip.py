"""The fingerless hands' grip (adhesion on the wrist bodies, switched by the reference's hand
contacts): a SYNTHETIC humanoid standing in its rest pose holds a 10 cm box hanging under its
right hand for a second, and drops it when the grip is off."""

import mujoco
import numpy as np
import pytest

from pipeline.sim.episode import OpenLoopPD, run_episode
from pipeline.sim.metrics import Limits, frame_errors
from pipeline.sim.mjcf import free_address
from pipeline.sim.reference import build_reference
from pipeline.sim.scene import clip_scene, standing_pose
from schemas.sim import SceneParams

SMALL_BOX = np.array([[x, y, z] for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (-0.05, 0.05)])
N = 30  # one second at 30 fps


def _carry(body_models_root, scene_params: SceneParams):
    """(scene, reference): standing still, the box's top face touching the bottom of the right hand."""
    built = clip_scene(body_models_root, "smplx", "male", np.zeros(16), "box", SMALL_BOX,
                       np.array([[0, 1, 3], [0, 3, 2]]), scene_params, what="synthetic/carry")
    model = built.model
    qpos = standing_pose(model)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    hand = model.geom("right_wrist_geom").id
    under_hand = data.geom_xpos[hand] - [0.0, model.geom_size[hand][0] + 0.05, 0.0]
    root = free_address(model, "root")
    frames = {"body/transl": np.tile(qpos[root:root + 3] - built.skeleton.joints[0], (N, 1)),
              "body/global_orient": np.zeros((N, 3)), "body/body_pose": np.zeros((N, 21, 3)),
              "object/rotation": np.zeros((N, 3)), "object/translation": np.tile(under_hand, (N, 1))}
    return built, build_reference(model, built.skeleton, frames, SMALL_BOX, contact_distance=0.1)


@pytest.mark.parametrize("gain, held", [(SceneParams().adhesion_gain, True), (0.0, False)])
def test_the_hand_holds_a_carried_box_only_with_adhesion(body_models_root, gain, held):
    built, ref = _carry(body_models_root, SceneParams(adhesion_gain=gain))
    assert ref.grip[:, 1].all() and not ref.grip[:, 0].any()  # the right hand's sphere touches the box
    np.testing.assert_array_equal(ref.targets[:, 63:], ref.grip)
    no_termination = Limits(body_error=np.inf, object_error=np.inf)
    episode = run_episode(built.model, ref, OpenLoopPD(ref), no_termination)
    assert episode.unstable is None and len(episode.positions) == N
    _, obj = frame_errors(episode.positions, ref.positions)
    if held:
        assert obj.max() < Limits().object_error  # within the 0.5 m bound for the whole clip
    else:
        assert obj[-1] > Limits().object_error  # dropped: fell past the bound
