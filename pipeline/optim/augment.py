"""`augment_clip`: InterAct-X interaction augmentation of one clip (contact invariance).

1. The whole object trajectory moves by one random offset (seeded; objects that rest on
   the ground in some frame move horizontally only, so they neither float nor sink).
2. The human is re-aligned to the displaced object: E_aug = E_align + E_reg + E_smooth
   over the body pose (global orient, 21 body joints, root translation; the hand poses,
   and so the grasps, stay), 300 Adam iterations by default.
   E_align = sum_i sum_jk (D_hat_jk - D_jk)^2 / (D_hat_jk + eps)^2 keeps the distances
   D_jk between human vertices j and object surface points k as they were before the
   displacement. The 1/(D_hat + eps)^2 weighting makes far pairs count for little; they
   are left out: per frame, the vertices within ``align_radius_m`` of the object, each
   with its ``align_neighbours`` nearest object points (enough distances to pin the
   vertex's place relative to the object).
   E_reg = beta sum m ||h - h*|| + (1/beta) sum ||h - h*|| per joint, m = 1 on joints
   not in contact: those owning no vertex within ``contact_m`` of the object, nor a
   descendant within ``contact_chain`` levels that does (the limb has to follow). Adam
   steps every variable at about the learning rate whatever its gradient, so E_reg alone
   cannot make the limb rather than the root follow the object: the non-contact joints
   (and the root) also step at ``non_contact_step_scale`` of the rate.
3. The report carries what `pipeline.optim.filter.filter_clip` judges: the offset, the
   displaced object's lowest point, penetration, self-penetration and jitter of the
   augmented clip and of its parent, the final alignment error; and how well contacts were
   kept (the change of the distance to the object of the parent's contact vertices). Its
   figures are taken on `pipeline.quality.surface.quality_surface`, the vertices the
   correction's figures are taken on, whatever sample E_align uses.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from pipeline.body.skinning import FixedShapeSkinning, SubsetSkinner
from pipeline.optim import losses
from pipeline.optim.loop import minimise
from pipeline.optim.offsets import draw_offset
from pipeline.optim.parametrisation import BODY_JOINTS, BodyPose
from pipeline.optim.runtime import ClipContext, prepare
from pipeline.quality.clip import clip_quality
from pipeline.quality.distances import posed_object_points
from pipeline.quality.posed import pose_frames
from pipeline.quality.surface import layer_surface, quality_surface
from schemas.optim import AugmentParams

CHUNK_FRAMES = 16  # frames per block of the vertex-to-object-point distance search


def alignment_pairs(vertices: torch.Tensor, signed_distance: torch.Tensor, object_points: torch.Tensor,
                    radius: float, neighbours: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The pairs of E_align from the parent clip.

    vertices (T,K,3), their signed distances (T,K), posed object points (T,P,3). Returns the
    vertices taking part (J,) (index into K), the object point indices (T,J,n) and the
    reference distances D_hat (T,J,n), inf where the vertex is farther than ``radius``.
    """
    near = signed_distance < radius
    chosen = torch.nonzero(near.any(dim=0)).reshape(-1)
    n = min(neighbours, object_points.shape[1])
    idx = torch.empty(vertices.shape[0], chosen.numel(), n, dtype=torch.long, device=vertices.device)
    ref = torch.empty(vertices.shape[0], chosen.numel(), n, dtype=vertices.dtype, device=vertices.device)
    for a in range(0, vertices.shape[0], CHUNK_FRAMES):
        d = torch.cdist(vertices[a:a + CHUNK_FRAMES, chosen], object_points[a:a + CHUNK_FRAMES])
        ref[a:a + CHUNK_FRAMES], idx[a:a + CHUNK_FRAMES] = d.topk(n, dim=-1, largest=False)
    ref = torch.where(near[:, chosen, None], ref, torch.full_like(ref, float("inf")))
    return chosen, idx, ref


def contact_joints(dominant: torch.Tensor, signed_distance: torch.Tensor, parents: list[int], contact_m: float,
                   chain: int) -> torch.Tensor:
    """(22,) bool: body joints in contact (mask m = 0 of E_reg).

    dominant (K,) each vertex's dominant skinning joint, hand joints already mapped to their
    wrist; signed_distance (T,K). A joint is in contact when one of its vertices comes
    within ``contact_m`` of the object, and so are its ``chain`` nearest ancestors.
    """
    touching = (signed_distance < contact_m).any(dim=0)
    free = torch.zeros(BODY_JOINTS, dtype=torch.bool, device=dominant.device)
    for j in torch.unique(dominant[touching]).tolist():
        for _ in range(chain + 1):
            if j < 0:
                break
            free[j] = True
            j = parents[j]
    return free


