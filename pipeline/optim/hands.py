"""Step 2 of correction: hand correction, only the hand poses free.

E = l_cont E_cont + l_pene E_pene + l_smooth E_smooth + l_prior E_prior + l_hold E_hold
(paper, "Hand Correction" and supplementary): E_cont = sum_i c_i sum_j d_j[i] over the
vertices j of the hand's palm side, c_i the contact indicator of that hand's closest
distance at the step's input; E_pene the object SDF at the hand vertices (the cheap
symmetric form of the paper's human SDF at object vertices); E_smooth on the hand pose;
E_prior the range-of-motion limits; E_hold = (1 - c_i) ||h_i - h*_i||^2 keeps a hand away
from contact where it was. The palm side and E_hold follow the official correction code
(wzyabcas/InterAct hoi_correction/optimize_hand_behave.py: contact over "half of the hand,
inside of the palm's side ... without introducing severe penetration", and a pull to the
input pose weighted by 1 - c_i): pulling the back of the hand onto the object as well
curls the fingers into it. The palm side here is the hand vertices whose rest-pose normal
points down (the flat hands of the SMPL-H / SMPL-X rest pose face the floor), about half.

Both object terms are taken at every vertex of the hands, never at a sample: contact pulls
the vertices it sees onto the surface, and with a sample the vertices between them sank
into the object unseen by the penetration term (tests/optim/test_hands.py reproduces it).

Each hand is skinned only in the frames where it comes within the release distance of
the object: elsewhere its c_i = 0 and none of its vertices can penetrate, so those frames
feel only the smoothness, the hold and the prior. Most captured grasps are one-handed, and
the idle hand then costs nothing.
"""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from pipeline.body.skinning import SubsetSkinner
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.optim import losses
from pipeline.optim.hand_limits import HandLimits
from pipeline.optim.loop import LoopResult, minimise
from pipeline.optim.runtime import ClipContext
from pipeline.optim.skinning import HandSkinning
from pipeline.quality.metrics import contact_indicator
from pipeline.quality.surface import SurfaceSample, quality_surface
from schemas.optim import CorrectParams


def palm_side(layer, vertex_ids: np.ndarray) -> np.ndarray:
    """(K,) bool: the vertices (ids (K,)) whose normal on the rest template points down (-y)."""
    mesh = trimesh.Trimesh(layer.v_template.detach().cpu().numpy(), np.asarray(layer.faces, dtype=np.int64),
                           process=False)
    return np.asarray(mesh.vertex_normals)[np.asarray(vertex_ids), 1] < 0.0


def hand_surface(layer) -> SurfaceSample:
    """Every vertex of both hands (the sample the hand step optimises over)."""
    full = quality_surface(layer)
    return full.subset(full.hands)


