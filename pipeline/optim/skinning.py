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
from pipeline.geometry.frames import object_frame
from pipeline.quality.surface import WRISTS, hand_joint_ids

__all__ = ["FixedShapeSkinning", "HandSkinning", "shaped_rest"]


class HandSkinning(torch.nn.Module):
    """Posed subset vertices for new finger rotations, with the body pose and shape fixed.

    body_rotations (N,J,3,3) and transl (N,3) fix every joint; only the 30 finger joints
    change. The vertices' contribution from the fixed joints is computed once.

    ``object_pose`` (R (N,3,3), t (N,3), s (N,) or None) of a fixed object: the vertices come
    out in its template frame, ``R^T (v - t) / s`` (`pipeline.geometry.frames.object_frame`).
    Skinning is linear in the joints' maps, so the frame change is applied to the 30 finger
    maps per frame rather than to every vertex per frame (and per backward pass).
    """

    def __init__(self, skinner: SubsetSkinner, betas: torch.Tensor, body_rotations: torch.Tensor,
                 transl: torch.Tensor, object_pose: tuple | None = None):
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
                self.register_buffer("constant", self._to_frame(constant + transl[:, None], object_pose))
            self.folded = folded_weights(weights[:, self.fingers], rest, sparse=True)
        wrists = list(WRISTS)
        # the per-hand sub-trees: node 0 = the wrist (its posed world rotation), nodes 1..15
        # the fingers with their shaped rest joints shifted so the wrist sits where it is posed
        self.register_buffer("wrist_r", world_r[:, wrists].transpose(0, 1).reshape(2 * n, 3, 3))
        rest_tree = torch.stack([joints[[WRISTS[0]] + left], joints[[WRISTS[1]] + right]])  # (2,16,3)
        shift = (posed[:, wrists] - joints[wrists]).transpose(0, 1)  # (2,N,3)
        self.register_buffer("tree_joints", (rest_tree[:, None] + shift[:, :, None]).reshape(2 * n, 16, 3))
        self.register_buffer("finger_rest", joints[self.fingers])  # (30,3)
        self.register_buffer("transl", self._to_frame(transl[:, None], object_pose)[:, 0])
        # maps in the object's frame: R_o^T / s on the left of each joint's rotation and translation
        frame = None
        if object_pose is not None:
            rotation, _, scale = object_pose
            frame = rotation.transpose(1, 2) if scale is None else rotation.transpose(1, 2) / scale[:, None, None]
        self.register_buffer("frame", frame)
        self.n = n

    @staticmethod
    def _to_frame(points: torch.Tensor, object_pose: tuple | None) -> torch.Tensor:
        """World points (N,K,3) in the template frame of ``object_pose`` (unchanged without one)."""
        return points if object_pose is None else object_frame(points, *object_pose)

    def _maps_to_frame(self, rotations: torch.Tensor, translations: torch.Tensor
                       ) -> tuple[torch.Tensor, torch.Tensor]:
        """Skinning maps R (N,M,3,3), t (N,M,3) composed with the object frame's linear part."""
        if self.frame is None:
            return rotations, translations
        return (torch.einsum("nij,nmjk->nmik", self.frame, rotations),
                torch.einsum("nij,nmj->nmi", self.frame, translations))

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
            moving = blend_folded(self.folded.to(world_r.device), joint_maps(*self._maps_to_frame(world_r, skin_t)))
            return self.constant + moving.permute(2, 0, 1)
        rot = self.body_rotations.clone()
        rot[:, self.fingers] = finger_rotations
        all_r = self.fixed_r.clone()
        all_t = self.fixed_t.clone()
        all_r[:, self.fingers] = world_r
        all_t[:, self.fingers] = skin_t
        points = self.rest[:, :, None] + pose_offsets(rot.permute(1, 3, 2, 0), self.posedirs)
        maps = joint_maps(*self._maps_to_frame(all_r, all_t))
        return blend_points(self.weights, maps, points).permute(2, 0, 1) + self.transl[:, None]
