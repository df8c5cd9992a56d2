"""Forward kinematics of a kinematic tree, parallel over the joints of each tree depth.

smplx's `batch_rigid_transform` walks the joints one by one with 4x4 products; here the
joints of one depth are composed together with 3x3 rotations and 3-vector translations,
which is what makes marker extraction fast on a CPU. Same math, same results.
"""

from __future__ import annotations

import torch


def tree_levels(parents: torch.Tensor) -> list[torch.Tensor]:
    """Joint indices grouped by depth below the root (root excluded): list of (n_d,) tensors."""
    parents = [int(p) for p in parents.tolist()]
    depth = [0] * len(parents)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    return [torch.tensor([j for j in range(1, len(parents)) if depth[j] == d], dtype=torch.long)
            for d in range(1, max(depth) + 1)]


def forward_kinematics(
    rotations: torch.Tensor, joints: torch.Tensor, parents: torch.Tensor, levels: list[torch.Tensor]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Posed joints and the skinning transforms of every joint.

    rotations (N,J,3,3) local joint rotations; joints (N,J,3) rest joint locations; parents (J,);
    levels from `tree_levels`. Returns posed joints (N,J,3), and the transforms A that map a
    rest-pose point of joint j's part to its posed place, ``x' = R_j x + t_j``: R (N,J,3,3),
    t (N,J,3) (smplx's ``A`` with the rest joint folded into t).
    """
    rel = joints.clone()
    rel[:, 1:] = joints[:, 1:] - joints[:, parents[1:]]
    world_r = torch.empty_like(rotations)
    world_t = torch.empty_like(joints)
    world_r[:, 0] = rotations[:, 0]
    world_t[:, 0] = joints[:, 0]
    for idx in levels:
        par = parents[idx]
        pr = world_r[:, par]
        world_r[:, idx] = pr @ rotations[:, idx]
        world_t[:, idx] = (pr @ rel[:, idx, :, None])[..., 0] + world_t[:, par]
    t = world_t - (world_r @ joints[..., None])[..., 0]
    return world_t, world_r, t
