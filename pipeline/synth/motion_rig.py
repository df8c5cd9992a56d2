"""The posable body behind the SYNTHETIC motions: rest skeleton, hand geometry, FK and IK.

The body is posed only through the public ``smplx`` package (model forward pass and its
``batch_rigid_transform``); nothing here reads a source or shares convention code with the
readers. Body frame as in SMPL: y up, the body faces +z, its left is +x; in the rest
(T) pose the arms lie along +-x with the palms facing down (-y).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import smplx
import torch
from scipy.spatial.transform import Rotation
from smplx.lbs import batch_rigid_transform

# The 22 body joints shared by SMPL-H and SMPL-X, in their order.
BODY_JOINT_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
)
J = {name: k for k, name in enumerate(BODY_JOINT_NAMES)}
SIDES = ("left", "right")
# Per hand, 15 joints in the order of the hand pose: index, middle, pinky, ring, thumb (3 each).
FINGER_SEGMENTS = 3
# Flexion of the three segments of a finger (and the thumb) at curl 1 (radians).
FINGER_FLEXION = np.array([0.95, 1.15, 0.75])
THUMB_FLEXION = np.array([0.35, 0.55, 0.55])
PALM_NORMAL_REST = np.array([0.0, -1.0, 0.0])
HOOK_REACH = 0.03  # a hooked handle lies this far beyond the finger bases (m)
FINGER_DIRECTION_REST = {"left": np.array([1.0, 0.0, 0.0]), "right": np.array([-1.0, 0.0, 0.0])}
# The elbows flex forward about -y (left) / +y (right); knees flex backward about +x.
ELBOW_HINGE = {"left": np.array([0.0, -1.0, 0.0]), "right": np.array([0.0, 1.0, 0.0])}
KNEE_HINGE = np.array([1.0, 0.0, 0.0])


# ---------------------------------------------------------------- rotations (scipy)


def rotvec_to_mat(rotvec: np.ndarray) -> np.ndarray:
    """(...,3) axis-angle -> (...,3,3)."""
    rotvec = np.asarray(rotvec, float)
    return Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(*rotvec.shape[:-1], 3, 3)


def mat_to_rotvec(mats: np.ndarray) -> np.ndarray:
    """(...,3,3) -> (...,3) axis-angle."""
    mats = np.asarray(mats, float)
    return Rotation.from_matrix(mats.reshape(-1, 3, 3)).as_rotvec().reshape(*mats.shape[:-2], 3)


def axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations about one unit ``axis`` (3,) by ``angle`` (T,) -> (T,3,3)."""
    angle = np.atleast_1d(np.asarray(angle, float))
    return rotvec_to_mat(angle[:, None] * np.asarray(axis, float)[None])


def yaw_rotation(psi: np.ndarray) -> np.ndarray:
    """Rotation about +y by ``psi`` (T,) -> (T,3,3)."""
    return axis_rotation(np.array([0.0, 1.0, 0.0]), psi)


def frame_rotation(f_from: np.ndarray, n_from: np.ndarray, f_to: np.ndarray, n_to: np.ndarray) -> np.ndarray:
    """The rotation taking the orthonormal pair (f_from, n_from) onto (f_to, n_to) ((...,3) each,
    n_to is orthogonalised against f_to) -> (...,3,3)."""

    def frame(f, n):
        f = f / np.linalg.norm(f, axis=-1, keepdims=True)
        n = n - (n * f).sum(-1, keepdims=True) * f
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        return np.stack([f, n, np.cross(f, n)], axis=-1)

    f_from, n_from, f_to, n_to = np.broadcast_arrays(*(np.asarray(a, float) for a in (f_from, n_from, f_to, n_to)))
    return frame(f_to, n_to) @ np.swapaxes(frame(f_from, n_from), -1, -2)


