"""Step 1 of correction: full-body correction, every human and object pose free.

E = l_pene E_pene + l_cont E_cont + l_smooth E_smooth + l_rec E_rec + ground + foot skate
over the body-surface sample (supplementary, "Full-Body Correction"; reference settings:
Adam, 6D rotations, penetration and contact ramped in over the first iterations, hand
region weighted 4, ground penetration, foot-skate term where the captured foot was
planted). Hand poses stay as they are: the hand step, with its range-of-motion prior,
owns them.

Contact promotion over the whole body needs a choice the paper leaves open: summing
every vertex's distance would pull the whole body onto the object and squeeze it in.
Here E_cont closes gaps: per frame and per body part (left hand, right hand, the rest),
the part's closest distance to the object, kept at zero once it touches, in the frames
where the part touches at the input (closest distance within the touch distance: c_i = 1).
The ramp of c_i would pull every approaching hand onto the object in the frames before
it grasps (a hand 5 cm off has c_i = 0.6), moving it centimetres away from where it was;
the hand step keeps the paper's ramp for the fingers. The rest of the body keeps its
contacts: where it was within the touch distance, its closest distance may not grow past
its input value (the reference settings' contact consistency term). Both this and the penetration term leave
``contact_tolerance_m`` alone, the SDF grid's own error: without it, touching vertices
alternate between pulled in and pushed out, and the object slides along the hand.
Conforming the hand to the object is left to the hand step.

The object stays where it was captured unless ``object_free``: gaps are closed, and
penetrations mended, by moving the body. Free per frame and pulled by contact, the object
chased the noisy rigid hands frame by frame (the fixture's GRAB and CHAIRS objects, clean
in the source, gained jitter and moved by centimetres). With ``object_free`` its change is
a smooth curve over the clip (`pipeline.optim.parametrisation.ObjectPose`, control points
``object_knot_frames`` apart), so no per-frame chatter can arise, and the contact term
still leaves it alone (its pose is detached there unless ``contact_moves_object``); it
answers penetration, contact keeping and the ground. On the fixture build a free object
moved off the clean truth where contact keeping held it against the body it had sunk into
(BEHAVE's large box, 12.9 -> 15.3 mm mean vertex error), while the body alone mended
penetration as far as the contacts allow; hence the default.

Only (frame, vertex) pairs that are within the release distance plus ``CANDIDATE_MARGIN``
of the object at the input enter the object terms, and only vertices near the ground the
ground term: the rest are too far to touch anything within the few centimetres the
reconstruction term lets a pose move. Only the vertices in some pair are skinned.
"""

from __future__ import annotations

import torch

from pipeline.body.skinning import FixedShapeSkinning, SubsetSkinner
from pipeline.optim import losses
from pipeline.optim.loop import LoopResult, minimise
from pipeline.optim.parametrisation import BodyPose, ObjectPose
from pipeline.optim.runtime import ClipContext
from pipeline.quality.distances import object_frame, posed_object_points
from pipeline.quality.surface import SurfaceSample
from schemas.optim import CorrectParams

FOOT_JOINTS = (7, 8, 10, 11)
CANDIDATE_MARGIN = 0.05  # m beyond the release distance
GROUND_MARGIN = 0.05  # m: vertices lower than this at the input may reach the ground


class _Gaps:
    """E_cont of the pairs: sum over frames and parts of c * max(closest sd - allowance, 0) / frames.

    Built once from which pair (P) lies in which frame and part (3, P bool) so that each
    iteration only gathers: boolean indexing inside the loop costs a nonzero() per call
    and a full-size zero fill per backward.
    """

    def __init__(self, pair_frame: torch.Tensor, pair_part: torch.Tensor, indicator: torch.Tensor,
                 allowance: torch.Tensor, n_frames: int):
        self.parts = []
        for k in range(pair_part.shape[0]):
            members = torch.nonzero(pair_part[k]).reshape(-1)
            frames = pair_frame[members]
            reached = torch.unique(frames)
            if members.numel():
                self.parts.append((members, frames, reached, indicator[reached, k], allowance[reached, k]))
        self.n_frames = n_frames

    def __call__(self, sd: torch.Tensor) -> torch.Tensor:
        """sd (P,) of the pairs -> the term (scalar)."""
        total = sd.new_zeros(())
        for members, frames, reached, indicator, allowance in self.parts:
            closest = torch.full((self.n_frames,), float("inf"), dtype=sd.dtype, device=sd.device)
            closest = closest.scatter_reduce(0, frames, sd.index_select(0, members), reduce="amin")
            gap = (closest.index_select(0, reached) - allowance).clamp_min(0.0)
            total = total + (indicator * gap).sum()
        return total / self.n_frames


