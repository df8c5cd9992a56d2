"""What the native writers ask of a body model, through the public ``smplx`` package only:
the rest pelvis joint J0 for a shape, the shaped rest mesh, posed vertices, world joint
rotations, and the hand PCA basis and mean as smplx's own layer applies them.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path

import numpy as np
import smplx
import torch

from pipeline.synth.clip import SynthClip
from pipeline.synth.native.frames import rotation_matrices

HAND_JOINTS = 15
CHUNK_FRAMES = 96


@lru_cache(maxsize=8)
def _model(root: str, model_type: str, gender: str, num_betas: int):
    return smplx.create(
        root, model_type=model_type, gender=gender, ext="npz", num_betas=num_betas,
        use_pca=False, flat_hand_mean=True, dtype=torch.float64,
    )


def body_model(root: Path, model_type: str, gender: str, num_betas: int):
    """The smplx layer in the clip convention: full hands relative to the flat hand."""
    return _model(str(root), model_type, gender, num_betas)


@lru_cache(maxsize=16)
def _pca_basis(root: str, model_type: str, gender: str, num_pca_comps: int):
    layer = smplx.create(
        root, model_type=model_type, gender=gender, ext="npz", use_pca=True,
        num_pca_comps=num_pca_comps, flat_hand_mean=False, dtype=torch.float64,
    )
    return (
        (layer.left_hand_components.numpy().copy(), layer.left_hand_mean.numpy().copy()),
        (layer.right_hand_components.numpy().copy(), layer.right_hand_mean.numpy().copy()),
    )


def hand_pca_basis(
    root: Path, model_type: str, gender: str, num_pca_comps: int
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """((left components (K,45), left mean (45,)), (right ...)) as smplx's own PCA-hand
    layer (``use_pca=True, flat_hand_mean=False``) holds them: it computes
    ``full = coeffs @ components + mean``."""
    return _pca_basis(str(root), model_type, gender, num_pca_comps)


def shape_betas(model, betas: np.ndarray) -> torch.Tensor:
    """The clip's betas (B,) cut to what ``model`` uses -> (1, model.num_betas)."""
    width = model.num_betas
    padded = np.zeros(width)
    used = min(width, betas.shape[0])
    padded[:used] = betas[:used]
    return torch.as_tensor(padded, dtype=torch.float64)[None]


def rest_joints(model, betas: np.ndarray) -> np.ndarray:
    """Rest-pose skeleton joints (J,3) of ``model`` with shape ``betas`` (B,)."""
    with torch.no_grad():
        out = model(betas=shape_betas(model, betas), **_zero_extras(model, 1))
    return out.joints[0, : model.J_regressor.shape[0]].numpy().copy()


def rest_pelvis(model, betas: np.ndarray) -> np.ndarray:
    """Rest-pose pelvis joint J0 (3,) of ``model`` with shape ``betas`` (B,)."""
    return rest_joints(model, betas)[0]


def shaped_rest_vertices(model, betas: np.ndarray) -> np.ndarray:
    """Rest-pose mesh (V,3) with shape ``betas`` applied: a per-subject ``v_template``."""
    with torch.no_grad():
        out = model(betas=shape_betas(model, betas), **_zero_extras(model, 1))
    return out.vertices[0].numpy().copy()


def _zero_extras(model, batch: int) -> dict[str, torch.Tensor]:
    zeros = {}
    if isinstance(model, smplx.SMPLX):
        for name in ("jaw_pose", "leye_pose", "reye_pose"):
            zeros[name] = torch.zeros(batch, 3, dtype=torch.float64)
        zeros["expression"] = torch.zeros(batch, model.num_expression_coeffs, dtype=torch.float64)
    return zeros


