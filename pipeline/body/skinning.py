"""Skinning of a chosen vertex subset (markers, a surface sample), batched over frames.

smplx's forward pass shapes, poses and skins all 10,475 (or 6,890) vertices every frame.
A subset needs only its own rows of the template, shape directions, pose correctives and
skinning weights, plus the joints, and the joints are linear in the betas, so their
regression is folded into two small precomputed tensors.

With one body shape for all frames (a clip, an optimisation with fixed betas), linear
blend skinning ``v_k = sum_j W_kj (R_j (v_k - J_j) + p_j)`` (p_j the posed joint) is
linear in the joints' world maps ``[R_j | p_j]``, so the weights and the shaped rest
points fold into one matrix (K, 4J): a frame batch costs one forward kinematics
(`pipeline.body.kinematics`, joint-major) and one matrix product, plus one more for the
pose correctives ``W R o`` where a model has them (real models; the synthetic ones have
none). With a shape per frame the per-vertex blend is used. Both agree with smplx's full
pass at those vertices to float precision and are differentiable in every input.
"""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch

from pipeline.body.kinematics import (
    KinematicTree,
    kinematic_tree,
    local_affine,
    local_affine_axis_angle,
    parent_offsets,
    rigid_transforms,
)
from pipeline.geometry.rotations import axis_angle_to_matrix

# frames per batch of the one-shape path: keeps its working arrays (the (J,4,3,N) maps are
# ~0.9 MB in float32) in cache; measured 512-2048 about equal, 4096+ ~30% slower
FRAME_CHUNK = 1024


@lru_cache(maxsize=1)
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(workers, thread_name_prefix="subset-skinning")


def _frame_pool() -> ThreadPoolExecutor:
    """Threads that skin frame batches side by side (inference only): each batch is a
    chain of ~100 small tensor ops, and running batches in parallel scales over cores where
    splitting every op across threads (torch's intra-op threads) waits at each op's end,
    badly so on a shared machine. Torch ops release the GIL."""
    return _pool(max(1, torch.get_num_threads()))


def shape_blend(template: torch.Tensor, directions: torch.Tensor, betas: torch.Tensor) -> torch.Tensor:
    """Shaped rest points (...,K,3) = template (K,3) + directions (K,3,B) . betas (...,B)."""
    return template + torch.einsum("...b,kcb->...kc", betas, directions)


def folded_weights(weights: torch.Tensor, points: torch.Tensor, sparse: bool = False) -> torch.Tensor:
    """(K, 4J): entry (k, 4j + d) = W_kj * [p_kj, 1]_d, for weights (K,J) and points (K,3)
    (the same point for every joint) or (K,J,3); sparse CSR with ``sparse``."""
    if points.dim() == 2:
        points = points[:, None].expand(-1, weights.shape[1], -1)
    homogeneous = torch.cat([points, torch.ones_like(points[..., :1])], dim=-1)  # (K,J,4)
    dense = (weights[:, :, None] * homogeneous).reshape(weights.shape[0], -1)
    if not sparse:
        return dense
    with warnings.catch_warnings():  # "sparse CSR support is in beta": the product used here is stable
        warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta")
        return dense.to_sparse_csr()


def blend_folded(folded: torch.Tensor, maps: torch.Tensor) -> torch.Tensor:
    """Skinned points (K,3,N) from folded weights (K,4J) and joint maps (J,4,3,N) (rows 0-2
    the rotation's columns, row 3 the translation: `rigid_transforms`' layout)."""
    n_joints, _, _, n = maps.shape
    return (folded @ maps.reshape(n_joints * 4, 3 * n)).reshape(-1, 3, n)


def joint_maps(rotations: torch.Tensor, translations: torch.Tensor) -> torch.Tensor:
    """Frame-major maps R (N,J,3,3), t (N,J,3) -> the joint-major layout (J,4,3,N) [R^T ; t]."""
    return torch.cat([rotations.permute(1, 3, 2, 0), translations.permute(1, 2, 0)[:, None]], dim=1)


