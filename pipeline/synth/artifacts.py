"""Known, recorded capture artifacts injected into clean SYNTHETIC clips.

The real sources carry typical defects: objects floating off the hands (OMOMO), objects
sunk into the body (BEHAVE, CHAIRS), high-frequency jitter of the fitted poses, and
flattened or missing hand poses (BEHAVE, OMOMO). `inject_artifacts` adds them to a clean
`SynthClip` with magnitudes it records in ``clip.artifacts``, so that the correction stage
can be scored against the clean clip, which is left untouched.

An artifact spec is a dict (see ``ARTIFACT_PROFILES``):

- ``gap_m``: the object moves this far away from the body where they touch (floating);
- ``penetration_m``: ... this far into the body where they touch (keep it under half the
  thickness of the touched part, e.g. 2 cm for a 4 cm seat, or a signed distance will
  measure it from the far side);
- ``jitter``: ``{"pose_std_rad": s, "transl_std_m": s, "object_transl_std_m": s}``,
  white Gaussian noise on every joint's axis-angle component / the translations;
- ``hands``: ``"flat"`` (hand poses set to the flat hand) or ``"missing"`` (the source
  has no hand pose; stored as the flat hand too).

Gap and penetration need to know where and in which direction the body touches the
object, which a `SynthClip` does not carry: pass the clip's `SynthScene` as ``contacts``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.synth.clip import SynthClip
from pipeline.synth.motion_rig import rotvec_to_mat

RAMP_S = 0.2  # gaps and penetrations fade in and out over this long at each contact's ends

# Default artifacts per source, after the defects each source is known for.
ARTIFACT_PROFILES: dict[str, dict] = {
    "grab": {"jitter": {"pose_std_rad": 0.002, "transl_std_m": 0.0005}},
    "behave": {"jitter": {"pose_std_rad": 0.02, "transl_std_m": 0.005, "object_transl_std_m": 0.005},
               "hands": "flat", "penetration_m": 0.015},
    "intercap": {"jitter": {"pose_std_rad": 0.015, "transl_std_m": 0.004, "object_transl_std_m": 0.004},
                 "gap_m": 0.02},
    "chairs": {"jitter": {"pose_std_rad": 0.01, "transl_std_m": 0.003}, "penetration_m": 0.015},
    "hodome": {"jitter": {"pose_std_rad": 0.008, "transl_std_m": 0.002}, "gap_m": 0.015},
    "omomo": {"hands": "missing", "gap_m": 0.03},
    "imhd": {"jitter": {"pose_std_rad": 0.005, "transl_std_m": 0.002}, "penetration_m": 0.01},
}
SPEC_KEYS = ("gap_m", "penetration_m", "jitter", "hands")
JITTER_KEYS = ("pose_std_rad", "transl_std_m", "object_transl_std_m")


def contact_weight(contact: np.ndarray, fps: float, ramp_s: float = RAMP_S) -> np.ndarray:
    """Weight (T,) in [0, 1]: 1 inside each run of ``contact`` (T,) bool, easing from 0 at
    the run's ends over ``ramp_s`` seconds (shorter runs never reach 1)."""
    w = np.zeros(contact.shape[0])
    edges = np.flatnonzero(np.diff(np.r_[0, contact.astype(int), 0]))
    ramp = max(ramp_s * fps, 1.0)
    for a, b in zip(edges[::2], edges[1::2], strict=True):  # run [a, b)
        k = np.arange(a, b)
        u = np.minimum(k - a + 1, b - k) / ramp
        u = np.clip(u, 0.0, 1.0)
        w[a:b] = u * u * (3 - 2 * u)
    return w


def _offset_object(clip: SynthClip, contacts, distance: float) -> tuple[np.ndarray, int]:
    """Object translations (T,3) moved by ``distance`` along the body-to-object direction
    at the contacts (negative: towards the body), and the number of frames moved."""
    normal = np.asarray(contacts.contact_normal, float)
    touching = np.linalg.norm(normal, axis=1) > 0.5
    w = contact_weight(touching, clip.fps)
    world = np.einsum("tij,tj->ti", rotvec_to_mat(clip.object_rotation), normal)
    return clip.object_translation + (distance * w)[:, None] * world, int(touching.sum())


def inject_artifacts(clip: SynthClip, spec: dict, seed: int, contacts=None) -> SynthClip:
    """``clip`` with the artifacts of ``spec`` added and recorded in ``artifacts`` (name ->
    magnitude); ``clip`` itself is not changed. ``contacts``: the clip's `SynthScene`
    (needed for gap_m / penetration_m). Deterministic in ``seed``."""
    unknown = set(spec) - set(SPEC_KEYS)
    if unknown:
        raise ValueError(f"artifact spec: unknown keys {sorted(unknown)}, expected among {SPEC_KEYS}")
    rng = np.random.default_rng(seed)
    out = {k: np.array(getattr(clip, k), float, copy=True) for k in (
        "transl", "global_orient", "body_pose", "left_hand_pose", "right_hand_pose", "object_translation")}
    record = dict(clip.artifacts)
    hands = spec.get("hands")
    if hands is not None:
        if hands not in ("flat", "missing"):
            raise ValueError(f"artifact spec hands={hands!r}: expected 'flat' or 'missing'")
        removed = np.linalg.norm(np.concatenate([out["left_hand_pose"], out["right_hand_pose"]], axis=1), axis=2)
        out["left_hand_pose"][:] = 0.0
        out["right_hand_pose"][:] = 0.0
        record[f"{hands}_hands"] = 1.0
        record[f"{hands}_hands_mean_angle_rad"] = float(removed.mean())
    for key, sign in (("gap_m", 1.0), ("penetration_m", -1.0)):
        if key not in spec:
            continue
        if contacts is None:
            raise ValueError(f"artifact {key} needs the clip's contacts (its SynthScene)")
        if contacts.contact_normal.shape[0] != clip.n_frames:
            raise ValueError(f"contacts have {contacts.contact_normal.shape[0]} frames, clip {clip.name} {clip.n_frames}")
        moved, n = _offset_object(replace(clip, object_translation=out["object_translation"]), contacts,
                                  sign * float(spec[key]))
        if n:
            out["object_translation"] = moved
            record["hand_object_gap_m" if key == "gap_m" else "penetration_m"] = float(spec[key])
    jitter = spec.get("jitter")
    if jitter:
        bad = set(jitter) - set(JITTER_KEYS)
        if bad:
            raise ValueError(f"artifact jitter: unknown keys {sorted(bad)}, expected among {JITTER_KEYS}")
        pose_std = float(jitter.get("pose_std_rad", 0.0))
        fields = ["global_orient", "body_pose"] + ([] if hands else ["left_hand_pose", "right_hand_pose"])
        for k in fields:
            out[k] = out[k] + rng.normal(0.0, pose_std, out[k].shape)
        out["transl"] = out["transl"] + rng.normal(0.0, float(jitter.get("transl_std_m", 0.0)), out["transl"].shape)
        obj_std = float(jitter.get("object_transl_std_m", 0.0))
        out["object_translation"] = out["object_translation"] + rng.normal(0.0, obj_std, out["object_translation"].shape)
        for k in JITTER_KEYS:
            if k in jitter:
                record[f"jitter_{k}"] = float(jitter[k])
    return replace(clip, **out, artifacts=record)
