"""Reference motion for the simulator from release frame arrays (30 fps): the scene's joint
positions per frame, the PD targets (hinge angles) that would hold them, and the key-body /
object positions and hand contacts that tracking is scored against."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from scipy.spatial.transform import Rotation

from pipeline.geometry.rotations import axis_angle_to_quaternion
from pipeline.sim.mjcf import GRIP_BODIES, N_HINGE_ACTUATORS, SENSORS, free_address, hinge_addresses
from pipeline.sim.skeleton import N_BODY, RestSkeleton

FRAME_ARRAYS = ("body/transl", "body/global_orient", "body/body_pose", "object/rotation", "object/translation")
HANDS = (20, 21)  # the wrists: the simulated hands


class ReferenceError(ValueError):
    """Frame arrays that cannot become a reference (missing, misshapen, not finite)."""


@dataclass(frozen=True)
class Reference:
    """qpos (T,nq) the scene's joint positions per frame; qvel (T,nv) their finite differences;
    targets (T,nu) the controls that replay it: 63 hinge angles clipped into the actuators'
    ranges, then the two hands' grip (adhesion 1 where ``grip``, else 0); positions (T,23,3) the world
    positions of the 22 body joints and the object's centre; contact (T,2) left / right hand
    within ``contact_distance`` of the object's vertices (the MPC's contact cost); grip (T,2)
    left / right simulated hand touching the object's collision in the reference pose; fps."""

    qpos: np.ndarray
    qvel: np.ndarray
    targets: np.ndarray
    positions: np.ndarray
    contact: np.ndarray
    grip: np.ndarray
    fps: float

    @property
    def n_frames(self) -> int:
        return len(self.qpos)


def check_frames(frames: dict[str, np.ndarray], where: str) -> int:
    """The frame count of ``frames`` after checking the arrays a reference reads."""
    shapes = {"body/transl": (3,), "body/global_orient": (3,), "body/body_pose": (21, 3),
              "object/rotation": (3,), "object/translation": (3,)}
    n = None
    for name, tail in shapes.items():
        if name not in frames:
            raise ReferenceError(f"{where}: no frame array {name!r}; expected {FRAME_ARRAYS}")
        a = np.asarray(frames[name])
        if a.shape[1:] != tail or (n is not None and len(a) != n):
            raise ReferenceError(f"{where}: {name} has shape {a.shape}; expected ({n or 'N'}, "
                                 f"{', '.join(map(str, tail))})")
        if not np.isfinite(a).all():
            raise ReferenceError(f"{where}: {name} holds non-finite values")
        n = len(a)
    if n < 2:
        raise ReferenceError(f"{where}: {n} frames; a reference needs at least 2")
    return n


def _quaternions(axis_angle: np.ndarray) -> np.ndarray:
    """(N,3) -> (N,4) wxyz, sign-continuous over the frames (q and -q are one rotation)."""
    q = axis_angle_to_quaternion(torch.as_tensor(np.asarray(axis_angle, dtype=np.float64))).numpy()
    flip = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))
    q[1:] *= flip[:, None]
    return q


def hinge_angles(body_pose: np.ndarray) -> np.ndarray:
    """(N,21,3) local axis-angle -> (N,63) the x, y, z hinge angles of each joint, in that
    order (R = Rx Ry Rz: intrinsic XYZ, MuJoCo's composition of a body's joints), unwrapped."""
    n = len(body_pose)
    euler = Rotation.from_rotvec(np.asarray(body_pose, dtype=np.float64).reshape(-1, 3)).as_euler("XYZ")
    return np.unwrap(euler.reshape(n, 63), axis=0)


def reference_qpos(model: mujoco.MjModel, skeleton: RestSkeleton, frames: dict[str, np.ndarray]) -> np.ndarray:
    """(N,nq) scene joint positions: the humanoid's root at the posed pelvis (rest pelvis +
    transl, smplx rotates the body about it), its hinges, the object's pose."""
    n = len(frames["body/transl"])
    qpos = np.zeros((n, model.nq))
    root, obj = free_address(model, "root"), free_address(model, "object_root")
    qpos[:, root:root + 3] = skeleton.joints[0] + np.asarray(frames["body/transl"], dtype=np.float64)
    qpos[:, root + 3:root + 7] = _quaternions(frames["body/global_orient"])
    qpos[:, hinge_addresses(model)] = hinge_angles(frames["body/body_pose"])
    qpos[:, obj:obj + 3] = np.asarray(frames["object/translation"], dtype=np.float64)
    qpos[:, obj + 3:obj + 7] = _quaternions(frames["object/rotation"])
    return qpos


