"""SYNTHETIC interaction clips with exact contact, built in the tests, and known artifacts.

Two scenes on the toolkit's synthetic body models, each posed through the body model and
made contact-exact with the object's exact mesh distance (libigl), not the SDF grid:

- ``ball``: the right arm reaches forward, palm down, over a ball that touches the palm;
  each finger is curled until it first touches the ball. The ball moves with the wrist.
- ``box``: both arms reach forward, palms facing each other, on the two sides of a box as
  wide as the gap between the hands. The box moves with the chest.

The upper body sways (spine, shoulders) over the clip; the legs and root stay still, so
the feet do not slide. Artifacts are applied to copies with recorded magnitudes: the
object moved along the grip normal (penetration into / gap off the palm), Gaussian pose
and translation noise (jitter), hands set to the flat hand.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import torch
import trimesh

from pipeline.body.kinematics import forward_kinematics, tree_levels
from pipeline.body.marker_sets import MarkerSet, load_marker_set
from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner
from pipeline.geometry.bps import bps_basis
from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from pipeline.geometry.sdf import mesh_signed_distance
from pipeline.objects.assets import AssetConfig, compute_assets
from pipeline.optim.skinning import shaped_rest
from pipeline.quality.surface import hand_joint_ids

FPS = 30.0
RIGHT_SHOULDER, LEFT_SHOULDER, RIGHT_WRIST, CHEST = 17, 16, 21, 9
FLEX = np.array([1.0, 1.0, 0.8])  # relative flexion of a finger's three segments
BALL_RADIUS = 0.05


@dataclass
class Scene:
    """A clean clip (contract frame arrays, float32) with what the tests need around it."""

    name: str
    family: str
    frames: dict[str, np.ndarray]
    betas: np.ndarray
    layer: object
    assets: dict[str, np.ndarray]
    markers: MarkerSet
    mesh: trimesh.Trimesh
    grip_normal: np.ndarray  # (3,) object frame: from the (right) palm into the object
    artifacts: dict[str, float] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.frames["body/transl"].shape[0])


def _rotvec(axis, angle) -> np.ndarray:
    return np.asarray(axis, float) / np.linalg.norm(axis) * angle


def _compose(*rotvecs) -> np.ndarray:
    """Axis-angle of R_1 @ R_2 @ ... (applied right to left)."""
    m = torch.eye(3, dtype=torch.float64)
    for r in rotvecs:
        m = m @ axis_angle_to_matrix(torch.as_tensor(r, dtype=torch.float64))
    return matrix_to_axis_angle(m).numpy()


@cache
def _assets(kind: str, size: tuple[float, ...]) -> tuple[trimesh.Trimesh, dict]:
    if kind == "ball":
        mesh = trimesh.creation.icosphere(subdivisions=4, radius=size[0])
    else:
        mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation(-mesh.vertices.mean(axis=0))
    assets = compute_assets(np.asarray(mesh.vertices), np.asarray(mesh.faces), bps_basis(32, seed=0).double().numpy(),
                            AssetConfig(bps_dense_points=1000), kind)
    return mesh, assets


class _Body:
    """The synthetic body of one family: skinning of all vertices and joint transforms."""

    def __init__(self, root: Path, family: str):
        self.family = family
        gender = "neutral" if family == "smplx" else "male"
        self.layer = body_layer(root, family, gender, num_betas=10, dtype=torch.float64)
        self.n_joints = int(self.layer.J_regressor.shape[0])
        self.betas = np.linspace(0.4, -0.3, 10)
        self.skinner = SubsetSkinner(self.layer, np.arange(self.layer.v_template.shape[0]))
        _, self.rest_joints = shaped_rest(self.skinner, torch.as_tensor(self.betas))
        self.levels = tree_levels(self.skinner.parents)
        dominant = self.layer.lbs_weights.numpy().argmax(axis=1)
        left, right = hand_joint_ids(self.n_joints)
        self.finger_vertices = {j: np.flatnonzero(dominant == j) for j in left + right}
        self.hand_vertices = {"left": np.flatnonzero(np.isin(dominant, [20, *left])),
                              "right": np.flatnonzero(np.isin(dominant, [21, *right]))}

    def pose(self, pose: np.ndarray, transl: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vertices (N,V,3), world joint rotations (N,J,3,3), posed joints (N,J,3)."""
        p = torch.as_tensor(pose, dtype=torch.float64)
        t = torch.as_tensor(transl, dtype=torch.float64)
        with torch.no_grad():
            verts, _ = self.skinner(torch.as_tensor(self.betas), p, t)
            rot = axis_angle_to_matrix(p)
            joints, world_r, _ = forward_kinematics(rot, self.rest_joints.expand(p.shape[0], -1, -1),
                                                    self.skinner.parents, self.levels)
        return verts.numpy(), world_r.numpy(), joints.numpy() + np.asarray(transl)[:, None]