def hand_correction(ctx: ClipContext, hand_pose: torch.Tensor, body_rotations: torch.Tensor, transl: torch.Tensor,
                    object_rotation: torch.Tensor, object_translation: torch.Tensor, surface: SurfaceSample,
                    limits: HandLimits | None, params: CorrectParams) -> tuple[torch.Tensor, LoopResult]:
    """New hand poses (T,30,3) axis-angle (left 15 then right 15) for hand_pose (T,30,3), the
    body fixed at body_rotations (T,J,3,3) local and transl (T,3), the object at R (T,3,3),
    t (T,3); ``surface``: every hand vertex (`hand_surface`); ``limits``: the range-of-motion
    prior (None: no prior term)."""
    p = params
    device, dtype = transl.device, transl.dtype
    skinner = SubsetSkinner(ctx.layer, surface.ids).to(device)
    left = torch.as_tensor(surface.left_hand, device=device)
    right = torch.as_tensor(surface.right_hand, device=device)
    with torch.no_grad():
        full = HandSkinning(skinner, ctx.betas, body_rotations, transl)
        sd = ctx.sdf(full(axis_angle_to_matrix(hand_pose)), object_rotation, object_translation,
                     scale=ctx.object_scale)
        closest = torch.stack([sd[:, left].amin(1), sd[:, right].amin(1)], dim=1)  # (T,2)
        indicator = contact_indicator(closest.clamp_min(0.0), p.contact_touch_m, p.contact_release_m)
        hold = (1.0 - indicator).repeat_interleave(15, dim=1)[..., None]  # (T,30,1): 1 - c_i per joint
        palm = palm_side(ctx.layer, surface.ids)
    if limits is not None:
        lower = torch.as_tensor(limits.lower, dtype=dtype, device=device).reshape(30, 3)
        upper = torch.as_tensor(limits.upper, dtype=dtype, device=device).reshape(30, 3)
    pose = torch.nn.Parameter(hand_pose.detach().clone())
    n_frames = hand_pose.shape[0]
    near = [_NearHand(ctx, surface, side, frames, indicator[:, hand], palm, body_rotations, transl,
                      object_rotation, object_translation, n_frames)
            for hand, side in enumerate((surface.left_hand, surface.right_hand))
            if (frames := torch.nonzero(closest[:, hand] <= p.contact_release_m).reshape(-1)).numel()]
    if not near:
        return pose.detach(), LoopResult(0.0, 0.0, 0, {})

    def objective(ramp: float):
        contact, penetration = pose.new_zeros(()), pose.new_zeros(())
        for h in near:
            sd = h.signed_distance(ctx, pose)
            contact = contact + h.share * (h.vertex_indicator * sd.abs()).sum(-1).mean()
            penetration = penetration + h.share * losses.penetration(sd, h.cells)
        terms = {
            "contact": p.hand_contact_weight * contact,
            "penetration": p.hand_penetration_weight * penetration,
            "smooth": p.hand_smooth_weight * losses.smoothness(pose),
            "hold": p.hand_hold_weight * (hold * (pose - hand_pose).pow(2)).reshape(pose.shape[0], -1).sum(-1).mean(),
        }
        if limits is not None:
            terms["prior"] = p.hand_prior_weight * losses.range_of_motion(pose, lower, upper)
        return sum(terms.values()), terms

    result = minimise([pose], objective, p.hand_iterations, p.hand_lr, p.divergence_factor, anneal=p.lr_anneal,
                      divergence_floor=p.divergence_floor, eps=p.adam_eps, gradient_scale=hand_pose.shape[0])
    return pose.detach(), result


class _NearHand:
    """One hand in the frames where it is within the release distance of the object: its
    vertices skinned straight into the object's frame (the object is fixed in this step)."""

    def __init__(self, ctx: ClipContext, surface: SurfaceSample, side: np.ndarray, frames: torch.Tensor,
                 indicator: torch.Tensor, palm: np.ndarray, body_rotations: torch.Tensor, transl: torch.Tensor,
                 object_rotation: torch.Tensor, object_translation: torch.Tensor, n_frames: int):
        """``side`` (K,) bool: this hand's vertices of ``surface``; ``frames`` (A,) where it is near."""
        device, dtype = transl.device, transl.dtype
        self.frames = f = frames
        scale = None if ctx.object_scale is None else ctx.object_scale[f]
        skinner = SubsetSkinner(ctx.layer, surface.ids[side]).to(device)
        self.skinning = HandSkinning(skinner, ctx.betas, body_rotations[f], transl[f],
                                     object_pose=(object_rotation[f], object_translation[f], scale)).to(device)
        self.size = 1.0 if scale is None else scale[:, None]  # template-frame distances back to metres
        self.cells = torch.as_tensor(surface.weights[side], dtype=dtype, device=device)  # 1 on a full hand
        palm_side_ = torch.as_tensor(palm[side], dtype=dtype, device=device)
        self.vertex_indicator = indicator[f, None] * self.cells * palm_side_  # (A,K): c_i of this hand
        self.share = f.numel() / n_frames  # the object terms as means over the whole clip

    def signed_distance(self, ctx: ClipContext, pose: torch.Tensor) -> torch.Tensor:
        """(A,K) signed distance of this hand's vertices to the object at hand poses (T,30,3)."""
        return ctx.sdf.lookup(self.skinning(axis_angle_to_matrix(pose[self.frames]))) * self.size