def posed_chunks(model, clip: SynthClip) -> Iterator[tuple[slice, np.ndarray, np.ndarray]]:
    """The clip's body in the toolkit world, a few frames at a time:
    (frame rows, vertices (t,V,3), skeleton joints (t,J,3)) per chunk."""
    betas = shape_betas(model, clip.betas)
    n_joints = model.J_regressor.shape[0]
    for start in range(0, clip.n_frames, CHUNK_FRAMES):
        rows = slice(start, min(start + CHUNK_FRAMES, clip.n_frames))
        batch = rows.stop - rows.start
        with torch.no_grad():
            out = model(
                betas=betas.expand(batch, -1),
                global_orient=_tensor(clip.global_orient[rows]),
                body_pose=_tensor(clip.body_pose[rows]).reshape(batch, -1),
                left_hand_pose=_tensor(clip.left_hand_pose[rows]).reshape(batch, -1),
                right_hand_pose=_tensor(clip.right_hand_pose[rows]).reshape(batch, -1),
                transl=_tensor(clip.transl[rows]),
                **_zero_extras(model, batch),
            )
        yield rows, out.vertices.numpy(), out.joints[:, :n_joints].numpy()


def posed(model, clip: SynthClip) -> tuple[np.ndarray, np.ndarray]:
    """The clip's body in the toolkit world: vertices (T,V,3) and skeleton joints (T,J,3)."""
    chunks = list(posed_chunks(model, clip))
    return np.concatenate([c[1] for c in chunks]), np.concatenate([c[2] for c in chunks])


def _tensor(array: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(np.ascontiguousarray(array), dtype=torch.float64)


def full_pose(model, clip: SynthClip) -> np.ndarray:
    """Per-joint axis-angle (T,J,3) in the model's joint order, eyes and jaw at rest."""
    t = clip.n_frames
    parts = [clip.global_orient[:, None], clip.body_pose]
    if isinstance(model, smplx.SMPLX):
        parts.append(np.zeros((t, 3, 3)))
    parts += [clip.left_hand_pose, clip.right_hand_pose]
    return np.concatenate(parts, axis=1)


def world_joint_rotations(model, clip: SynthClip) -> np.ndarray:
    """Rotation of every joint frame in the world (T,J,3,3), composed along the kinematic
    tree the way smplx's ``batch_rigid_transform`` composes it."""
    local = rotation_matrices(full_pose(model, clip))
    parents = model.parents.numpy()
    world = np.empty_like(local)
    world[:, 0] = local[:, 0]
    for joint in range(1, local.shape[1]):
        world[:, joint] = world[:, parents[joint]] @ local[:, joint]
    return world


def hand_pca_coefficients(
    hand_pose: np.ndarray, components: np.ndarray, mean: np.ndarray
) -> tuple[np.ndarray, float]:
    """PCA coefficients of a flat-relative hand pose for a ``flat_hand_mean=False`` layer.

    smplx then computes ``full = coeffs @ components + mean``; the least-squares
    coefficients are exact when ``hand_pose - mean`` lies in the span of ``components``.

    hand_pose (T,15,3), components (K,45), mean (45,) -> coeffs (T,K), max abs residual (rad).
    """
    target = hand_pose.reshape(hand_pose.shape[0], -1) - mean
    coeffs = target @ np.linalg.pinv(components)
    residual = float(np.abs(coeffs @ components - target).max(initial=0.0))
    return coeffs, residual


def clip_hand_pca(root: Path, clip: SynthClip, num_pca_comps: int) -> tuple[tuple[np.ndarray, np.ndarray, float], ...]:
    """The clip's hands (left, right) as its family's PCA-hand layer of ``num_pca_comps``
    (``flat_hand_mean=False``) takes them: per hand (coefficients (T,K), the full pose
    ``coeffs @ components + mean`` they give (T,45), max abs residual (rad))."""
    out = []
    hands = (clip.left_hand_pose, clip.right_hand_pose)
    for pose, (components, mean) in zip(hands, hand_pca_basis(root, clip.body_model, clip.gender, num_pca_comps),
                                        strict=True):
        coeffs, residual = hand_pca_coefficients(pose, components, mean)
        out.append((coeffs, coeffs @ components + mean, residual))
    return tuple(out)


def dominant_joint(model) -> np.ndarray:
    """Index (V,) of the joint with the largest skinning weight at each vertex."""
    return model.lbs_weights.numpy().argmax(axis=1)