@cache
def _body(root: str, family: str) -> _Body:
    return _Body(Path(root), family)


def _sway(n: int, phase: float = 0.0) -> np.ndarray:
    t = np.arange(n) / FPS
    return np.sin(2 * np.pi * 0.5 * t + phase)


def _frames_from_pose(pose: np.ndarray, transl: np.ndarray, obj_rot: np.ndarray, obj_t: np.ndarray,
                      n_joints: int) -> dict[str, np.ndarray]:
    left, right = hand_joint_ids(n_joints)
    return {
        "body/transl": transl.astype(np.float32),
        "body/global_orient": pose[:, 0].astype(np.float32),
        "body/body_pose": pose[:, 1:22].astype(np.float32),
        "body/left_hand_pose": pose[:, left].astype(np.float32),
        "body/right_hand_pose": pose[:, right].astype(np.float32),
        "object/rotation": obj_rot.astype(np.float32),
        "object/translation": obj_t.astype(np.float32),
    }


def _stand(body: _Body, pose0: np.ndarray) -> np.ndarray:
    """Root translation (3,) that puts the lowest vertex of pose0 on the ground y = 0."""
    verts, _, _ = body.pose(pose0[None], np.zeros((1, 3)))
    return np.array([0.0, -verts[0, :, 1].min(), 0.0])