def _part_closest(sd: torch.Tensor, parts: torch.Tensor) -> torch.Tensor:
    """Closest signed distance (T,3) of each part (3,K bool) over sd (T,K)."""
    far = torch.full_like(sd, float("inf"))
    return torch.stack([torch.where(m, sd, far).amin(dim=1) for m in parts], dim=1)


def _parts(surface: SurfaceSample, device) -> torch.Tensor:
    return torch.stack([torch.as_tensor(m, device=device) for m in (surface.left_hand, surface.right_hand,
                                                                   ~surface.hands)])


def full_body_correction(ctx: ClipContext, surface: SurfaceSample, params: CorrectParams,
                         all_hands: SurfaceSample | None = None) -> tuple[BodyPose, ObjectPose, LoopResult]:
    """Optimise the body and the object poses of the clip in ``ctx`` over ``surface``'s vertices.

    ``all_hands``: a sample of every hand vertex, when ``surface`` holds only some: a sample's
    closest vertex sits off the true contact by a sampling offset, which becomes part of the
    hands' gap allowance (the hands are rigid in this step, so the offset stays).
    """
    p = params
    device, dtype = ctx.device, torch.float32
    transl, obj_t = ctx.tensors["body/transl"], ctx.tensors["object/translation"]
    body = BodyPose(ctx.rotations, transl).to(device)
    obj = ObjectPose(ctx.object_rotation, obj_t, p.object_knot_frames).to(device)
    verts, sd = ctx.posed(surface)  # (T,K,3), (T,K)
    with torch.no_grad():
        near = sd < p.contact_release_m + CANDIDATE_MARGIN
        low = verts[..., 1] < GROUND_MARGIN
        keep = (near | low).any(dim=0)
    part = surface.subset(keep.cpu().numpy())
    skinning = FixedShapeSkinning(SubsetSkinner(ctx.layer, part.ids).to(device), ctx.betas).to(device)
    sd, near, low = sd[:, keep], near[:, keep], low[:, keep]
    weights = torch.as_tensor(part.weights, dtype=dtype, device=device)
    hands = torch.as_tensor(part.hands, device=device)
    region = torch.where(hands, torch.full_like(weights, p.hand_region_weight), torch.ones_like(weights)) * weights
    parts = _parts(part, device)
    part_weight = torch.tensor([p.hand_region_weight, p.hand_region_weight, 1.0], dtype=dtype, device=device)
    with torch.no_grad():
        closest = _part_closest(sd, parts)  # (T,3)
        offset = torch.zeros_like(closest)
        if all_hands is not None:
            offset = (closest - _part_closest(ctx.posed(all_hands)[1], _parts(all_hands, device))).clamp_min(0.0)
            offset[:, 2] = 0.0
        indicator = ((closest - offset) <= p.contact_touch_m).to(dtype) * part_weight  # c_i = 1 frames
        allowance = p.contact_tolerance_m + offset  # how far a part may stay off the object
        allowance[:, 2] = closest[:, 2].clamp_min(p.contact_tolerance_m)
        pair_index = torch.nonzero(near.reshape(-1)).reshape(-1)  # flat (frame, vertex) of each pair
        pair_frame, pair_vertex = pair_index // near.shape[1], pair_index % near.shape[1]
        pair_region = region[pair_vertex]
        # contact keeping: a (frame, vertex) pair off the hands touching at the input may not
        # leave the touch band (beyond touch - tolerance: its input distance) while a
        # penetration is mended; the hands' contacts are the gap term's and the hand step's
        pair_sd = sd.reshape(-1).index_select(0, pair_index)
        touching = (pair_sd < p.contact_touch_m) & ~hands[pair_vertex]
        keep_index = torch.nonzero(touching).reshape(-1)
        keep_bound = pair_sd[keep_index].clamp_min(p.contact_touch_m - p.contact_tolerance_m)
        keep_region = pair_region[keep_index]
        gaps = _Gaps(pair_frame, parts[:, pair_vertex], indicator, allowance, ctx.n_frames)
        low_index = torch.nonzero(low.reshape(-1)).reshape(-1)
        low_weight = weights[low_index % low.shape[1]]
        _, joints = skinning(ctx.rotations, transl)
        feet = joints[:, list(FOOT_JOINTS)]
        step = torch.linalg.vector_norm((feet[1:] - feet[:-1])[..., [0, 2]], dim=-1)
        planted = (step < p.foot_skate_step_m).to(dtype)
        target_body, target_transl = body.rot6d.detach().clone(), transl.detach().clone()
        target_obj, target_obj_t = obj.rot6d.detach().clone(), obj_t.detach().clone()
    n_frames = ctx.n_frames
    squared = p.reconstruction_norm == "squared"

    obj_s = ctx.object_scale  # (T,) the object's size over its template, or None
    pair_scale = None if obj_s is None else obj_s.index_select(0, pair_frame)

    def pair_pose(obj_r: torch.Tensor, obj_t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The object's pose (P,3,3), (P,3) at each pair's frame."""
        return obj_r.index_select(0, pair_frame), obj_t.index_select(0, pair_frame)

    def pair_distances(verts: torch.Tensor, pose: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        # only the pairs' points are taken into the object's frame, one rotation per pair
        points = verts.reshape(-1, 3).index_select(0, pair_index)[:, None]
        local = object_frame(points, *pose, pair_scale)[:, 0]
        return ctx.sdf.lookup(local) if pair_scale is None else ctx.sdf.lookup(local) * pair_scale

    def object_terms():
        """The object's pose and its own terms (ground, smoothness, reconstruction)."""
        obj_r, obj_t = obj.rotation(), obj.translation
        ground = losses.below_ground(posed_object_points(ctx.object_points, obj_r, obj_t, obj_s)[..., 1])
        smooth = sum(losses.smoothness(x, p.object_smooth_velocity_weight, p.object_smooth_acceleration_weight)
                     for x in (obj.rot6d, obj_t))
        rec = losses.reconstruction(obj.rot6d, target_obj, squared) + losses.reconstruction(obj_t, target_obj_t, squared)
        return obj_r, obj_t, ground, smooth, rec

    fixed_object = fixed_pose = None
    if not p.object_free:  # the object's pose and terms are constants: computed once, no gradient
        with torch.no_grad():
            fixed_object = object_terms()
            fixed_pose = pair_pose(*fixed_object[:2])

    def objective(ramp: float):
        verts, joints = skinning(body.rotations(), body.transl)
        obj_r, obj_t, obj_ground, obj_smooth, obj_rec = fixed_object or object_terms()
        pose = fixed_pose or pair_pose(obj_r, obj_t)
        sd = pair_distances(verts, pose)
        # contact moves the body: the object is a fixed target in it (see the module docstring)
        same = fixed_object is not None or p.contact_moves_object
        sd_contact = sd if same else pair_distances(verts, tuple(x.detach() for x in pose))
        heights = verts[..., 1].reshape(-1).index_select(0, low_index)
        terms = {
            "penetration": ramp * p.body_penetration_weight
            * (pair_region * (-sd - p.contact_tolerance_m).clamp_min(0.0)).sum() / n_frames,
            "contact": ramp * p.body_contact_weight * gaps(sd_contact),
            "contact_keep": ramp * p.contact_keep_weight
            * (keep_region * (sd.index_select(0, keep_index) - keep_bound).clamp_min(0.0)).sum() / n_frames,
            "ground": p.ground_weight * ((low_weight * (-heights).clamp_min(0.0)).sum() / n_frames + obj_ground),
            "foot_skate": p.foot_skate_weight * losses.foot_skate(joints[:, list(FOOT_JOINTS)], planted),
            "smooth": sum(losses.smoothness(x, p.smooth_velocity_weight, p.smooth_acceleration_weight)
                          for x in (body.rot6d, body.transl)) + obj_smooth,
            "reconstruction": p.human_reconstruction_weight * (
                losses.reconstruction(body.rot6d, target_body, squared)
                + losses.reconstruction(body.transl, target_transl, squared))
            + p.object_reconstruction_weight * obj_rec,
        }
        return sum(terms.values()), terms

    free = [*body.parameters(), *obj.parameters()] if p.object_free else list(body.parameters())
    result = minimise(free, objective, p.body_iterations, p.body_lr,
                      p.divergence_factor, p.body_ramp_iterations, p.lr_anneal, p.divergence_floor,
                      p.adam_eps, n_frames)
    return body, obj, result
