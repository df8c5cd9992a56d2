"""Rotation representations and their conversions, batched over leading dimensions.

Every function takes torch tensors with any leading shape ``...`` and works in float32 and
float64. Conventions:
- axis-angle ``(...,3)``: rotation axis times angle in radians;
- quaternion ``(...,4)``: ``(w, x, y, z)``, Hamilton product, unit norm;
- matrix ``(...,3,3)``: acts on column vectors, ``p' = R @ p``;
- 6D ``(...,6)``: the first two ROWS of R, flattened (InterAct's object-rotation feature);
- Euler angles ``(...,3)``: one angle per letter of ``order``, ``convention`` extrinsic
  (fixed axes, scipy's lowercase ``'xyz'``) or intrinsic (moving axes, scipy's ``'XYZ'``).
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F

# Below this angle (rad) the Taylor series replaces sin(t)/t-type ratios: at 1e-2 the
# next neglected term is ~1e-12 relative, below float32 and float64 resolution of R.
_SMALL_ANGLE = 1e-2


def _skew(v: torch.Tensor) -> torch.Tensor:
    """Cross-product matrix: (...,3) -> (...,3,3) with ``skew(v) @ u == cross(v, u)``."""
    x, y, z = v.unbind(-1)
    zero = torch.zeros_like(x)
    rows = [zero, -z, y, z, zero, -x, -y, x, zero]
    return torch.stack(rows, dim=-1).reshape(*v.shape[:-1], 3, 3)


def _norm(v: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Norm and squared norm over the last dim of (...,n); torch's norm has gradient 0 at 0."""
    return torch.linalg.vector_norm(v, dim=-1), (v * v).sum(-1)


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues' formula: axis-angle (...,3) -> rotation matrix (...,3,3).

    Uses ``R = I + A K + B K^2`` with the unnormalised cross matrix ``K = [v]x`` and
    ``A = sin t / t``, ``B = (1 - cos t) / t^2 = 2 sin^2(t/2) / t^2`` (no cancellation), and
    their Taylor series below a small angle, so the value and gradient are finite at 0.
    """
    angle, angle_sq = _norm(axis_angle)
    small = angle < _SMALL_ANGLE
    safe = torch.where(small, torch.ones_like(angle), angle)
    a_big = torch.sin(safe) / safe
    b_big = 0.5 * (torch.sin(0.5 * safe) / (0.5 * safe)) ** 2
    a_small = 1.0 - angle_sq / 6.0 + angle_sq * angle_sq / 120.0
    b_small = 0.5 - angle_sq / 24.0 + angle_sq * angle_sq / 720.0
    a = torch.where(small, a_small, a_big)[..., None, None]
    b = torch.where(small, b_small, b_big)[..., None, None]
    k = _skew(axis_angle)
    eye = torch.eye(3, dtype=axis_angle.dtype, device=axis_angle.device)
    return eye + a * k + b * (k @ k)


def quaternion_to_matrix(quaternion: torch.Tensor) -> torch.Tensor:
    """Quaternion (...,4) wxyz -> rotation matrix (...,3,3); the input need not be unit."""
    w, x, y, z = quaternion.unbind(-1)
    two_s = 2.0 / (quaternion * quaternion).sum(-1)
    # fmt: off
    m = torch.stack(
        [
            1 - two_s * (y * y + z * z), two_s * (x * y - z * w), two_s * (x * z + y * w),
            two_s * (x * y + z * w), 1 - two_s * (x * x + z * z), two_s * (y * z - x * w),
            two_s * (x * z - y * w), two_s * (y * z + x * w), 1 - two_s * (x * x + y * y),
        ],
        dim=-1,
    )
    # fmt: on
    return m.reshape(*quaternion.shape[:-1], 3, 3)


def matrix_to_quaternion(matrix: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (...,3,3) -> unit quaternion (...,4) wxyz with w >= 0.

    Shepperd's method: of the four algebraically equal candidates, each divides by one of
    4|w|, 4|x|, 4|y|, 4|z|; the one with the largest divisor is used, which keeps the
    result accurate at every angle, including pi (where w -> 0).
    """
    m = matrix
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    # 4 q_i^2 for i = w, x, y, z
    four_sq = torch.stack(
        [
            1.0 + m00 + m11 + m22,
            1.0 + m00 - m11 - m22,
            1.0 - m00 + m11 - m22,
            1.0 - m00 - m11 + m22,
        ],
        dim=-1,
    )
    best = four_sq.argmax(-1, keepdim=True)
    # Only the chosen candidate's divisor is used; the clamp keeps the others finite.
    two_q = torch.sqrt(four_sq.clamp_min(0.25))
    candidates = torch.stack(
        [
            torch.stack([two_q[..., 0] ** 2, m21 - m12, m02 - m20, m10 - m01], dim=-1),
            torch.stack([m21 - m12, two_q[..., 1] ** 2, m10 + m01, m02 + m20], dim=-1),
            torch.stack([m02 - m20, m10 + m01, two_q[..., 2] ** 2, m12 + m21], dim=-1),
            torch.stack([m10 - m01, m20 + m02, m21 + m12, two_q[..., 3] ** 2], dim=-1),
        ],
        dim=-2,
    ) / (2.0 * two_q[..., None])
    index = best[..., None].expand(*best.shape[:-1], 1, 4)
    q = torch.gather(candidates, -2, index).squeeze(-2)
    q = F.normalize(q, dim=-1)
    return standardize_quaternion(q)


