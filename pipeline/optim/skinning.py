"""Hand-step skinning for the optimisers: new finger rotations on a fixed body.

While the hands are refined the body pose and shape stay fixed, so only the 30 finger
joints move: `HandSkinning` composes the two finger chains onto the fixed, posed wrists
and blends only the finger joints' maps, with the fixed joints' contribution computed
once. The skinning math itself (forward kinematics, folded weights, pose correctives)
is `pipeline.body`'s, as is `FixedShapeSkinning` for whole-body steps; it agrees with
`pipeline.body.skinning.SubsetSkinner` to float precision (tests/optim/test_skinning.py).
"""

from __future__ import annotations

import torch

from pipeline.body.kinematics import forward_kinematics
from pipeline.body.skinning import (
    FixedShapeSkinning,
    SubsetSkinner,
    blend_folded,
    blend_points,
    folded_weights,
    joint_maps,
    pose_offsets,
    shaped_rest,
)
from pipeline.quality.surface import WRISTS, hand_joint_ids

__all__ = ["FixedShapeSkinning", "HandSkinning", "shaped_rest"]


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
        with torch.no_grad():
            rest, joints = shaped_rest(skinner, betas)
            posed, world_r, world_t = forward_kinematics(body_rotations, joints, skinner.parents)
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
                constant = blend_folded(folded_weights(weights[:, fixed], rest, sparse=True),
                                        joint_maps(world_r[:, fixed], world_t[:, fixed])).permute(2, 0, 1)
                self.register_buffer("constant", constant + transl[:, None])
            self.folded = folded_weights(weights[:, self.fingers], rest, sparse=True)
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
        world_t, world_r, _ = forward_kinematics(rotations, self.tree_joints, self.local_parents)
        world_r = world_r[:, 1:].reshape(2, n, 15, 3, 3).transpose(0, 1).reshape(n, 30, 3, 3)
        world_t = world_t[:, 1:].reshape(2, n, 15, 3).transpose(0, 1).reshape(n, 30, 3)
        skin_t = world_t - (world_r * self.finger_rest[:, None, :]).sum(-1)
        if not self.has_correctives:
            moving = blend_folded(self.folded.to(world_r.device), joint_maps(world_r, skin_t))
            return self.constant + moving.permute(2, 0, 1)
        rot = self.body_rotations.clone()
        rot[:, self.fingers] = finger_rotations
        all_r = self.fixed_r.clone()
        all_t = self.fixed_t.clone()
        all_r[:, self.fingers] = world_r
        all_t[:, self.fingers] = skin_t
        points = self.rest[:, :, None] + pose_offsets(rot.permute(1, 3, 2, 0), self.posedirs)
        return blend_points(self.weights, joint_maps(all_r, all_t), points).permute(2, 0, 1) + self.transl[:, None]