def hand_rotation(side: str, finger_dir: np.ndarray, palm_normal: np.ndarray) -> np.ndarray:
    """Rotation (3,3) taking the rest hand to fingers along ``finger_dir`` with the palm facing
    ``palm_normal`` (both (3,), any frame)."""
    return frame_rotation(FINGER_DIRECTION_REST[side], PALM_NORMAL_REST, finger_dir, palm_normal)


# ---------------------------------------------------------------- the body model


@lru_cache(maxsize=8)
def body_model(root: str, model_type: str, gender: str):
    """The smplx model (float64, 16 betas, full flat-mean hands) of ``model_type`` smplx|smplh."""
    if model_type not in ("smplx", "smplh"):
        raise ValueError(f"body_model {model_type!r}: expected 'smplx' or 'smplh'")
    return smplx.create(str(root), model_type=model_type, gender=gender, ext="npz", num_betas=16,
                        use_pca=False, flat_hand_mean=True, dtype=torch.float64)


@dataclass(frozen=True, eq=False)
class Rig:
    """One body shape at rest, with what the motion synthesis needs to pose it.

    joints (J,3) and vertices (V,3) are the rest (zero pose) positions without translation;
    ``floor`` is the rest height of the lowest vertex. Per side: ``hand_joints`` (15,) joint
    ids, ``hand_vertices`` and ``foot_vertices`` vertex ids, ``palm_point`` / ``hook_point``
    (3,) points on the palm surface below the palm's centre / the finger bases relative to
    the wrist joint, ``curl_axes`` (15,3) flexion axes.
    """

    model_type: str
    model: object
    betas: np.ndarray
    parents: np.ndarray
    joints: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    floor: float
    hand_joints: dict
    hand_vertices: dict
    foot_vertices: dict
    palm_point: dict
    hook_point: dict
    curl_axes: dict

    @property
    def n_joints(self) -> int:
        return int(self.parents.shape[0])

    def grip_point(self, side: str, ref: str) -> np.ndarray:
        """The ``ref`` (palm | hook) point of the ``side`` hand relative to its wrist (3,)."""
        if ref not in ("palm", "hook"):
            raise ValueError(f"grip reference {ref!r}: expected 'palm' or 'hook'")
        return (self.palm_point if ref == "palm" else self.hook_point)[side]

    def offset(self, child: int, parent: int) -> np.ndarray:
        """Rest vector from joint ``parent`` to joint ``child`` (3,)."""
        return self.joints[child] - self.joints[parent]


def model_betas(model, betas: np.ndarray, n: int = 1) -> torch.Tensor:
    """``betas`` (B,) cut to the coefficients ``model`` uses (smplx caps SMPL-H at 10) -> (n, num_betas)."""
    return torch.as_tensor(np.tile(np.asarray(betas, float)[: model.num_betas], (n, 1)), dtype=torch.float64)