def positions_of(model: mujoco.MjModel, qpos: np.ndarray, data: mujoco.MjData | None = None) -> np.ndarray:
    """(N,23,3) the sensor positions (`SENSORS`: 22 body joints, object centre) of poses (N,nq);
    ``data``: scratch data to pose (its state is overwritten)."""
    data = mujoco.MjData(model) if data is None else data
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) for name in SENSORS]
    out = np.empty((len(qpos), len(SENSORS), 3))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[t] = data.xpos[ids]
    return out


def hand_contact(positions: np.ndarray, object_vertices: np.ndarray, frames: dict[str, np.ndarray],
                 distance: float) -> np.ndarray:
    """(N,2) whether each hand joint lies within ``distance`` of the posed object's vertices
    (template (V,3); pose from ``frames``)."""
    rot = Rotation.from_rotvec(np.asarray(frames["object/rotation"], dtype=np.float64)).as_matrix()
    posed = np.einsum("nij,vj->nvi", rot, object_vertices) + np.asarray(frames["object/translation"])[:, None]
    hands = positions[:, list(HANDS)]  # (N,2,3)
    gap = np.linalg.norm(hands[:, :, None] - posed[:, None], axis=-1).min(-1)
    return gap < distance


def hand_touch(model: mujoco.MjModel, qpos: np.ndarray, distance: float) -> np.ndarray:
    """(N,2) whether each hand's collision geom (left, right) lies within ``distance`` of the
    object's collision geoms in the poses (N,nq): the reference hand touches the object."""
    data = mujoco.MjData(model)
    hands = [model.body(name).id for name in GRIP_BODIES]
    hand_geoms = [[g for g in range(model.ngeom) if model.geom_bodyid[g] == b] for b in hands]
    obj = model.body("object").id
    obj_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == obj]
    out = np.zeros((len(qpos), len(hands)), dtype=bool)
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for h, geoms in enumerate(hand_geoms):
            out[t, h] = min(mujoco.mj_geomDistance(model, data, a, b, distance, None)
                            for a in geoms for b in obj_geoms) < distance
    return out


def build_reference(model: mujoco.MjModel, skeleton: RestSkeleton, frames: dict[str, np.ndarray],
                    object_vertices: np.ndarray, contact_distance: float, fps: float = 30.0,
                    where: str = "clip", grip_distance: float = 0.02) -> Reference:
    """The `Reference` of a clip's frames in a compiled scene of ``skeleton`` (`scene_xml`);
    a hand grips while its geom is within ``grip_distance`` of the object's in the reference."""
    check_frames(frames, where)
    nu = N_HINGE_ACTUATORS + len(GRIP_BODIES)
    if model.nq != 77 or model.nu != nu or N_BODY != 22:
        raise ReferenceError(f"{where}: a scene of nq {model.nq}, nu {model.nu}; expected scene_xml's 77 / {nu}")
    qpos = reference_qpos(model, skeleton, frames)
    qvel = np.zeros((len(qpos), model.nv))
    for t in range(len(qpos) - 1):
        mujoco.mj_differentiatePos(model, qvel[t], 1.0 / fps, qpos[t], qpos[t + 1])
    qvel[-1] = qvel[-2]
    lo, hi = model.actuator_ctrlrange[:N_HINGE_ACTUATORS].T
    positions = positions_of(model, qpos)
    contact = hand_contact(positions, object_vertices, frames, contact_distance)
    # grip only while the reference hand touches the object: a tracker cannot glue a free object
    grip = hand_touch(model, qpos, grip_distance)
    targets = np.concatenate([np.clip(qpos[:, hinge_addresses(model)], lo, hi), grip.astype(np.float64)], 1)
    return Reference(qpos, qvel, targets, positions, contact, grip, fps)