def standardize_quaternion(quaternion: torch.Tensor) -> torch.Tensor:
    """(...,4) wxyz -> the same rotation with w >= 0 (q and -q are one rotation)."""
    return torch.where(quaternion[..., :1] < 0, -quaternion, quaternion)


def axis_angle_to_quaternion(axis_angle: torch.Tensor) -> torch.Tensor:
    """Axis-angle (...,3) -> unit quaternion (...,4) wxyz; finite gradient at 0."""
    angle, angle_sq = _norm(axis_angle)
    small = angle < _SMALL_ANGLE
    safe = torch.where(small, torch.ones_like(angle), angle)
    # sin(t/2) / t and its series
    ratio = torch.where(small, 0.5 - angle_sq / 48.0, torch.sin(0.5 * safe) / safe)
    w = torch.cos(0.5 * angle)
    return torch.cat([w[..., None], axis_angle * ratio[..., None]], dim=-1)


def quaternion_to_axis_angle(quaternion: torch.Tensor) -> torch.Tensor:
    """Unit quaternion (...,4) wxyz -> axis-angle (...,3) with angle in [0, pi].

    ``t = 2 atan2(|xyz|, w)`` after flipping to w >= 0, accurate at 0 and at pi.
    """
    q = standardize_quaternion(quaternion)
    sin_half = torch.linalg.vector_norm(q[..., 1:], dim=-1)
    half = torch.atan2(sin_half, q[..., 0])
    angle = 2.0 * half
    small = angle < _SMALL_ANGLE
    safe = torch.where(small, torch.ones_like(angle), angle)
    # sin(t/2) / t and its series, divided out of xyz
    ratio = torch.where(small, 0.5 - angle * angle / 48.0, torch.sin(0.5 * safe) / safe)
    return q[..., 1:] / ratio[..., None]


def matrix_to_axis_angle(matrix: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (...,3,3) -> axis-angle (...,3), angle in [0, pi]; robust near pi.

    At exactly pi, axis and its negative are the same rotation; either may be returned.
    """
    return quaternion_to_axis_angle(matrix_to_quaternion(matrix))


def quaternion_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product (...,4) x (...,4) -> (...,4) wxyz: the rotation ``b`` then ``a``."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        dim=-1,
    )


def quaternion_conjugate(quaternion: torch.Tensor) -> torch.Tensor:
    """(...,4) wxyz -> conjugate, the inverse rotation of a unit quaternion."""
    return quaternion * quaternion.new_tensor([1.0, -1.0, -1.0, -1.0])


def matrix_to_rotation_6d(matrix: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (...,3,3) -> 6D (...,6): the first two rows of R, row-major."""
    return matrix[..., :2, :].reshape(*matrix.shape[:-2], 6)


def rotation_6d_to_matrix(rotation_6d: torch.Tensor) -> torch.Tensor:
    """6D (...,6) -> rotation matrix (...,3,3) by Gram-Schmidt on the two rows.

    Row 1 is normalised, row 2 loses its row-1 component and is normalised, row 3 is their
    cross product; so any 6D value with independent rows maps to a proper rotation.
    """
    a1, a2 = rotation_6d[..., :3], rotation_6d[..., 3:]
    b1 = F.normalize(a1, dim=-1)
    b2 = F.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-2)


