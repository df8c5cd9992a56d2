"""One clip's compiled scene: the humanoid of its body model, gender and betas, and its object."""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

from pipeline.sim.mjcf import ObjectShape, compile_scene, free_address, object_shape, scene_xml
from pipeline.sim.skeleton import RestSkeleton, rest_skeleton
from schemas.sim import SceneParams


@dataclass(frozen=True)
class ClipScene:
    """xml: the MJCF document; model: it compiled; skeleton and shape: what it was built from."""

    xml: str
    model: mujoco.MjModel
    skeleton: RestSkeleton
    shape: ObjectShape


def clip_scene(body_models_root: str | os.PathLike, family: str, gender: str, betas: np.ndarray,
               object_name: str, vertices: np.ndarray, faces: np.ndarray, scene: SceneParams,
               what: str = "clip") -> ClipScene:
    """The `ClipScene` of a clip (object template already scaled); errors name ``what``."""
    skeleton = rest_skeleton(body_models_root, family, gender, betas)
    shape = object_shape(object_name, vertices, faces, scene)
    xml = scene_xml(skeleton, shape, scene, model_name=what.replace("/", "_"))
    return ClipScene(xml, compile_scene(xml, what), skeleton, shape)


def standing_pose(model: mujoco.MjModel) -> np.ndarray:
    """(nq,) the humanoid's rest pose with its lowest foot geom on the ground (y = 0)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    lowest = np.inf
    for g in range(model.ngeom):
        name = model.geom(g).name
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX and ("ankle" in name or "foot" in name):
            # a rest-pose box is axis-aligned: its half-height is size[1]
            lowest = min(lowest, data.geom_xpos[g][1] - model.geom_size[g][1])
    qpos = data.qpos.copy()
    qpos[free_address(model, "root") + 1] -= lowest
    return qpos
