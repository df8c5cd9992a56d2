import numpy as np
import pytest

from pipeline.body.forward import body_vertices
from pipeline.body.models import body_layer
from pipeline.sim.reference import ReferenceError, build_reference, check_frames, hinge_angles
from pipeline.sim.scene import clip_scene
from schemas.sim import SceneParams
from tests.sim.conftest import BOX, BOX_FACES
from tests.sim.walking import walking_clip


@pytest.mark.slow
@pytest.mark.parametrize("family", ["smplh", "smplx"])
def test_scene_poses_match_the_body_model(body_models_root, family):
    clip, frames = walking_clip(str(body_models_root))
    betas = np.asarray(clip.betas)
    scene = clip_scene(body_models_root, family, clip.gender, betas, "box", BOX, BOX_FACES, SceneParams())
    ref = build_reference(scene.model, scene.skeleton, frames, BOX, contact_distance=0.1)
    layer = body_layer(body_models_root, family, clip.gender)
    every = {**frames, "body/left_hand_pose": np.zeros((len(clip.transl), 15, 3)),
             "body/right_hand_pose": np.zeros((len(clip.transl), 15, 3))}
    _, joints = body_vertices(layer, {k: v[:len(frames["body/transl"])] for k, v in every.items()}, betas,
                              joints=True)
    np.testing.assert_allclose(ref.positions[:, :22], joints[:, :22], atol=1e-4)  # metres
    np.testing.assert_allclose(ref.positions[:, 22], frames["object/translation"], atol=1e-9)
    assert not ref.contact.any()  # the box is 3 m away
    # the walk moves: the finite-difference root velocity is the pelvis's
    speed = np.linalg.norm(np.diff(joints[:, 0], axis=0) * 30, axis=-1)
    np.testing.assert_allclose(np.linalg.norm(ref.qvel[:-1, :3], axis=-1), speed, atol=1e-4)


def test_hinge_angles_compose_to_the_rotation():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    pose = rng.normal(scale=0.8, size=(5, 21, 3))
    angles = hinge_angles(pose).reshape(5, 21, 3)
    x, y, z = (Rotation.from_rotvec(np.eye(3)[i] * angles[..., i].reshape(-1, 1)) for i in range(3))
    np.testing.assert_allclose((x * y * z).as_matrix(), Rotation.from_rotvec(pose.reshape(-1, 3)).as_matrix(),
                               atol=1e-9)


def test_bad_frames_are_named():
    frames = {"body/transl": np.zeros((4, 3)), "body/global_orient": np.zeros((4, 3)),
              "body/body_pose": np.zeros((4, 21, 3)), "object/rotation": np.zeros((4, 3))}
    with pytest.raises(ReferenceError, match=r"grab/s1: no frame array 'object/translation'"):
        check_frames(frames, "grab/s1")
    frames["object/translation"] = np.zeros((3, 3))
    with pytest.raises(ReferenceError, match=r"object/translation has shape \(3, 3\); expected \(4, 3\)"):
        check_frames(frames, "grab/s1")
    frames["object/translation"] = np.full((4, 3), np.nan)
    with pytest.raises(ReferenceError, match="non-finite"):
        check_frames(frames, "grab/s1")
