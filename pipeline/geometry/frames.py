"""Rigid frames: a rotation R (...,3,3) and translation t (...,3) mapping ``p -> R @ p + t``.

The world is y-up; "heading" is the yaw about +y measured from +z towards +x, so a body
with heading ``h`` faces ``(sin h, 0, cos h)`` and ``rotation_about_y(-h)`` turns it to
face +z. Torch, batched over leading dims, float32 and float64.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from pipeline.geometry.rotations import axis_angle_to_matrix, axis_rotation


def transform_points(
    rotation: torch.Tensor, translation: torch.Tensor, points: torch.Tensor
) -> torch.Tensor:
    """Apply ``p -> R @ p + t``: R (...,3,3), t (...,3), points (...,N,3) -> (...,N,3)."""
    return points @ rotation.transpose(-1, -2) + translation[..., None, :]


def posed_object_points(points: torch.Tensor, rotation: torch.Tensor, translation: torch.Tensor,
                        scale: torch.Tensor | None = None) -> torch.Tensor:
    """Object template points (P,3), or per frame (T,P,3), posed ``s R p + t``: R (T,3,3),
    t (T,3), s (T,) the object's size relative to its template (None: 1) -> (T,P,3).

    The one posing of object points (contract: ``object/rotation``, ``object/translation``,
    ``object/scale``); `object_frame` is its inverse.
    """
    posed = torch.einsum("tij,tpj->tpi" if points.dim() == 3 else "tij,pj->tpi", rotation, points)
    if scale is not None:
        posed = posed * scale[:, None, None]
    return posed + translation[:, None]


def object_frame(points: torch.Tensor, rotation: torch.Tensor, translation: torch.Tensor,
                 scale: torch.Tensor | None = None) -> torch.Tensor:
    """World points (T,K,3) in the template frame of an object posed ``s R p + t``:
    ``R^T (p - t) / s`` (R (T,3,3), t (T,3), s (T,) or None) -> (T,K,3)."""
    local = torch.bmm(points - translation[:, None], rotation)
    return local if scale is None else local / scale[:, None, None]


def compose_transforms(
    rotation_a: torch.Tensor,
    translation_a: torch.Tensor,
    rotation_b: torch.Tensor,
    translation_b: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The transform ``a after b`` (apply b, then a): (R_a R_b (...,3,3), R_a t_b + t_a (...,3))."""
    rotation = rotation_a @ rotation_b
    translation = (rotation_a @ translation_b[..., None])[..., 0] + translation_a
    return rotation, translation


def invert_transform(
    rotation: torch.Tensor, translation: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Inverse of ``p -> R p + t``: (R^T (...,3,3), -R^T t (...,3))."""
    rotation_t = rotation.transpose(-1, -2)
    return rotation_t, -(rotation_t @ translation[..., None])[..., 0]


def to_homogeneous(rotation: torch.Tensor, translation: torch.Tensor) -> torch.Tensor:
    """R (...,3,3), t (...,3) -> the 4x4 matrix (...,4,4) ``[[R, t], [0, 1]]``."""
    top = torch.cat([rotation, translation[..., None]], dim=-1)
    bottom = torch.zeros_like(top[..., :1, :])
    bottom[..., 0, 3] = 1.0
    return torch.cat([top, bottom], dim=-2)


def from_homogeneous(matrix: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """4x4 matrix (...,4,4) -> (R (...,3,3), t (...,3)); the bottom row is not checked."""
    return matrix[..., :3, :3], matrix[..., :3, 3]


def rotation_about_y(angle: torch.Tensor) -> torch.Tensor:
    """Rotation by ``angle`` (...,) rad about +y (right-handed) -> (...,3,3)."""
    return axis_rotation("y", angle)


def rotate_about_y(points: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rotate points (...,N,3) about the +y axis through the origin by ``angle`` (...,) rad."""
    return points @ rotation_about_y(angle).transpose(-1, -2)


def rotation_between_vectors(source: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The smallest rotation (...,3,3) taking direction ``source`` (...,3) onto ``target`` (...,3).

    Inputs need not be unit. For opposite directions (no unique smallest rotation) it turns
    by pi about an axis perpendicular to ``source``. Used for ground-normal tilt correction:
    ``rotation_between_vectors(measured_normal, (0, 1, 0))`` levels the ground.
    """
    a = F.normalize(source, dim=-1)
    b = F.normalize(target, dim=-1)
    a, b = torch.broadcast_tensors(a, b)
    axis = torch.linalg.cross(a, b, dim=-1)
    sin = torch.linalg.vector_norm(axis, dim=-1)
    cos = (a * b).sum(-1)
    angle = torch.atan2(sin, cos)
    # Axis for the antiparallel case: a x e, with e the basis vector least aligned with a.
    basis = torch.eye(3, dtype=a.dtype, device=a.device)
    helper = basis[a.abs().argmin(-1)]
    fallback = F.normalize(torch.linalg.cross(a, helper, dim=-1), dim=-1)
    degenerate = (sin < 1e-7)[..., None]
    unit_axis = torch.where(
        degenerate, fallback, axis / torch.where(degenerate, 1.0, sin[..., None])
    )
    # parallel: angle is 0 and the fallback axis does not matter
    return axis_angle_to_matrix(unit_axis * angle[..., None])


def heading_of_vector(forward: torch.Tensor) -> torch.Tensor:
    """Heading (...,) rad in (-pi, pi] of a direction (...,3): ``atan2(x, z)`` of its x-z part."""
    return torch.atan2(forward[..., 0], forward[..., 2])


def heading_of_matrix(
    rotation: torch.Tensor, forward: tuple[float, float, float] = (0.0, 0.0, 1.0)
) -> torch.Tensor:
    """Heading (...,) of a rotation (...,3,3): that of ``R @ forward``.

    ``forward`` is the local facing direction; +z for SMPL bodies in their rest frame.
    """
    local = torch.as_tensor(forward, dtype=rotation.dtype, device=rotation.device)
    return heading_of_vector(rotation @ local)


def canonical_transform(
    position: torch.Tensor, heading: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Rigid transform putting ``position`` (...,3) at the x-z origin, ``heading`` (...,) to +z.

    Returns (R (...,3,3), t (...,3)): a yaw about +y by ``-heading`` and a translation; the
    y coordinate (height above the ground) is kept. Applying it to a clip's first-frame
    pelvis and heading canonicalises the clip.
    """
    rotation = rotation_about_y(-heading)
    ground = position * position.new_tensor([1.0, 0.0, 1.0])
    return rotation, -(rotation @ ground[..., None])[..., 0]
