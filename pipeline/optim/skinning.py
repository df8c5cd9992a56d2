"""Skinning of a vertex subset for one fixed body shape, as the optimisation loops need it.

While poses are optimised the betas stay fixed, so the shaped rest vertices and joints are
computed once. Linear blend skinning ``v_k = sum_j W_kj (R_j v_k + t_j)`` is linear in the
per-joint affine maps ``[R_j | t_j]``, so the weights times the homogeneous rest vertices
fold into one sparse matrix (K, 4J) with at most 4 x (joints per vertex) entries per row:
each iteration costs one forward kinematics and one sparse product, instead of blending a
(K,J) weight matrix into per-vertex 3x3 maps. `HandSkinning` goes further for the hand
step, where the body is fixed: it composes only the finger chains onto the fixed wrists.
Both read the subset's buffers from `pipeline.body.skinning.SubsetSkinner` and agree with
it to float precision (tests/optim/test_skinning.py); pose correctives (real models) take
the general per-vertex blend.
"""

from __future__ import annotations

import warnings

import torch

from pipeline.body.kinematics import forward_kinematics, tree_levels
from pipeline.body.skinning import SubsetSkinner
from pipeline.quality.surface import WRISTS, hand_joint_ids


def shaped_rest(skinner: SubsetSkinner, betas: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Shaped rest vertices (K,3) and joints (J,3) of ``skinner``'s subset for betas (B,)."""
    b = betas.to(skinner.v_template).reshape(-1)
    if b.shape[0] < skinner.num_betas:
        b = torch.nn.functional.pad(b, (0, skinner.num_betas - b.shape[0]))
    b = b[: skinner.num_betas]
    vertices = skinner.v_template + torch.einsum("b,kcb->kc", b, skinner.shapedirs)
    joints = skinner.joints_template + torch.einsum("b,jcb->jc", b, skinner.joints_shapedirs)
    return vertices, joints


def folded_weights(weights: torch.Tensor, rest: torch.Tensor) -> torch.Tensor:
    """Sparse CSR (K, 4J): entry (k, 4j + d) = W_kj * [rest_k, 1]_d, for weights (K,J), rest (K,3)."""
    homogeneous = torch.cat([rest, torch.ones_like(rest[:, :1])], dim=1)  # (K,4)
    dense = (weights[:, :, None] * homogeneous[:, None, :]).reshape(weights.shape[0], -1)
    with warnings.catch_warnings():  # "sparse CSR support is in beta": the product used here is stable
        warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta")
        return dense.to_sparse_csr()


def blend_affine(folded: torch.Tensor, rotations: torch.Tensor, translations: torch.Tensor) -> torch.Tensor:
    """Skinned vertices (N,K,3) from folded weights (K,4J) and joint maps R (N,J,3,3), t (N,J,3)."""
    n, n_joints = rotations.shape[:2]
    affine = torch.cat([rotations, translations[..., None]], dim=-1)  # (N,J,3,4)
    rhs = affine.permute(1, 3, 0, 2).reshape(n_joints * 4, n * 3)  # row 4j+d, column 3n+c
    return (folded @ rhs).reshape(-1, n, 3).transpose(0, 1)


def _pose_feature(rotations: torch.Tensor) -> torch.Tensor:
    """smplx's pose-corrective feature (N, 9(J-1)) of local rotations (N,J,3,3)."""
    ident = torch.eye(3, dtype=rotations.dtype, device=rotations.device)
    return (rotations[:, 1:] - ident).reshape(rotations.shape[0], -1)


class FixedShapeSkinning(torch.nn.Module):
    """Posed subset vertices and joints for local rotations, with betas fixed at construction."""

    def __init__(self, skinner: SubsetSkinner, betas: torch.Tensor):
        super().__init__()
        with torch.no_grad():
            rest, joints = shaped_rest(skinner, betas)
        self.register_buffer("rest", rest)
        self.register_buffer("joints_rest", joints)
        self.register_buffer("parents", skinner.parents.clone())
        self.register_buffer("weights", skinner.weights.clone())
        self.register_buffer("posedirs", skinner.posedirs.clone())
        self.folded = folded_weights(skinner.weights, rest)
        self.levels = tree_levels(self.parents)
        self.has_correctives = skinner.has_correctives

    def forward(self, rotations: torch.Tensor, transl: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """rotations (N,J,3,3) local, global orient first; transl (N,3) -> verts (N,K,3), joints (N,J,3)."""
        n = rotations.shape[0]
        joints = self.joints_rest.expand(n, -1, -1)
        posed, world_r, world_t = forward_kinematics(rotations, joints, self.parents, self.levels)
        verts = blend_affine(self.folded.to(rotations.device), world_r, world_t)
        if self.has_correctives:
            offsets = (_pose_feature(rotations) @ self.posedirs).reshape(n, -1, 3)
            blended = (self.weights @ world_r.reshape(n, -1, 9)).reshape(n, -1, 3, 3)
            verts = verts + torch.einsum("nkcd,nkd->nkc", blended, offsets)
        return verts + transl[:, None], posed + transl[:, None]


class HandSkinning(torch.nn.Module):
    """Posed subset vertices for new finger rotations, with the body pose and shape fixed.

    body_rotations (N,J,3,3) and transl (N,3) fix every joint; only the 30 finger joints
    change. The vertices' contribution from the fixed joints is computed once.
    """

    def __init__(self, skinner: SubsetSkinner, betas: torch.Tensor, body_rotations: torch.Tensor,
                 transl: torch.Tensor):
        super().__init__()
        n, n_joints = body_rotations.shape[:2]
        left, right = hand_joint_ids(n_joints)
        self.fingers = left + right
        parents = skinner.parents.tolist()
        chain = {j: i + 1 for i, j in enumerate(left)}  # node 0 is the wrist
        local_parents = [0] + [chain.get(parents[j], 0) for j in left]
        if any(parents[j] not in chain and parents[j] != WRISTS[0] for j in left):
            raise ValueError(f"HandSkinning: left-hand joints {left} do not hang off wrist {WRISTS[0]}")
        self.register_buffer("local_parents", torch.tensor(local_parents))
        self.levels = tree_levels(self.local_parents)
        with torch.no_grad():
            rest, joints = shaped_rest(skinner, betas)
            posed, world_r, world_t = forward_kinematics(
                body_rotations, joints.expand(n, -1, -1), skinner.parents, tree_levels(skinner.parents))
            fixed = [j for j in range(n_joints) if j not in set(self.fingers)]
            weights = skinner.weights
            self.has_correctives = skinner.has_correctives
            if self.has_correctives:
                self.register_buffer("rest", rest)
                self.register_buffer("posedirs", skinner.posedirs.clone())
                self.register_buffer("body_rotations", body_rotations.clone())
                self.register_buffer("weights", weights.clone())
                self.register_buffer("fixed_r", world_r)
                self.register_buffer("fixed_t", world_t)
            else:
                constant = blend_affine(folded_weights(weights[:, fixed], rest), world_r[:, fixed], world_t[:, fixed])
                self.register_buffer("constant", constant + transl[:, None])
            self.folded = folded_weights(weights[:, self.fingers], rest)
        wrists = list(WRISTS)
        # the per-hand sub-trees: node 0 = the wrist (its posed world rotation), nodes 1..15
        # the fingers with their shaped rest joints shifted so the wrist sits where it is posed
        self.register_buffer("wrist_r", world_r[:, wrists].transpose(0, 1).reshape(2 * n, 3, 3))
        rest_tree = torch.stack([joints[[WRISTS[0]] + left], joints[[WRISTS[1]] + right]])  # (2,16,3)
        shift = (posed[:, wrists] - joints[wrists]).transpose(0, 1)  # (2,N,3)
        self.register_buffer("tree_joints", (rest_tree[:, None] + shift[:, :, None]).reshape(2 * n, 16, 3))
        self.register_buffer("finger_rest", joints[self.fingers])  # (30,3)
        self.register_buffer("transl", transl.clone())
        self.n = n

    def forward(self, finger_rotations: torch.Tensor) -> torch.Tensor:
        """finger_rotations (N,30,3,3) local, left hand then right -> subset vertices (N,K,3)."""
        n = self.n
        local = finger_rotations.reshape(n, 2, 15, 3, 3).transpose(0, 1).reshape(2 * n, 15, 3, 3)
        rotations = torch.cat([self.wrist_r[:, None], local], dim=1)
        world_t, world_r, _ = forward_kinematics(rotations, self.tree_joints, self.local_parents, self.levels)
        world_r = world_r[:, 1:].reshape(2, n, 15, 3, 3).transpose(0, 1).reshape(n, 30, 3, 3)
        world_t = world_t[:, 1:].reshape(2, n, 15, 3).transpose(0, 1).reshape(n, 30, 3)
        skin_t = world_t - (world_r @ self.finger_rest[..., None])[..., 0]
        if not self.has_correctives:
            return self.constant + blend_affine(self.folded.to(world_r.device), world_r, skin_t)
        rot = self.body_rotations.clone()
        rot[:, self.fingers] = finger_rotations
        all_r = self.fixed_r.clone()
        all_t = self.fixed_t.clone()
        all_r[:, self.fingers] = world_r
        all_t[:, self.fingers] = skin_t
        offsets = (_pose_feature(rot) @ self.posedirs).reshape(n, -1, 3)
        blended_r = (self.weights @ all_r.reshape(n, -1, 9)).reshape(n, -1, 3, 3)
        blended_t = self.weights @ all_t
        return torch.einsum("nkcd,nkd->nkc", blended_r, self.rest + offsets) + blended_t + self.transl[:, None]