def _dominant_body_joint(layer, ids: np.ndarray, parents: list[int]) -> torch.Tensor:
    dominant = layer.lbs_weights[torch.as_tensor(ids)].argmax(dim=1).tolist()
    out = []
    for j in dominant:
        while j >= BODY_JOINTS:  # a hand (or face) joint: walk up to its body joint
            j = parents[j]
        out.append(j)
    return torch.tensor(out, device=layer.lbs_weights.device)


def augment_clip(frames: dict[str, np.ndarray], betas: np.ndarray, layer, object_assets: dict,
                 params: AugmentParams | None = None, seed: int = 0) -> tuple[dict[str, np.ndarray], dict]:
    """A new clip from ``frames`` (the contract arrays of its parent) and a report of figures.

    Same inputs as `pipeline.optim.correct.correct_clip`. When the alignment diverges
    (status diverged), or the parent never comes within ``align_radius_m`` of the object
    (status no_contact), the frames returned are the parent's with the displaced object, for
    the filter to reject; they never hold NaN.
    """
    params = params or AugmentParams()
    started = time.perf_counter()
    ctx = prepare(frames, betas, layer, object_assets, params.device, params.threads)
    surface = layer_surface(layer, params.surface_vertices, params.hand_vertices)
    parent_objects = posed_object_points(ctx.object_points, ctx.object_rotation, ctx.tensors["object/translation"],
                                         ctx.object_scale)
    offset = draw_offset(float(parent_objects[..., 1].min()), params, seed)
    shift = torch.as_tensor(offset, dtype=torch.float32, device=ctx.device)
    moved = {k: np.array(v, dtype=np.float32, copy=True) for k, v in pose_frames(frames).items()}
    moved["object/translation"] = (moved["object/translation"] + offset).astype(np.float32)
    report = {"origin": "augmented", "status": "augmented", "diverged": "", "seed": seed, "device": str(ctx.device),
              "offset_m": float(np.linalg.norm(offset)), "offset_x_m": float(offset[0]),
              "offset_y_m": float(offset[1]), "offset_z_m": float(offset[2]),
              "object_min_height_m": float(parent_objects[..., 1].min() + shift[1])}
    if ctx.closest_distance(surface) > params.align_radius_m:
        report["status"] = "no_contact"  # nothing to keep invariant: the filter drops it
        out = moved
    else:
        out, step = _align(ctx, surface, parent_objects, shift, params)
        report.update(step)
        if report["diverged"]:
            report["status"] = "diverged"
            out = moved
        else:
            out = {**moved, **out}
    # figures on the quality sample, as correct_clip's: the table's rows compare like with like
    parent_q = clip_quality(frames, betas, layer, object_assets)
    q = clip_quality(out, betas, layer, object_assets)
    report.update({f"parent_{k}": v for k, v in parent_q.items()})
    report.update(q)
    report.update(_kept_contacts(frames, out, betas, layer, object_assets, quality_surface(layer), params))
    report["seconds"] = time.perf_counter() - started
    return out, report


