import mujoco
import numpy as np
import pytest

from pipeline.sim.mjcf import (
    SENSORS,
    SimModelError,
    compile_scene,
    free_address,
    hinge_addresses,
    object_shape,
)
from pipeline.sim.scene import standing_pose
from pipeline.sim.skeleton import BODY_JOINTS
from schemas.sim import SceneParams
from tests.sim.conftest import BOX


def test_scene_compiles_with_a_limited_actuated_hinge_per_axis(scene):
    model = mujoco.MjModel.from_xml_string(scene.xml)
    assert model.nbody == 1 + len(BODY_JOINTS) + 1  # world, humanoid, object
    assert model.nu == 63 + 2 and model.njnt == 2 + 63
    hinges = model.actuator_trnid[:63, 0]
    assert (model.actuator_trntype[:63] == mujoco.mjtTrn.mjTRN_JOINT).all() and model.jnt_limited[hinges].all()
    np.testing.assert_allclose(model.actuator_ctrlrange[:63], model.jnt_range[hinges])
    # the hands' grip: adhesion on the wrist bodies, switched 0..1, force up to the gain
    grip = [model.actuator(f"{hand}_adhesion").id for hand in ("left_wrist", "right_wrist")]
    assert grip == [63, 64] and (model.actuator_trntype[grip] == mujoco.mjtTrn.mjTRN_BODY).all()
    assert [model.body(int(b)).name for b in model.actuator_trnid[grip, 0]] == ["left_wrist", "right_wrist"]
    np.testing.assert_allclose(model.actuator_ctrlrange[grip], [[0, 1], [0, 1]])
    np.testing.assert_allclose(model.actuator_gainprm[grip, 0], SceneParams().adhesion_gain)
    assert model.nsensordata == 3 * len(SENSORS)
    # hips take the published 800/80, the torso 1000/100
    hip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "left_hip_x")
    spine = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "spine1_y")
    assert model.actuator_gainprm[hip, 0] == 800 and model.actuator_biasprm[hip, 2] == -80
    assert model.actuator_gainprm[spine, 0] == 1000


def test_masses_follow_volume_and_density(scene):
    model = scene.model
    humanoid = model.body_subtreemass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")]
    assert 30 < humanoid < 120  # an adult-sized body of water density
    box = model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")]
    assert box == pytest.approx(500 * 0.2 ** 3, rel=1e-4)


def test_rest_pose_places_the_bodies_at_the_skeleton_joints(scene):
    data = mujoco.MjData(scene.model)
    mujoco.mj_kinematics(scene.model, data)
    ids = [mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_BODY, n) for n in BODY_JOINTS]
    np.testing.assert_allclose(data.xpos[ids], scene.skeleton.joints, atol=1e-6)


def test_humanoid_under_pd_holds_its_rest_pose(scene):
    model, data = scene.model, mujoco.MjData(scene.model)
    data.qpos[:] = standing_pose(model)
    obj = free_address(model, "object_root")
    data.qpos[obj:obj + 3] = [2.0, 0.1, 0.0]  # out of the way, on the ground
    start = data.qpos.copy()
    mujoco.mj_step(model, data, nstep=int(2.0 / model.opt.timestep))  # targets 0: the rest pose
    hinges, root = hinge_addresses(model), free_address(model, "root")
    assert np.abs(data.qpos[hinges] - start[hinges]).max() < 0.1  # rad
    assert abs(data.qpos[root + 1] - start[root + 1]) < 0.02  # the pelvis neither sinks nor falls
    assert np.linalg.norm(data.qpos[[root, root + 2]] - start[[root, root + 2]]) < 0.05
    assert np.isfinite(data.qpos).all()


def test_object_falls_and_rests_on_the_ground(scene):
    model, data = scene.model, mujoco.MjData(scene.model)
    obj = free_address(model, "object_root")
    data.qpos[obj:obj + 3] = [1.5, 0.6, 0.0]  # beside the humanoid, 50 cm above the ground
    data.qpos[obj + 3:obj + 7] = [np.cos(0.3), np.sin(0.3), 0, 0]  # tilted: it lands on an edge
    mujoco.mj_step(model, data, nstep=int(0.1 / model.opt.timestep))
    assert data.qpos[obj + 1] < 0.55 and data.qvel[model.nv - 5] < -0.5  # falling along -y
    mujoco.mj_step(model, data, nstep=int(2.4 / model.opt.timestep))
    mujoco.mj_kinematics(model, data)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    corners = BOX @ data.xmat[body].reshape(3, 3).T + data.xpos[body]
    assert abs(corners[:, 1].min()) < 0.005  # resting on y = 0, not sunk in
    assert data.qpos[obj + 1] == pytest.approx(0.1, abs=0.005)  # settled on a face
    assert np.abs(data.qvel[model.nv - 6:]).max() < 0.01


def test_flat_object_is_refused_by_name():
    flat = BOX.copy()
    flat[:, 1] = 0.0
    with pytest.raises(SimModelError, match=r"object 'plate': its 8 vertices span no volume"):
        object_shape("plate", flat, np.zeros((0, 3), int), SceneParams())


def test_compile_error_names_the_clip():
    with pytest.raises(SimModelError, match=r"grab/s1: the MJCF does not compile"):
        compile_scene("<mujoco><worldbody><geom type='nosuch'/></worldbody></mujoco>", "grab/s1")
