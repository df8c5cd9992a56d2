"""A simple self-penetration figure: forearms and hands inside a capsule around the torso.

The capsule's axis runs from the pelvis joint to the neck joint; its radius is a low
percentile of the torso vertices' distances to that axis, so the capsule stays inside the
torso and a forearm or hand vertex inside it is inside the body. Approximate by design:
it catches arms driven through the trunk (what a re-alignment can do), not finger-on-belly
contact or leg-leg intersections.
"""

from __future__ import annotations

import torch

from pipeline.quality.surface import SurfaceSample

PELVIS, NECK = 0, 12
RADIUS_PERCENTILE = 0.2


def _axis_distance(points: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Distance (T,K) of points (T,K,3) to the segments a-b (T,3)."""
    ab = b - a
    t = ((points - a[:, None]) * ab[:, None]).sum(-1) / (ab * ab).sum(-1, keepdim=True).clamp_min(1e-12)
    nearest = a[:, None] + t.clamp(0.0, 1.0)[..., None] * ab[:, None]
    return torch.linalg.vector_norm(points - nearest, dim=-1)


def torso_radius(vertices: torch.Tensor, joints: torch.Tensor, surface: SurfaceSample) -> float:
    """Capsule radius (m) from the torso vertices of vertices (T,K,3), joints (T,J,3)."""
    torso = torch.as_tensor(surface.torso, device=vertices.device)
    d = _axis_distance(vertices[:, torso], joints[:, PELVIS], joints[:, NECK])
    return float(torch.quantile(d.reshape(-1).float(), RADIUS_PERCENTILE))


def self_penetration(vertices: torch.Tensor, joints: torch.Tensor, surface: SurfaceSample, radius: float) -> float:
    """Mean over frames of the deepest forearm/hand vertex inside the torso capsule (m)."""
    limbs = torch.as_tensor(surface.forearms | surface.hands, device=vertices.device)
    d = _axis_distance(vertices[:, limbs], joints[:, PELVIS], joints[:, NECK])
    return float((radius - d).clamp_min(0.0).amax(dim=1).mean())
