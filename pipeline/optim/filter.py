"""`filter_clip`: the paper's interaction filtering, as a reason string or None.

Augmented clips are dropped for an unreasonable displacement, significant human-object
penetration, self-penetration, or a failed alignment (diverged, high final alignment
error, jitter grown well past the parent's). Captured clips are judged, when
``FilterParams.captured`` asks for it, on what needs no parent: their penetration and a
failed (diverged) correction. Every reason names the figure, its value and the bound.
"""

from __future__ import annotations

import math

import numpy as np

from schemas.optim import FilterParams


def filter_clip(frames: dict[str, np.ndarray], report: dict, params: FilterParams | None = None) -> str | None:
    """Why the clip must go (a reason naming the figure), or None to keep it.

    ``report``: from `augment_clip` (``origin`` augmented) or `correct_clip` (``after_*``
    figures).
    """
    params = params or FilterParams()
    bad = [k for k, v in frames.items() if not np.isfinite(np.asarray(v)).all()]
    if bad:
        return f"non-finite values in {', '.join(sorted(bad))}"
    if report.get("origin") == "augmented":
        return _augmented(report, params)
    if not params.captured:
        return None
    if report.get("status") == "diverged":
        return f"failed correction: {report.get('diverged', '')}"
    pen = report.get("after_penetration_m", report.get("penetration_m"))
    if pen is not None and pen > params.max_penetration_m:
        return f"significant human-object penetration: penetration_m={pen:.4f} > {params.max_penetration_m:g}"
    return None


AUGMENT_FIGURES = ("offset_m", "object_min_height_m", "penetration_m", "parent_penetration_m", "self_penetration_m",
                   "parent_self_penetration_m", "align_error", "jitter_joints", "parent_jitter_joints")


def _augmented(r: dict, p: FilterParams) -> str | None:
    if r.get("status") == "diverged":
        return f"failed alignment: diverged ({r.get('diverged', '')})"
    if r.get("status") == "no_contact":
        return "no contact to keep: the parent never comes near the object"
    missing = [k for k in AUGMENT_FIGURES if k not in r]
    if missing:
        raise KeyError(f"filter_clip: augmentation report lacks {missing} (expected augment_clip's report)")
    undefined = [k for k in AUGMENT_FIGURES if not math.isfinite(float(r[k]))]
    if undefined:
        return f"failed alignment: {', '.join(undefined)} not finite"
    checks = [
        (r["offset_m"] > p.max_displacement_m,
         f"unreasonable displacement: offset_m={r['offset_m']:.4f} > {p.max_displacement_m:g}"),
        (r["object_min_height_m"] < -p.max_object_ground_penetration_m,
         f"unreasonable displacement: object_min_height_m={r['object_min_height_m']:.4f} < "
         f"-{p.max_object_ground_penetration_m:g} (object below the ground)"),
        (r["penetration_m"] > p.max_penetration_m,
         f"significant human-object penetration: penetration_m={r['penetration_m']:.4f} > {p.max_penetration_m:g}"),
        (r["penetration_m"] - r["parent_penetration_m"] > p.max_penetration_increase_m,
         f"significant human-object penetration: penetration_m={r['penetration_m']:.4f} exceeds the parent's "
         f"{r['parent_penetration_m']:.4f} by more than {p.max_penetration_increase_m:g}"),
        (r["self_penetration_m"] - r["parent_self_penetration_m"] > p.max_self_penetration_increase_m,
         f"self-penetration: self_penetration_m={r['self_penetration_m']:.4f} exceeds the parent's "
         f"{r['parent_self_penetration_m']:.4f} by more than {p.max_self_penetration_increase_m:g}"),
        (r["align_error"] > p.max_align_error,
         f"failed alignment: align_error={r['align_error']:.4f} > {p.max_align_error:g}"),
        (r["jitter_joints"] > p.max_jitter_ratio * r["parent_jitter_joints"] + p.jitter_floor,
         f"failed alignment: jitter_joints={r['jitter_joints']:.3f} m/s^2 > {p.max_jitter_ratio:g} x the parent's "
         f"{r['parent_jitter_joints']:.3f} + {p.jitter_floor:g}"),
    ]
    for failed, reason in checks:
        if failed:
            return reason
    return None