def _follow(body: _Body, pose: np.ndarray, transl: np.ndarray, pose0: np.ndarray, transl0: np.ndarray,
            joint: int, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object rotations (N,3) and translations (N,3) rigidly attached to ``joint`` over the
    poses (N,J,3), the object centre being at ``point`` (3,) with the identity rotation in
    the reference pose pose0 (J,3)."""
    _, world_r, joints = body.pose(pose, transl)
    _, ref_r, ref_joints = body.pose(pose0[None], transl0[None])
    rel = world_r[:, joint] @ ref_r[0, joint].T  # (N,3,3)
    rot = matrix_to_axis_angle(torch.as_tensor(rel)).numpy()
    trans = np.einsum("nij,j->ni", rel, point - ref_joints[0, joint]) + joints[:, joint]
    return rot, trans


def ball_scene(root, family: str = "smplx", n_frames: int = 90) -> Scene:
    """The right hand grips a ball (see the module docstring)."""
    body = _body(str(root), family)
    n_joints = body.n_joints
    left, right = hand_joint_ids(n_joints)
    pose0 = np.zeros((n_joints, 3))
    pose0[RIGHT_SHOULDER] = _rotvec([0, 1, 0], np.pi / 2)  # the right arm points forward, palm down
    pose0[LEFT_SHOULDER] = _rotvec([0, 0, 1], -1.2)  # the left arm hangs down
    transl0 = _stand(body, pose0)
    mesh, assets = _assets("ball", (BALL_RADIUS,))
    verts, _, _ = body.pose(pose0[None], transl0[None])
    palm = verts[0, body.hand_vertices["right"]]
    centre = np.array([palm[:, 0].mean(), 0.0, palm[:, 2].mean()])
    centre[1] = _touch_height(palm, centre, BALL_RADIUS)
    ball = np.asarray(mesh.vertices) + centre
    faces = np.asarray(mesh.faces)
    for finger in range(5):
        joints = right[3 * finger: 3 * finger + 3]
        pose0 = _curl_until_touch(body, pose0, transl0, joints, ball, faces)
    pose = np.repeat(pose0[None], n_frames, axis=0)
    s = _sway(n_frames)
    for spine in (3, 6):
        pose[:, spine] = np.outer(s, [0.06, 0.08, 0.0])
    pose[:, RIGHT_SHOULDER] = [_compose(_rotvec([1, 0, 0.3], 0.25 * a), pose0[RIGHT_SHOULDER]) for a in _sway(n_frames, 1.0)]
    transl = np.repeat(transl0[None], n_frames, axis=0)
    obj_rot, obj_t = _follow(body, pose, transl, pose0, transl0, RIGHT_WRIST, centre)
    frames = _frames_from_pose(pose, transl, obj_rot, obj_t, n_joints)
    return Scene("ball", family, frames, body.betas.astype(np.float32), _float_layer(str(root), family), assets,
                 load_marker_set(f"synthetic_{family}", root), mesh, grip_normal=np.array([0.0, -1.0, 0.0]))


def box_scene(root, family: str = "smplx", n_frames: int = 90) -> Scene:
    """Both hands hold a box from its sides (see the module docstring)."""
    body = _body(str(root), family)
    n_joints = body.n_joints
    pose0 = np.zeros((n_joints, 3))
    pose0[LEFT_SHOULDER] = _compose(_rotvec([0, 0, 1], -np.pi / 2), _rotvec([0, 1, 0], -np.pi / 2 + 0.25))
    pose0[RIGHT_SHOULDER] = _compose(_rotvec([0, 0, 1], np.pi / 2), _rotvec([0, 1, 0], np.pi / 2 - 0.25))
    transl0 = _stand(body, pose0)
    verts, _, _ = body.pose(pose0[None], transl0[None])
    lh, rh = verts[0, body.hand_vertices["left"]], verts[0, body.hand_vertices["right"]]
    width = lh[:, 0].min() - rh[:, 0].max()
    centre = np.array([(lh[:, 0].min() + rh[:, 0].max()) / 2, (lh[:, 1].mean() + rh[:, 1].mean()) / 2,
                       (lh[:, 2].mean() + rh[:, 2].mean()) / 2])
    size = (round(float(width), 4), 0.16, 0.22)
    mesh, assets = _assets("box", size)
    pose = np.repeat(pose0[None], n_frames, axis=0)
    s = _sway(n_frames)
    for spine in (3, 6):
        pose[:, spine] = np.outer(s, [0.08, 0.1, 0.03])
    transl = np.repeat(transl0[None], n_frames, axis=0)
    obj_rot, obj_t = _follow(body, pose, transl, pose0, transl0, CHEST, centre)
    frames = _frames_from_pose(pose, transl, obj_rot, obj_t, n_joints)
    return Scene("box", family, frames, body.betas.astype(np.float32), _float_layer(str(root), family), assets,
                 load_marker_set(f"synthetic_{family}", root), mesh, grip_normal=np.array([1.0, 0.0, 0.0]))


@cache
def _float_layer(root: str, family: str):
    gender = "neutral" if family == "smplx" else "male"
    return body_layer(root, family, gender, num_betas=10)


def _touch_height(palm: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """Height of a ball centre under the palm points (P,3) at which the ball just touches them."""
    horizontal = np.linalg.norm(palm[:, [0, 2]] - centre[[0, 2]], axis=1)
    under = horizontal < radius
    return float(np.min(palm[under, 1] - np.sqrt(radius**2 - horizontal[under] ** 2)))


def _curl_until_touch(body: _Body, pose0: np.ndarray, transl0: np.ndarray, joints: list[int],
                      ball: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """pose0 with the finger ``joints`` flexed about +z (right hand) until the finger touches."""
    finger = np.concatenate([body.finger_vertices[j] for j in joints])

    def clearance(amount: float) -> float:
        p = pose0.copy()
        p[joints] = FLEX[:, None] * _rotvec([0, 0, 1], amount)
        verts, _, _ = body.pose(p[None], transl0[None])
        return float(mesh_signed_distance(ball, faces, verts[0, finger]).min())

    lo, hi = 0.0, 1.6
    if clearance(lo) <= 0.0 or clearance(hi) > 0.0:
        return pose0  # touches already, or never does
    for _ in range(14):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if clearance(mid) > 0.0 else (lo, mid)
    out = pose0.copy()
    out[joints] = FLEX[:, None] * _rotvec([0, 0, 1], lo)
    return out


def with_artifacts(scene: Scene, *, offset: float = 0.0, pose_noise: float = 0.0, transl_noise: float = 0.0,
                   object_noise: float = 0.0, flat_hands: bool = False, seed: int = 0) -> Scene:
    """A copy of ``scene`` with artifacts: the object moved by ``offset`` m along the grip
    normal (positive: away from the palm, a gap; negative: into it, a penetration), white
    noise of the given std on every body joint's axis-angle (rad), the root and the object
    translation (m), hand poses set flat."""
    rng = np.random.default_rng(seed)
    f = {k: v.copy() for k, v in scene.frames.items()}
    record = {}
    if offset:
        r = axis_angle_to_matrix(torch.as_tensor(f["object/rotation"], dtype=torch.float64)).numpy()
        f["object/translation"] = (f["object/translation"] + offset * r @ scene.grip_normal).astype(np.float32)
        record["gap_m" if offset > 0 else "penetration_m"] = abs(offset)
    if flat_hands:
        f["body/left_hand_pose"][:] = 0.0
        f["body/right_hand_pose"][:] = 0.0
        record["flat_hands"] = 1.0
    if pose_noise:
        for k in ("body/global_orient", "body/body_pose"):
            f[k] = (f[k] + rng.normal(0.0, pose_noise, f[k].shape)).astype(np.float32)
        record["pose_noise_rad"] = pose_noise
    if transl_noise:
        f["body/transl"] = (f["body/transl"] + rng.normal(0.0, transl_noise, f["body/transl"].shape)).astype(np.float32)
        record["transl_noise_m"] = transl_noise
    if object_noise:
        t = f["object/translation"]
        f["object/translation"] = (t + rng.normal(0.0, object_noise, t.shape)).astype(np.float32)
        record["object_noise_m"] = object_noise
    return Scene(scene.name, scene.family, f, scene.betas, scene.layer, scene.assets, scene.markers, scene.mesh,
                 scene.grip_normal, {**scene.artifacts, **record})


def marker_error(a: dict[str, np.ndarray], b: dict[str, np.ndarray], scene: Scene) -> float:
    """Mean per-marker position error (m) between two versions of the scene's clip."""
    from pipeline.quality.clip import marker_positions

    ma = marker_positions(a, scene.betas, scene.layer, scene.markers.ids)
    mb = marker_positions(b, scene.betas, scene.layer, scene.markers.ids)
    return float(torch.linalg.vector_norm(ma - mb, dim=-1).mean())


def object_error(a: dict[str, np.ndarray], b: dict[str, np.ndarray], scene: Scene) -> float:
    """Mean position error (m) of the object's surface points between two versions of the clip."""
    points = torch.as_tensor(scene.assets["sample_points"], dtype=torch.float64)

    def posed(f):
        r = axis_angle_to_matrix(torch.as_tensor(f["object/rotation"], dtype=torch.float64))
        return torch.einsum("tij,pj->tpi", r, points) + torch.as_tensor(f["object/translation"], dtype=torch.float64)[:, None]

    return float(torch.linalg.vector_norm(posed(a) - posed(b), dim=-1).mean())