def _align(ctx: ClipContext, surface, parent_objects: torch.Tensor, shift: torch.Tensor,
           params: AugmentParams) -> tuple[dict[str, np.ndarray], dict]:
    p = params
    verts0, sd0 = ctx.posed(surface)
    chosen, idx, ref = alignment_pairs(verts0, sd0, parent_objects, p.align_radius_m, p.align_neighbours)
    parents = [int(x) for x in ctx.layer.parents.tolist()]
    dominant = _dominant_body_joint(ctx.layer, surface.ids, parents)
    free = contact_joints(dominant, sd0, parents, p.contact_m, p.contact_chain)
    free = torch.cat([free, free[:1]])  # the root translation goes with the pelvis
    ids = surface.ids[chosen.cpu().numpy()]
    skinning = FixedShapeSkinning(SubsetSkinner(ctx.layer, ids).to(ctx.device), ctx.betas).to(ctx.device)
    slow = torch.where(free[:BODY_JOINTS], 1.0, p.non_contact_step_scale)
    body = BodyPose(ctx.rotations, ctx.tensors["body/transl"], slow,
                    1.0 if bool(free[BODY_JOINTS]) else p.non_contact_step_scale).to(ctx.device)
    target6d, target_t = body.rot6d.detach().clone(), body.transl.detach().clone()
    n_frames = ctx.n_frames
    frame_index = torch.arange(n_frames, device=ctx.device)[:, None, None]
    # only the pairs that exist (vertex within the radius in that frame) are computed: about
    # half of the (T,J,n) grid on the fixture clips
    valid = torch.isfinite(ref)
    pair_frame, pair_vertex, _ = torch.nonzero(valid, as_tuple=True)
    pair_point = pair_frame * chosen.numel() + pair_vertex  # (P,) into the skinned (T*J,3) points
    targets = (parent_objects + shift)[frame_index, idx][valid]  # (P,3) displaced object points
    pair_ref = ref[valid]  # (P,)

    def pair_distances(verts: torch.Tensor) -> torch.Tensor:
        return torch.linalg.vector_norm(verts.reshape(-1, 3).index_select(0, pair_point) - targets, dim=-1)

    def pose_vector(rot6d: torch.Tensor, transl: torch.Tensor) -> torch.Tensor:
        return torch.cat([rot6d, torch.nn.functional.pad(transl, (0, 3))[:, None]], dim=1)  # (T,23,6)

    def objective(ramp: float):
        verts, _ = skinning(body.rotations(), body.transl)
        d = pair_distances(verts)
        terms = {  # E_align over the pairs as one row (their sum), / frames: the per-frame mean
            "align": p.align_weight * losses.alignment(d[None], pair_ref[None], p.align_eps_m) / n_frames,
            "reg": p.reg_weight * losses.regularisation(pose_vector(body.rot6d, body.transl),
                                                        pose_vector(target6d, target_t), free, p.reg_beta),
            "smooth": losses.smoothness(body.rot6d, p.smooth_velocity_weight, p.smooth_acceleration_weight)
            + losses.smoothness(body.transl, p.smooth_velocity_weight, p.smooth_acceleration_weight),
        }
        return sum(terms.values()), terms

    result = minimise(list(body.parameters()), objective, p.iterations, p.lr, p.divergence_factor,
                      anneal=p.lr_anneal, divergence_floor=p.divergence_floor, gradient_scale=n_frames)
    with torch.no_grad():
        verts, _ = skinning(body.rotations(), body.transl)
        relative = (pair_distances(verts) - pair_ref).abs() / (pair_ref + p.align_eps_m)
    step = {"align_loss_start": result.start, "align_loss_end": result.final, "align_iterations": result.iterations,
            "align_error": float(relative.mean()) if relative.numel() else 0.0,
            "align_pairs": int(relative.numel()), "contact_joints": int(free[:BODY_JOINTS].sum()),
            "diverged": result.diverged or ""}
    if result.diverged:
        return {}, step
    out = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in body.arrays().items()}
    if not all(np.isfinite(v).all() for v in out.values()):
        step["diverged"] = "non-finite output"
        return {}, step
    return out, step


def _kept_contacts(parent: dict[str, np.ndarray], child: dict[str, np.ndarray], betas: np.ndarray, layer,
                   object_assets: dict, surface, params: AugmentParams) -> dict[str, float]:
    """How far the parent's contact vertices (closer than ``contact_m``) moved off or into
    the object (mean, 95th percentile, max over their frames), and how far the body moved
    (mean vertex displacement)."""
    a = prepare(parent, betas, layer, object_assets)
    b = prepare(child, betas, layer, object_assets)
    verts_a, sd_a = a.posed(surface)
    verts_b, sd_b = b.posed(surface)
    contact = sd_a < params.contact_m
    change = (sd_b - sd_a).abs()[contact]
    some = change.numel() > 0
    return {"contact_vertices": int(contact.sum()),
            "contact_distance_change_m": float(change.mean()) if some else 0.0,
            "contact_distance_change_p95_m": float(torch.quantile(change, 0.95)) if some else 0.0,
            "contact_distance_change_max_m": float(change.max()) if some else 0.0,
            "body_change_m": float(torch.linalg.vector_norm(verts_b - verts_a, dim=-1).mean())}