def _rest(model, betas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n_joints = len(model.parents)
    with torch.no_grad():
        out = model(betas=model_betas(model, betas), return_verts=True)
    return out.vertices[0].numpy().astype(float), out.joints[0, :n_joints].numpy().astype(float)


@lru_cache(maxsize=64)
def _rig(root: str, model_type: str, gender: str, betas: tuple[float, ...]) -> Rig:
    model = body_model(root, model_type, gender)
    betas_arr = np.asarray(betas, float)
    vertices, joints = _rest(model, betas_arr)
    parents = model.parents.numpy().astype(int)
    n_joints = len(parents)
    first_hand = {55: 25, 52: 22}.get(n_joints)
    if first_hand is None:
        raise ValueError(f"{model_type} model under {root} has {n_joints} joints: expected 55 (SMPL-X) or 52 (SMPL-H)")
    owner = model.lbs_weights.numpy().argmax(axis=1)
    hand_joints, hand_vertices, foot_vertices, palm_point, hook_point, curl_axes = {}, {}, {}, {}, {}, {}
    for k, side in enumerate(SIDES):
        ids = np.arange(first_hand + 15 * k, first_hand + 15 * (k + 1))
        wrist = J[f"{side}_wrist"]
        hand_joints[side] = ids
        hand_vertices[side] = np.flatnonzero(np.isin(owner, np.r_[wrist, ids]))
        foot_vertices[side] = np.flatnonzero(np.isin(owner, [J[f"{side}_ankle"], J[f"{side}_foot"]]))
        # palm point: below the palm's centre on the plane that touches the flat hand's most
        # palm-ward point (palm and fingers; the thumb lifts away), so a flat contact sinks nowhere;
        # hook point: the same below the proximal phalanges, where a carried handle hangs
        along = (vertices - joints[wrist]) @ FINGER_DIRECTION_REST[side]
        flat = np.flatnonzero(np.isin(owner, ids[:12]) | ((owner == wrist) & (along > 0.015)))
        depth = ((vertices[flat] - joints[wrist]) @ PALM_NORMAL_REST).max()
        centre = 0.5 * (joints[wrist] + joints[ids[3]])  # ids[3] = middle finger base
        bases = joints[ids[0::3][:4]].mean(axis=0) + HOOK_REACH * FINGER_DIRECTION_REST[side]
        palm_point[side] = centre - joints[wrist] + (depth - (centre - joints[wrist]) @ PALM_NORMAL_REST) * PALM_NORMAL_REST
        hook_point[side] = bases - joints[wrist] + (depth - (bases - joints[wrist]) @ PALM_NORMAL_REST) * PALM_NORMAL_REST
        axes = np.zeros((15, 3))
        for j, joint in enumerate(ids):
            children = np.flatnonzero(parents == joint)
            direction = joints[children[0]] - joints[joint] if children.size else joints[joint] - joints[parents[joint]]
            axis = np.cross(direction, PALM_NORMAL_REST)
            axes[j] = axis / np.linalg.norm(axis)
        curl_axes[side] = axes
    return Rig(model_type=model_type, model=model, betas=betas_arr, parents=parents, joints=joints,
               vertices=vertices, faces=model.faces.astype(np.int64), floor=float(vertices[:, 1].min()),
               hand_joints=hand_joints, hand_vertices=hand_vertices, foot_vertices=foot_vertices,
               palm_point=palm_point, hook_point=hook_point, curl_axes=curl_axes)


def rig(root: str | Path, model_type: str, gender: str, betas) -> Rig:
    """The (cached) rig of one body shape; ``betas`` (16,)."""
    return _rig(str(root), model_type, gender, tuple(float(b) for b in np.asarray(betas).ravel()))


def finger_curl(rig_: Rig, side: str, curl: np.ndarray, thumb: np.ndarray | None = None) -> np.ndarray:
    """Hand pose (T,15,3) axis-angle for finger flexion ``curl`` (T,) (0 = flat, 1 = a loose
    fist) and thumb flexion ``thumb`` (T,) (default: as the fingers; negative lifts it off the
    palm's plane)."""
    curl = np.atleast_1d(np.asarray(curl, float))
    thumb = curl if thumb is None else np.atleast_1d(np.asarray(thumb, float))
    amount = np.repeat(np.stack([curl] * 4 + [thumb], axis=1), FINGER_SEGMENTS, axis=1)  # (T,15)
    flex = np.tile(FINGER_FLEXION, 5)
    flex[12:] = THUMB_FLEXION
    return amount[:, :, None] * (flex[:, None] * rig_.curl_axes[side])[None]


def posed_vertices(rig_: Rig, pose: np.ndarray, transl: np.ndarray, chunk: int = 128) -> np.ndarray:
    """Vertices (T,V,3) from the smplx forward pass for axis-angle joint rotations
    ``pose`` (T,J,3) (all joints of the tree) and translation (T,3)."""
    n = pose.shape[0]
    first = rig_.hand_joints["left"][0]
    out = np.empty((n, rig_.vertices.shape[0], 3))
    for a in range(0, n, chunk):
        p = torch.as_tensor(pose[a:a + chunk], dtype=torch.float64)
        m = p.shape[0]
        kw = {"global_orient": p[:, 0], "body_pose": p[:, 1:22].reshape(m, 63),
              "left_hand_pose": p[:, first:first + 15].reshape(m, 45),
              "right_hand_pose": p[:, first + 15:first + 30].reshape(m, 45),
              "transl": torch.as_tensor(transl[a:a + chunk], dtype=torch.float64)}
        if rig_.model_type == "smplx":
            kw.update({k: torch.zeros(m, 3, dtype=torch.float64) for k in ("jaw_pose", "leye_pose", "reye_pose")})
            kw["expression"] = torch.zeros(m, rig_.model.num_expression_coeffs, dtype=torch.float64)
        with torch.no_grad():
            out[a:a + m] = rig_.model(betas=model_betas(rig_.model, rig_.betas, m), **kw).vertices.numpy()
    return out


# ---------------------------------------------------------------- kinematics


def forward_kinematics(rig_: Rig, local_rots: np.ndarray, transl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (T,K,3,3) and positions (T,K,3) of the first K joints from their local
    rotations (T,K,3,3) (K = all joints, or the 22 body joints when the hands do not
    matter) and the smplx translation (T,3)."""
    n, k = local_rots.shape[:2]
    rots = torch.as_tensor(local_rots, dtype=torch.float64)
    joints = torch.as_tensor(np.broadcast_to(rig_.joints[:k], (n, k, 3)).copy(), dtype=torch.float64)
    with torch.no_grad():
        posed, rel = batch_rigid_transform(rots, joints, torch.as_tensor(rig_.parents[:k]), dtype=torch.float64)
    return rel[..., :3, :3].numpy(), posed.numpy() + np.asarray(transl, float)[:, None]


def two_bone_ik(root_pos: np.ndarray, parent_rot: np.ndarray, upper: np.ndarray, lower: np.ndarray,
                hinge: np.ndarray, target: np.ndarray, pole: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic two-bone IK (hip-knee-ankle, shoulder-elbow-wrist).

    root_pos (T,3) world position of the root joint, parent_rot (T,3,3) world rotation of
    its parent, upper (3,) / lower (3,) rest vectors root->mid and mid->end, hinge (3,) the
    mid joint's flexion axis (positive angle = flexion), target (T,3) wanted end position,
    pole (T,3) world direction the mid joint should bulge towards.
    Returns the root's local rotation (T,3,3) and the hinge angle (T,); an unreachable
    target leaves the limb stretched towards it.
    """
    upper, lower, hinge = (np.asarray(v, float) for v in (upper, lower, hinge))
    b_par = (lower @ hinge) * hinge
    b_perp = lower - b_par
    c1, c2 = upper @ b_perp, upper @ np.cross(hinge, b_perp)
    rho = np.hypot(c1, c2)
    to_target = np.einsum("tji,tj->ti", parent_rot, target - root_pos)  # in the parent frame
    dist = np.linalg.norm(to_target, axis=1)
    k = (dist**2 - upper @ upper - lower @ lower) / 2 - upper @ b_par
    phi = np.arctan2(c2, c1) + np.arccos(np.clip(k / rho, -1.0, 1.0))

    def end_vector(angle):
        bent = axis_rotation(hinge, angle) @ lower
        return upper[None] + bent

    v_local = end_vector(phi)
    # the mid joint's bulge direction, taken from a clearly bent limb where it is near straight
    v_ref = end_vector(np.maximum(phi, 0.4))
    v_ref = v_ref / np.linalg.norm(v_ref, axis=1, keepdims=True)
    bulge = upper[None] - (v_ref @ upper)[:, None] * v_ref
    pole_local = np.einsum("tji,tj->ti", parent_rot, pole)
    root_local = frame_rotation(v_local, bulge, to_target, pole_local)
    return root_local, phi
