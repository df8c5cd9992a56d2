"""Marker-only skinning: linear blend skinning of a chosen vertex subset, batched over frames.

smplx's forward pass shapes, poses and skins all 10,475 (or 6,890) vertices every frame.
The markers (77 vertices) need only their own rows of the template, shape directions, pose
correctives and skinning weights, plus the joints — and the joints are linear in the
betas, so their regression is folded into two small precomputed tensors. Pose correctives
are skipped when a model has none (the synthetic models). It agrees with smplx's full
pass at those vertices to float precision and stays differentiable in every input.
"""

from __future__ import annotations

import numpy as np
import torch

from pipeline.body.kinematics import forward_kinematics, tree_levels
from pipeline.geometry.rotations import axis_angle_to_matrix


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
        self.register_buffer("posedirs", posedirs[:, ids].reshape(posedirs.shape[0], -1).clone())
        self.register_buffer("weights", layer.lbs_weights[ids].clone())  # (K,J)
        jreg = layer.J_regressor.to(dtype)  # (J,V)
        self.register_buffer("joints_template", jreg @ layer.v_template)  # (J,3)
        self.register_buffer(
            "joints_shapedirs",
            torch.einsum("jv,vcb->jcb", jreg, shapedirs[..., : self.num_betas]),
        )  # (J,3,B)
        self.n_joints = int(jreg.shape[0])
        self.levels = tree_levels(self.parents)
        self.has_correctives = bool(self.posedirs.abs().max() > 0)

    def forward(self, betas: torch.Tensor, full_pose: torch.Tensor, transl: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Posed subset vertices (N,K,3) and joints (N,J,3).

        betas (N,B) or (B,) with B <= the layer's num_betas; full_pose (N,J,3) axis-angle in
        the layer's joint order (global orient first); transl (N,3).
        """
        n = full_pose.shape[0]
        dtype = self.v_template.dtype
        b = betas.to(dtype).reshape(-1, betas.shape[-1]).expand(n, -1)
        if b.shape[1] < self.num_betas:
            b = torch.nn.functional.pad(b, (0, self.num_betas - b.shape[1]))
        b = b[:, : self.num_betas]
        v_shaped = self.v_template + torch.einsum("nb,kcb->nkc", b, self.shapedirs)
        joints = self.joints_template + torch.einsum("nb,jcb->njc", b, self.joints_shapedirs)
        rot = axis_angle_to_matrix(full_pose.to(dtype))  # (N,J,3,3)
        v_posed = v_shaped
        if self.has_correctives:
            ident = torch.eye(3, dtype=dtype, device=rot.device)
            pose_feature = (rot[:, 1:] - ident).reshape(n, -1)
            v_posed = v_shaped + (pose_feature @ self.posedirs).reshape(n, -1, 3)
        joints_posed, world_r, world_t = forward_kinematics(rot, joints, self.parents, self.levels)
        # blend the per-joint affine maps (N,J,12) with the subset's weights (K,J)
        blended = self.weights @ torch.cat([world_r.reshape(n, -1, 9), world_t], dim=-1)
        r, t = blended[..., :9].reshape(n, -1, 3, 3), blended[..., 9:]
        verts = (r @ v_posed[..., None])[..., 0] + t
        shift = transl.to(dtype)[:, None]
        return verts + shift, joints_posed + shift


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
