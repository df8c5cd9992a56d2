"""`correct_clip`: the paper's interaction correction of one clip, full-body then hands.

Clips where the body never comes within the contact release distance of the object are
passed through untouched. A step that diverges (NaN, or loss growing past
``divergence_factor`` times its start) leaves the whole clip as it came in, and the report
says which step and with what figure; no NaN is ever returned. The returned frames hold
the seven pose arrays of the contract (float32); anything derived from them (markers,
features) must be recomputed.
"""

from __future__ import annotations

import time

import numpy as np

from pipeline.geometry.rotations import matrix_to_axis_angle
from pipeline.optim.full_body import full_body_correction
from pipeline.optim.hand_limits import HandLimits, load_hand_limits
from pipeline.optim.hands import hand_correction, hand_surface
from pipeline.optim.runtime import ClipContext, prepare
from pipeline.quality.clip import clip_quality
from pipeline.quality.posed import pose_frames
from pipeline.quality.surface import hand_joint_ids, layer_surface, quality_surface
from schemas.optim import CorrectParams

OBJECT_KEYS = ("object/rotation", "object/translation")
JITTER_RATIO, JITTER_FLOOR = 1.1, 0.05  # object jitter may grow to ratio x its input + floor (m/s^2)


def worse_figures(before: dict[str, float], after: dict[str, float],
                  figures: tuple[str, ...] = ("penetration_m", "contact_ratio", "jitter_object")) -> list[str]:
    """Which of ``figures`` (`clip_quality` names) ``after`` makes worse than ``before``:
    penetration raised, contact ratio lowered, object jitter past ratio x input + floor;
    each as ``"name before -> after"``."""
    worse = {
        "penetration_m": after["penetration_m"] > before["penetration_m"],
        "contact_ratio": after["contact_ratio"] < before["contact_ratio"],
        "jitter_object": after["jitter_object"] > JITTER_RATIO * before["jitter_object"] + JITTER_FLOOR,
    }
    unknown = set(figures) - set(worse)
    if unknown:
        raise ValueError(f"worse_figures: unknown figures {sorted(unknown)}, expected among {sorted(worse)}")
    return [f"{name} {before[name]:.4g} -> {after[name]:.4g}" for name in figures if worse[name]]


def _copy(frames: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: np.array(v, dtype=np.float32, copy=True) for k, v in pose_frames(frames).items()}


def _prefixed(figures: dict[str, float], prefix: str) -> dict[str, float]:
    return {f"{prefix}{k}": v for k, v in figures.items()}


def correct_clip(frames: dict[str, np.ndarray], betas: np.ndarray, layer, object_assets: dict,
                 params: CorrectParams | None = None,
                 hand_limits: HandLimits | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """Corrected pose arrays of one clip and a report of figures.

    frames: the contract arrays of one clip (y-up, metres, 30 fps); betas (B,); layer: its
    smplx layer (`pipeline.body.models.body_layer`, SMPL-H or SMPL-X); object_assets: the
    object's assets (``sdf_*``, ``sample_points``); hand_limits: the hand step's
    range-of-motion prior (default: the file ``params.hand_limits``; neither: no prior).
    Report keys: ``status`` (corrected | no_contact | diverged | kept), ``diverged`` (the
    failing step and figure, or ""), ``kept`` (the figures the correction would have made
    worse, where ``params.keep_if_worse`` kept the clip as captured, or ""), quality figures before and after (``before_*``, ``after_*``,
    see `clip_quality`), the loss at the start and end of each step, ``hand_prior`` (where
    the limits came from, or "none"), ``device`` and ``seconds``.
    """
    params = params or CorrectParams()
    started = time.perf_counter()
    if hand_limits is None and params.hand_limits is not None:
        hand_limits = load_hand_limits(params.hand_limits)
    ctx = prepare(frames, betas, layer, object_assets, params.device, params.threads)
    surface = quality_surface(layer)
    before = clip_quality(frames, betas, layer, object_assets)
    report: dict = {"status": "corrected", "diverged": "", "kept": "", "device": str(ctx.device),
                    "hand_prior": hand_limits.source if hand_limits is not None else "none",
                    **_prefixed(before, "before_")}
    if ctx.closest_distance(surface) > params.contact_release_m:
        report.update(status="no_contact", seconds=time.perf_counter() - started, **_prefixed(before, "after_"))
        return _copy(frames), report
    out, step_report, failure = _optimise(ctx, layer, params, hand_limits)
    report.update(step_report)
    if failure:
        report.update(status="diverged", diverged=failure, seconds=time.perf_counter() - started,
                      **_prefixed(before, "after_"))
        return _copy(frames), report
    after = clip_quality(out, betas, layer, object_assets)
    worse = worse_figures(before, after, tuple(params.keep_if_worse))
    if worse:
        report.update(status="kept", kept="; ".join(worse), seconds=time.perf_counter() - started,
                      **_prefixed(before, "after_"))
        return _copy(frames), report
    report.update(seconds=time.perf_counter() - started, **_prefixed(after, "after_"))
    return out, report


def _optimise(ctx: ClipContext, layer, params: CorrectParams,
              limits: HandLimits | None) -> tuple[dict[str, np.ndarray], dict, str]:
    """Both steps on a prepared clip: (frames, step figures, failure or "")."""
    report = {}
    started = time.perf_counter()
    body_surface = layer_surface(layer, params.surface_vertices, params.body_hand_vertices)
    all_hands = hand_surface(layer) if params.body_hand_vertices is not None else None
    body, obj, result = full_body_correction(ctx, body_surface, params, all_hands)
    report.update(body_loss_start=result.start, body_loss_end=result.final, body_iterations=result.iterations,
                  body_seconds=time.perf_counter() - started)
    if result.diverged:
        return {}, report, f"full-body step: {result.diverged}"
    rotations = body.rotations().detach()
    transl = body.transl.detach()
    obj_r, obj_t = obj.rotation().detach(), obj.translation.detach()
    left, right = hand_joint_ids(rotations.shape[1])
    hand_pose = matrix_to_axis_angle(rotations[:, left + right])
    started = time.perf_counter()
    new_hands, result = hand_correction(ctx, hand_pose, rotations, transl, obj_r, obj_t,
                                        hand_surface(layer), limits, params)
    report.update(hand_loss_start=result.start, hand_loss_end=result.final, hand_iterations=result.iterations,
                  hand_seconds=time.perf_counter() - started)
    if result.diverged:
        return {}, report, f"hand step: {result.diverged}"
    # a kept object keeps its captured arrays bit for bit (not round-tripped through 6D)
    moved_object = obj.arrays() if params.object_free else {k: ctx.tensors[k] for k in OBJECT_KEYS}
    arrays = {**body.arrays(), **moved_object, "body/left_hand_pose": new_hands[:, :15],
              "body/right_hand_pose": new_hands[:, 15:]}
    out = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in arrays.items()}
    if not all(np.isfinite(v).all() for v in out.values()):
        return {}, report, "non-finite output"
    return out, report, ""