def axis_rotation(axis: str, angle: torch.Tensor) -> torch.Tensor:
    """Rotation by ``angle`` (...,) rad about the x, y or z axis (right-handed) -> (...,3,3)."""
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(angle), torch.zeros_like(angle)
    if axis == "x":
        rows = [one, zero, zero, zero, c, -s, zero, s, c]
    elif axis == "y":
        rows = [c, zero, s, zero, one, zero, -s, zero, c]
    elif axis == "z":
        rows = [c, -s, zero, s, c, zero, zero, zero, one]
    else:
        raise ValueError(f"axis_rotation: axis must be 'x', 'y' or 'z', got {axis!r}")
    return torch.stack(rows, dim=-1).reshape(*angle.shape, 3, 3)


def euler_to_matrix(
    angles: torch.Tensor,
    order: str = "xyz",
    convention: Literal["extrinsic", "intrinsic"] = "extrinsic",
) -> torch.Tensor:
    """Euler angles (...,3) -> rotation matrix (...,3,3).

    ``angles[..., i]`` is the angle (rad) about axis ``order[i]``, applied first to last.
    ``extrinsic``: each rotation about the fixed world axes, ``R = R3 @ R2 @ R1``
    (scipy ``Rotation.from_euler('xyz', a)``, lowercase). ``intrinsic``: about the axes
    as already rotated, ``R = R1 @ R2 @ R3`` (scipy ``from_euler('XYZ', a)``, uppercase).
    ``order`` is three letters from x, y, z in lowercase; the convention is the keyword.
    """
    if len(order) != 3 or any(axis not in "xyz" for axis in order):
        raise ValueError(
            f"euler_to_matrix: order must be three lowercase letters from 'xyz' (got {order!r}); "
            "say extrinsic/intrinsic with convention=, not with letter case"
        )
    if convention not in ("extrinsic", "intrinsic"):
        raise ValueError(
            f"euler_to_matrix: convention must be 'extrinsic' or 'intrinsic' (got {convention!r})"
        )
    if angles.shape[-1] != 3:
        raise ValueError(
            f"euler_to_matrix: angles must have shape (...,3), got {tuple(angles.shape)}"
        )
    r1, r2, r3 = (axis_rotation(axis, angles[..., i]) for i, axis in enumerate(order))
    return r3 @ r2 @ r1 if convention == "extrinsic" else r1 @ r2 @ r3


def relative_rotation_angle(matrix_a: torch.Tensor, matrix_b: torch.Tensor) -> torch.Tensor:
    """Geodesic distance (rad, in [0, pi]) between rotations (...,3,3) and (...,3,3) -> (...).

    The angle of ``R_a^T R_b``, as ``atan2(sin, cos)`` from its skew part and trace, which
    stays accurate near 0 and near pi (``acos`` of the trace alone does not).
    """
    rel = matrix_a.transpose(-1, -2) @ matrix_b
    cos = 0.5 * (rel[..., 0, 0] + rel[..., 1, 1] + rel[..., 2, 2] - 1.0)
    skew = torch.stack(
        [
            rel[..., 2, 1] - rel[..., 1, 2],
            rel[..., 0, 2] - rel[..., 2, 0],
            rel[..., 1, 0] - rel[..., 0, 1],
        ],
        dim=-1,
    )
    sin = torch.linalg.vector_norm(skew, dim=-1)
    return torch.atan2(0.5 * sin, cos)