def blend_points(weights: torch.Tensor, maps: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Per-vertex blend (K,3,N): ``sum_j W_kj (R_j x_k + t_j)`` for weights (K,J), maps
    (J,4,3,N) holding ``[R_j^T ; t_j]`` and points x (K,3,N) (one set per frame)."""
    n_joints, _, _, n = maps.shape
    blended = (weights @ maps.reshape(n_joints, 12 * n)).reshape(-1, 4, 3, n)
    return (blended[:, :3] * points[:, :, None]).sum(1) + blended[:, 3]


def pose_offsets(rotations_t: torch.Tensor, posedirs: torch.Tensor) -> torch.Tensor:
    """Pose-corrective offsets (K,3,N) for posedirs (9(J-1), 3K) and the local rotations,
    joint-major and transposed: rotations_t (J,3,3,N) with ``[j, k, i] = R_j[i, k]`` (rows
    0-2 of `local_affine`; ``R.permute(1, 3, 2, 0)`` of frame-major R (N,J,3,3))."""
    n = rotations_t.shape[-1]
    feature = rotations_t[1:].transpose(1, 2).reshape(-1, n)  # smplx's (R - I) order: joint, row, column
    ident = torch.eye(3, dtype=posedirs.dtype, device=posedirs.device).reshape(1, 9)
    ident = ident.expand(rotations_t.shape[0] - 1, -1).reshape(-1)
    return (posedirs.T @ feature - (posedirs.T @ ident)[:, None]).reshape(-1, 3, n)


def corrective_term(weights: torch.Tensor, maps: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """``sum_j W_kj R_j o_k`` (K,3,N) for weights (K,J), maps (J,4,3,N), offsets o (K,3,N)."""
    n_joints, _, _, n = maps.shape
    rot = (weights @ maps[:, :3].reshape(n_joints, 9 * n)).reshape(-1, 3, 3, n)  # (K,d,c,N)
    return (rot * offsets[:, :, None]).sum(1)


def world_to_skin(maps: torch.Tensor, rest_joints: torch.Tensor) -> torch.Tensor:
    """Joint world maps [R^T ; posed] (J,4,3,N) -> skinning maps [R^T ; posed - R J] for
    rest joints J (J,3) or (J,3,N)."""
    rest = rest_joints if rest_joints.dim() == 3 else rest_joints[..., None]
    t = maps[:, 3] - (maps[:, :3] * rest[:, :, None]).sum(1)
    return torch.cat([maps[:, :3], t[:, None]], dim=1)


@dataclass
class Shape:
    """One body shape's subset tensors: folded weights (K,4J), rest joints (J,3), their
    offsets from the parents (J,3)."""

    folded: torch.Tensor
    joints: torch.Tensor
    offsets: torch.Tensor


def pose_one_shape(local: torch.Tensor, shape: Shape, tree: KinematicTree, weights: torch.Tensor,
                   posedirs: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """Posed subset points (N,K,3) and joints (N,J,3) (no translation) for `local_affine`
    maps (J,4,3,N) of the shape's offsets; posedirs (9(J-1),3K) or None for a model
    without pose correctives."""
    maps = rigid_transforms(local, tree)
    verts = blend_folded(shape.folded, maps)
    if posedirs is not None:
        verts = verts + corrective_term(weights, maps, pose_offsets(local[:, :3], posedirs))
    return verts.permute(2, 0, 1), maps[:, 3].permute(2, 0, 1)


class SubsetSkinner(torch.nn.Module):
    """LBS of ``vertex_ids`` (K,) of an smplx layer (SMPL-H or SMPL-X, any v_template)."""

    def __init__(self, layer, vertex_ids: np.ndarray | torch.Tensor):
        super().__init__()
        ids = torch.as_tensor(np.asarray(vertex_ids), dtype=torch.long)
        dtype = layer.shapedirs.dtype
        n_verts = layer.v_template.shape[0]
        shapedirs = layer.shapedirs  # (V,3,B) with B the layer's num_betas (+ expressions for SMPL-X)
        self.num_betas = int(layer.num_betas)
        self.register_buffer("parents", layer.parents.clone())
        self.register_buffer("v_template", layer.v_template[ids].clone())  # (K,3)
        self.register_buffer("shapedirs", shapedirs[ids, :, : self.num_betas].clone())  # (K,3,B)
        posedirs = layer.posedirs.reshape(layer.posedirs.shape[0], n_verts, 3)  # (P,V,3)
        self.register_buffer("posedirs", posedirs[:, ids].reshape(posedirs.shape[0], -1).clone())  # (P,3K)
        self.register_buffer("weights", layer.lbs_weights[ids].clone())  # (K,J)
        jreg = layer.J_regressor.to(dtype)  # (J,V)
        self.register_buffer("joints_template", jreg @ layer.v_template)  # (J,3)
        self.register_buffer(
            "joints_shapedirs",
            torch.einsum("jv,vcb->jcb", jreg, shapedirs[..., : self.num_betas]),
        )  # (J,3,B)
        self.n_joints = int(jreg.shape[0])
        self.tree = kinematic_tree(tuple(int(p) for p in self.parents.tolist()))
        self.has_correctives = bool(self.posedirs.abs().max() > 0)

    def _betas(self, betas: torch.Tensor) -> torch.Tensor:
        """betas (...,B) with B <= num_betas -> (...,num_betas) in the buffers' dtype (zero-padded)."""
        b = betas.to(self.v_template)
        if b.shape[-1] < self.num_betas:
            b = torch.nn.functional.pad(b, (0, self.num_betas - b.shape[-1]))
        return b[..., : self.num_betas]

    def shaped_rest(self, betas: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Shaped rest subset (...,K,3) and joints (...,J,3) for betas (...,B)."""
        b = self._betas(betas)
        return (shape_blend(self.v_template, self.shapedirs, b),
                shape_blend(self.joints_template, self.joints_shapedirs, b))

    def shape(self, betas: torch.Tensor, sparse: bool = False) -> Shape:
        """The `Shape` of betas (B,): what a batch of frames of one body needs."""
        rest, joints = self.shaped_rest(betas.reshape(-1))
        folded = folded_weights(self.weights, rest[:, None] - joints[None], sparse=sparse)
        return Shape(folded, joints, parent_offsets(joints, self.parents))

    @property
    def correctives(self) -> torch.Tensor | None:
        return self.posedirs if self.has_correctives else None

    def forward(self, betas: torch.Tensor, full_pose: torch.Tensor, transl: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Posed subset vertices (N,K,3) and joints (N,J,3).

        betas (B,) or (1,B) (one shape: the fast path) or (N,B), with B <= the layer's
        num_betas; full_pose (N,J,3) axis-angle in the layer's joint order (global orient
        first); transl (N,3).
        """
        dtype = self.v_template.dtype
        shift = transl.to(dtype)[:, None]
        if betas.dim() == 1 or betas.shape[0] == 1:
            shape = self.shape(betas)
            pose = full_pose.to(dtype)
            grad_mode = torch.is_grad_enabled()  # thread-local: carried into the pool's threads

            def batch(start: int) -> tuple[torch.Tensor, torch.Tensor]:
                with torch.set_grad_enabled(grad_mode):
                    p = pose[start:start + FRAME_CHUNK]
                    local = (local_affine(axis_angle_to_matrix(p), shape.offsets) if p.requires_grad and grad_mode
                             else local_affine_axis_angle(p, shape.offsets))
                    return pose_one_shape(local, shape, self.tree, self.weights, self.correctives)

            starts = range(0, pose.shape[0], FRAME_CHUNK)
            if not starts:
                return pose.new_zeros(0, self.weights.shape[0], 3), pose.new_zeros(0, self.n_joints, 3)
            grad = grad_mode and (pose.requires_grad or betas.requires_grad)
            parts = list(_frame_pool().map(batch, starts) if not grad and len(starts) > 1 else map(batch, starts))
            return (torch.cat([v for v, _ in parts]) + shift, torch.cat([j for _, j in parts]) + shift)
        rot = axis_angle_to_matrix(full_pose.to(dtype))
        rest, joints = self.shaped_rest(betas.expand(rot.shape[0], -1))  # (N,K,3), (N,J,3)
        local = local_affine(rot, parent_offsets(joints, self.parents))
        rest = rest.permute(1, 2, 0)  # (K,3,N)
        if self.has_correctives:
            rest = rest + pose_offsets(local[:, :3], self.posedirs)
        maps = rigid_transforms(local, self.tree)
        verts = blend_points(self.weights, world_to_skin(maps, joints.permute(1, 2, 0)), rest)
        return verts.permute(2, 0, 1) + shift, maps[:, 3].permute(2, 0, 1) + shift


def shaped_rest(skinner: SubsetSkinner, betas: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Shaped rest vertices (K,3) and joints (J,3) of ``skinner``'s subset for betas (B,)."""
    return skinner.shaped_rest(betas.reshape(-1))


class FixedShapeSkinning(torch.nn.Module):
    """Posed subset vertices and joints for local rotations, with betas fixed at construction
    (the optimisers' inner loop: folded weights kept sparse, no shape work per call)."""

    def __init__(self, skinner: SubsetSkinner, betas: torch.Tensor):
        super().__init__()
        with torch.no_grad():
            shape = skinner.shape(betas, sparse=True)
        self.register_buffer("joints_rest", shape.joints)
        self.register_buffer("offsets", shape.offsets)
        self.register_buffer("parents", skinner.parents.clone())
        self.register_buffer("weights", skinner.weights.clone())
        self.register_buffer("posedirs", skinner.posedirs.clone())
        self.folded = shape.folded
        self.tree = skinner.tree
        self.has_correctives = skinner.has_correctives

    def forward(self, rotations: torch.Tensor, transl: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """rotations (N,J,3,3) local, global orient first; transl (N,3) -> verts (N,K,3), joints (N,J,3)."""
        shape = Shape(self.folded.to(rotations.device), self.joints_rest, self.offsets)
        verts, joints = pose_one_shape(local_affine(rotations, self.offsets), shape, self.tree, self.weights,
                                       self.posedirs if self.has_correctives else None)
        return verts + transl[:, None], joints + transl[:, None]


def full_pose(frames: dict[str, torch.Tensor], family: str) -> torch.Tensor:
    """(N,J,3) axis-angle pose in smplx joint order from contract frame arrays.

    SMPL-X: global, 21 body, jaw, left eye, right eye (zero), 15 left hand, 15 right hand;
    SMPL-H: global, 21 body, 15 left hand, 15 right hand.
    """
    g = frames["body/global_orient"].reshape(-1, 1, 3)
    parts = [g, frames["body/body_pose"].reshape(-1, 21, 3)]
    if family == "smplx":
        parts.append(torch.zeros(g.shape[0], 3, 3, dtype=g.dtype, device=g.device))
    parts += [frames["body/left_hand_pose"].reshape(-1, 15, 3), frames["body/right_hand_pose"].reshape(-1, 15, 3)]
    return torch.cat(parts, dim=1)
