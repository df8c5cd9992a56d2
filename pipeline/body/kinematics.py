"""Forward kinematics of a kinematic tree, parallel over the joints of each tree depth.

smplx's `batch_rigid_transform` walks the joints one by one with 4x4 products. Here the
joints of one depth are composed together, and the arrays are joint-major with the frame
axis last, ``(J, 4, 3, N)``: column d of joint j's affine map ``[R | t]`` at ``[j, d]``.
Every 3x3 product is then a handful of long elementwise vector operations (no tiny
batched matrix products), the parents of one depth are always the previous depth, and
the result is already the right-hand side of the skinning matrix product
(`pipeline.body.skinning`). Same math as smplx, float-precision agreement.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import torch


@dataclass(frozen=True)
class KinematicTree:
    """A joint tree grouped by depth.

    levels[d] (n_d,): the joints at depth d+1 below the root; parent_slots[d] (n_d,): the
    position of each one's parent inside the previous depth's list (the root for d = 0);
    order (J,): root, then the levels concatenated; inverse (J,): ``order``'s inverse.
    """

    parents: tuple[int, ...]
    levels: tuple[torch.Tensor, ...]
    parent_slots: tuple[torch.Tensor, ...]
    order: torch.Tensor
    inverse: torch.Tensor


@lru_cache(maxsize=64)
def kinematic_tree(parents: tuple[int, ...]) -> KinematicTree:
    """The `KinematicTree` of a parents list (parents[0] is the root's, ignored)."""
    depth = [0] * len(parents)
    for j in range(1, len(parents)):
        if not 0 <= parents[j] < j:
            raise ValueError(f"kinematic tree: joint {j} has parent {parents[j]}, expected a joint before it")
        depth[j] = depth[parents[j]] + 1
    levels, slots, previous = [], [], [0]
    for d in range(1, max(depth, default=0) + 1):
        level = [j for j in range(1, len(parents)) if depth[j] == d]
        slots.append(torch.tensor([previous.index(parents[j]) for j in level], dtype=torch.long))
        levels.append(torch.tensor(level, dtype=torch.long))
        previous = level
    order = torch.cat([torch.zeros(1, dtype=torch.long), *levels])
    return KinematicTree(tuple(parents), tuple(levels), tuple(slots), order, torch.argsort(order))


def tree_levels(parents: torch.Tensor) -> list[torch.Tensor]:
    """Joint indices grouped by depth below the root (root excluded): list of (n_d,) tensors."""
    return list(kinematic_tree(tuple(int(p) for p in parents.tolist())).levels)


def rigid_transforms(local: torch.Tensor, tree: KinematicTree) -> torch.Tensor:
    """World affine maps of every joint, joint-major: (J,4,3,N).

    ``local`` (J,4,3,N): per joint, the transposed local rotation ``R_j^T`` in rows 0-2
    (``local[j, k, i] = R_j[i, k]``) and the rest-pose offset from the parent joint
    ``J_j - J_parent`` in row 3 (the root's own rest location). The result holds
    ``W_j^T`` (rows 0-2, the world rotation's columns) and the posed joint location
    (row 3), so a rest point x of joint j's frame lands at ``W_j (x - J_j) + posed_j``.
    """
    device = local.device
    world = [local[:1]]
    for level, slots in zip(tree.levels, tree.parent_slots, strict=True):
        parent = world[-1].index_select(0, slots.to(device))  # (n_d,4,3,N)
        child = local.index_select(0, level.to(device))  # (n_d,4,3,N)
        # child^T = [R^T ; rel^T] @ parent_rot^T, then add the parent's location
        composed = (child[:, :, :, None] * parent[:, None, :3]).sum(2)
        composed[:, 3] += parent[:, 3]
        world.append(composed)
    return torch.cat(world).index_select(0, tree.inverse.to(device))


def local_affine(rotations: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """`rigid_transforms`' input (J,4,3,N) from frame-major rotations (N,J,3,3) and rest
    offsets from each joint's parent (J,3) (one shape) or (N,J,3) (a shape per frame)."""
    rot_t = rotations.permute(1, 3, 2, 0)  # (J,k,i,N) = R[i,k]
    n = rotations.shape[0]
    rel = offsets[:, :, None] if offsets.dim() == 2 else offsets.permute(1, 2, 0)
    return torch.cat([rot_t, rel.expand(-1, -1, n)[:, None]], dim=1)


def local_affine_axis_angle(axis_angle: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """`local_affine` straight from axis-angle (N,J,3) and offsets (J,3), for inference.

    Rodrigues' formula ``R = cos t I + (sin t / t) [v]x + ((1 - cos t) / t^2) v v^T``, the
    one of `pipeline.geometry.rotations.axis_angle_to_matrix`, evaluated entry by entry in
    the joint-major layout: about twice as fast as converting that function's frame-major
    output. Its value is exact at t = 0 (sinc), its gradient there is not: callers that
    need gradients in the pose use `local_affine(axis_angle_to_matrix(...))`.
    """
    x, y, z = axis_angle.permute(1, 2, 0).unbind(1)  # (J,N) each
    t_sq = x * x + y * y + z * z
    t = t_sq.sqrt()
    a = torch.sinc(t * (1.0 / torch.pi))  # sin t / t
    b = torch.sinc(t * (0.5 / torch.pi))
    b = 0.5 * b * b  # (1 - cos t) / t^2 without cancellation
    c = 1.0 - b * t_sq  # cos t
    bx, by, bz, ax, ay, az = b * x, b * y, b * z, a * x, a * y, a * z
    bxy, bxz, byz = bx * y, bx * z, by * z
    out = axis_angle.new_empty(x.shape[0], 4, 3, x.shape[1])
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = c + bx * x, bxy + az, bxz - ay  # row k holds R[:, k]
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = bxy - az, c + by * y, byz + ax
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = bxz + ay, byz - ax, c + bz * z
    out[:, 3] = offsets[:, :, None]
    return out


def parent_offsets(joints: torch.Tensor, parents: torch.Tensor) -> torch.Tensor:
    """Rest joints (...,J,3) -> offsets from each joint's parent (...,J,3) (root: itself)."""
    rel = joints.clone()
    rel[..., 1:, :] = joints[..., 1:, :] - joints[..., parents[1:], :]
    return rel


def forward_kinematics(
    rotations: torch.Tensor, joints: torch.Tensor, parents: torch.Tensor, levels: list[torch.Tensor] | None = None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Posed joints and the skinning transforms of every joint, frame-major.

    rotations (N,J,3,3) local joint rotations; joints (N,J,3) or (J,3) rest joint locations;
    parents (J,); ``levels`` is accepted for older callers and not needed. Returns posed
    joints (N,J,3), and the transforms that map a rest-pose point of joint j's part to its
    posed place, ``x' = R_j x + t_j``: R (N,J,3,3), t (N,J,3) (smplx's ``A``).
    """
    tree = kinematic_tree(tuple(int(p) for p in parents.tolist()))
    world = rigid_transforms(local_affine(rotations, parent_offsets(joints, parents)), tree)
    world_r = world[:, :3].permute(3, 0, 2, 1)  # (N,J,i,k)
    posed = world[:, 3].permute(2, 0, 1)  # (N,J,3)
    rest = joints if joints.dim() == 3 else joints.expand(rotations.shape[0], -1, -1)
    t = posed - (world_r * rest[..., None, :]).sum(-1)
    return posed, world_r, t