def slerp(q0: torch.Tensor, q1: torch.Tensor, t: torch.Tensor | float) -> torch.Tensor:
    """Spherical linear interpolation of unit quaternions (...,4), shortest path.

    ``t`` broadcasts against the leading dims (0 gives q0, 1 gives q1). ``q1`` is flipped
    when ``q0 . q1 < 0`` so the arc is the short one; nearly equal quaternions fall back to
    normalised linear interpolation, where slerp's ``sin(theta)`` denominator vanishes.
    """
    t = torch.as_tensor(t, dtype=q0.dtype, device=q0.device)[..., None]
    dot = (q0 * q1).sum(-1, keepdim=True)
    q1 = torch.where(dot < 0, -q1, q1)
    # angle between the unit 4-vectors without acos, whose gradient is infinite at 1
    chord = torch.linalg.vector_norm(q0 - q1, dim=-1)
    span = torch.linalg.vector_norm(q0 + q1, dim=-1)
    theta = 2.0 * torch.atan2(chord, span)[..., None]
    sin_theta = torch.sin(theta)
    near = sin_theta < 1e-6
    safe_sin = torch.where(near, torch.ones_like(sin_theta), sin_theta)
    w0 = torch.where(near, 1.0 - t, torch.sin((1.0 - t) * theta) / safe_sin)
    w1 = torch.where(near, t, torch.sin(t * theta) / safe_sin)
    return F.normalize(w0 * q0 + w1 * q1, dim=-1)


def _bracket(t_src: torch.Tensor, t_dst: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For each of t_dst (S,), the left source index (S,) and the fraction (S,) towards the next.

    Times outside [t_src[0], t_src[-1]] are clamped: the first/last sample is held.
    Computed in float64 whatever the value dtype, so long clips keep sub-frame accuracy.
    """
    t_src = torch.as_tensor(t_src, dtype=torch.float64)
    t_dst = torch.as_tensor(t_dst, dtype=torch.float64, device=t_src.device)
    if t_src.ndim != 1 or t_dst.ndim != 1:
        raise ValueError(
            "resample: t_src and t_dst must be 1-D, "
            f"got {tuple(t_src.shape)} and {tuple(t_dst.shape)}"
        )
    if t_src.shape[0] < 2:
        raise ValueError(f"resample: need at least 2 source samples, got {t_src.shape[0]}")
    if not bool((t_src[1:] > t_src[:-1]).all()):
        raise ValueError("resample: t_src must be strictly increasing")
    t = t_dst.clamp(t_src[0], t_src[-1])
    left = (torch.searchsorted(t_src, t, right=True) - 1).clamp(0, t_src.shape[0] - 2)
    fraction = (t - t_src[left]) / (t_src[left + 1] - t_src[left])
    return left, fraction


def resample_linear(values: torch.Tensor, t_src: torch.Tensor, t_dst: torch.Tensor) -> torch.Tensor:
    """Linear interpolation in time: values (T,...) at t_src (T,) -> (S,...) at t_dst (S,).

    For translations and other vector quantities; times beyond the ends hold the end value.
    """
    left, fraction = _bracket(t_src, t_dst)
    fraction = fraction.to(values).reshape(-1, *([1] * (values.ndim - 1)))
    return values[left] * (1.0 - fraction) + values[left + 1] * fraction


def resample_rotations(
    axis_angle: torch.Tensor, t_src: torch.Tensor, t_dst: torch.Tensor
) -> torch.Tensor:
    """Spherical interpolation in time: axis-angle (T,...,3) at t_src (T,) -> (S,...,3) at t_dst.

    Each output is the slerp (shortest path) between the two bracketing source rotations;
    times beyond the ends hold the end rotation.
    """
    left, fraction = _bracket(t_src, t_dst)
    quaternion = axis_angle_to_quaternion(axis_angle)
    fraction = fraction.to(axis_angle).reshape(-1, *([1] * (axis_angle.ndim - 2)))
    return quaternion_to_axis_angle(slerp(quaternion[left], quaternion[left + 1], fraction))


def resample_times(
    n_frames: int, fps_src: float, fps_dst: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample times (s, float64) of a clip: (T,) at ``fps_src`` and (S,) at ``fps_dst``.

    Both start at 0; the target grid covers the source span [0, (T-1)/fps_src] without
    extrapolating (a target time within 1e-9 s of the end counts as inside).
    """
    if n_frames < 2:
        raise ValueError(f"resample_times: need at least 2 frames, got {n_frames}")
    if fps_src <= 0 or fps_dst <= 0:
        raise ValueError(f"resample_times: fps must be positive, got {fps_src} -> {fps_dst}")
    duration = (n_frames - 1) / fps_src
    n_dst = int(duration * fps_dst + 1e-9 * fps_dst) + 1
    t_src = torch.arange(n_frames, dtype=torch.float64) / fps_src
    t_dst = torch.arange(n_dst, dtype=torch.float64) / fps_dst
    return t_src, t_dst
