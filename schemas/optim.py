"""params.yaml sections `hand_limits`, `correct`, `augment`, `filter`: every knob of the
range-of-motion prior, correction, augmentation and filtering, with the published values as
defaults.

Published (paper, supplementary, reference settings in ../shared/reference/optimization.md)
are marked [paper] or [ref]; the others are ours, chosen on the synthetic fixtures and
marked [ours]. Loss terms are means over frames, so the weights do not depend on clip
length; vertex sums are over the body-surface sample, each vertex weighted by the number
of full-mesh vertices it stands for (so they estimate the full-mesh sums).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from schemas.agree import at_most
from schemas.section import _Section


class _Optimisation(_Section):
    device: Literal["cpu", "cuda"] = "cpu"
    """Where the optimisation runs; cuda falls back to cpu (the stage says so) when none is present."""
    threads: int | None = Field(None, ge=1, le=256)
    """CPU threads for torch (null: leave torch's setting)."""
    divergence_factor: float = Field(10.0, gt=1)
    """A step diverges when its loss is not finite or exceeds this times its loss at the input ..."""
    divergence_floor: float = Field(1.0, gt=0)
    """... or than this times the factor, whichever is larger (clean inputs start near 0)."""


class CorrectParams(_Optimisation):
    keep_if_worse: list[Literal["penetration_m", "contact_ratio", "jitter_object"]] = [
        "penetration_m", "jitter_object"]
    """[ours] keep a clip as captured (status kept) where its correction would make one of
    these quality figures worse: penetration raised, contact ratio lowered, object jitter
    past 1.1 x its input + 0.05 m/s^2 ([]: never). contact_ratio is off by default: it
    counts penetrating vertices as touching, so mending a penetration lowers it."""
    contact_touch_m: float = Field(0.02, gt=0, le=0.5)
    """[paper] c_i = 1 where the closest distance is at most this (BEHAVE's contact threshold)."""
    contact_release_m: float = Field(0.10, gt=0, le=1.0)
    """[paper] c_i = 0 beyond this; linear in between (-12.5 d + 1.25 for 0.02 / 0.10)."""
    surface_vertices: int = Field(1000, ge=50, le=20000)
    """[ours] farthest-point samples of the body off the hands (metrics and full-body step)."""
    body_hand_vertices: int | None = Field(400, ge=10, le=5000)
    """[ours] farthest-point samples per hand in the full-body step (null: every hand vertex;
    the hand step and the quality figures always use every one)."""
    lr_anneal: bool = True
    """[ours] cosine-anneal every step's learning rate to 0 over its iterations."""
    adam_eps: float = Field(1e-3, gt=0)
    """[ours] Adam's eps, against per-frame gradients: poses under near-zero forces stay put."""

    body_iterations: int = Field(100, ge=0, le=100000)
    """[ref] Adam iterations of the full-body step."""
    body_lr: float = Field(0.002, gt=0)
    """[ref] Adam learning rate of the full-body step (6D rotations, metres)."""
    body_ramp_iterations: int = Field(50, ge=0)
    """[ref] penetration and contact weights rise linearly to full over this many iterations."""
    body_penetration_weight: float = Field(1.0, ge=0)
    """[ours] lambda_pene: sum over vertices of the penetration depth (object SDF < 0)."""
    body_contact_weight: float = Field(1.0, ge=0)
    """[ours] contact promotion over the body: per frame and part (each hand, the rest) its
    closest distance to the object, scaled by the part's c_i (see `pipeline.optim.full_body`)."""
    contact_keep_weight: float = Field(2.0, ge=0)
    """[ours] contact keeping: a body vertex within contact_touch_m of the object at the input
    may not leave that band (beyond touch - tolerance: its input distance); above the
    penetration weight, so a penetration is mended only as far as the contacts around it allow
    (the reference settings' contact consistency, per vertex)."""
    contact_tolerance_m: float = Field(0.002, ge=0, le=0.05)
    """[ours] penetration and gaps up to this are left alone in the full-body step (the SDF
    grid's own error near the surface is ~1 mm)."""
    hand_region_weight: float = Field(4.0, ge=0)
    """[ref] penetration and contact weight multiplier on the hands."""
    ground_weight: float = Field(0.2, ge=0)
    """[ref] penalty on human vertices and object points below the ground y = 0."""
    foot_skate_weight: float = Field(2.0, ge=0)
    """[ref] penalty on horizontal foot-joint steps where the captured foot was planted ..."""
    foot_skate_step_m: float = Field(0.008, gt=0)
    """[ref] ... i.e. moved less than this per frame."""
    smooth_velocity_weight: float = Field(1.0, ge=0)
    """[ours] lambda_smooth on squared frame-to-frame changes of human and object poses."""
    smooth_acceleration_weight: float = Field(100.0, ge=0)
    """[ours] lambda_smooth on squared second differences of human and object poses."""
    reconstruction_norm: Literal["squared", "l2"] = "squared"
    """[ours] E_rec per frame as the squared norm, or the paper's plain norm ||h - h*||. Under
    Adam the plain norm never settles (its gradient keeps magnitude 1 down to zero), which
    leaves millimetres of frame-to-frame chatter: the jitter it adds is measured in tests."""
    human_reconstruction_weight: float = Field(100.0, ge=0)
    """[ours] lambda_rec on the change of human pose (6D) and root (m) per frame."""
    object_reconstruction_weight: float = Field(100.0, ge=0)
    """[ours] lambda_rec on the change of object rotation (6D) and translation (m) per frame;
    as the human's: a penetration is mended by both (lower, the object took most of it and
    left its clean track, e.g. the fixture's GRAB objects)."""
    object_free: bool = False
    """[ours] let the full-body step move the object (a smooth curve, see below); false: the
    body alone mends contact and penetration, the captured object track is kept as it is."""
    object_knot_frames: int = Field(10, ge=1, le=1000)
    """[ours] the object's change in the full-body step is a cubic B-spline with control
    points this many frames apart (free per frame, the object chased the noisy hands)."""
    object_smooth_velocity_weight: float = Field(0.0, ge=0)
    """[ours] lambda_smooth on squared frame-to-frame changes of the object pose ... (0: the
    spline cannot add chatter, and smoothing the captured track pulls a clean one off its
    path) ..."""
    object_smooth_acceleration_weight: float = Field(0.0, ge=0)
    """[ours] ... and on their second differences."""
    contact_moves_object: bool = False
    """[ours] let the contact term pull the object as well as the body (false: the object
    pose is detached in it, so gaps are closed by the body; it answers penetration only)."""

    hand_iterations: int = Field(300, ge=0, le=100000)
    """[ref] Adam iterations of the hand step (reference settings: 400-1000)."""
    hand_lr: float = Field(0.005, gt=0)
    """[ref] Adam learning rate of the hand step (axis-angle, radians)."""
    hand_contact_weight: float = Field(0.01, ge=0)
    """[ours] E_cont = sum_i c_i sum_j d_j[i] over all hand vertices j."""
    hand_penetration_weight: float = Field(2.0, ge=0)
    """[ref] E_pene at hand vertices (object SDF)."""
    hand_smooth_weight: float = Field(10.0, ge=0)
    """[ours] squared velocity + acceleration of the hand pose (axis-angle)."""
    hand_hold_weight: float = Field(10.0, ge=0)
    """[ref] (1 - c_i) ||h - h*||^2: a hand out of contact stays where it was (official code: 0.1
    per squared radian summed, ours per frame)."""
    hand_prior_weight: float = Field(100.0, ge=0)
    """[ours] squared range-of-motion violations per hand-pose component."""
    hand_limits: Path | None = None
    """Range-of-motion limits file (JSON, `pipeline.optim.hand_limits`; the hand-limits stage
    writes it); null: no range-of-motion prior (library use; the correct stage needs the file)."""

    per_source: dict[str, dict[str, Any]] = {}
    """[ours] settings of this section that differ for one source, e.g. ``omomo: {object_free:
    true}``: a source whose defect is in its object track (OMOMO's objects float off the
    hands it did not capture) mends it by moving the object, not the body that is right."""

    @model_validator(mode="after")
    def _contact_ramp(self) -> CorrectParams:
        # c_i ramps linearly from 1 at touch to 0 at release: (release - d) / (release - touch)
        at_most(self, "contact_touch_m", "contact_release_m", "the contact indicator ramps down from "
                "touch to release", strict=True)
        return self

    @model_validator(mode="after")
    def _per_source(self) -> CorrectParams:
        for source in self.per_source:
            self.for_source(source)  # every override validates as the section does
        return self

    def for_source(self, source: str) -> CorrectParams:
        """This section with ``per_source[source]`` applied (itself where there is none)."""
        update = self.per_source.get(source)
        if not update:
            return self
        if "per_source" in update:
            raise ValueError(f"per_source.{source}: per_source cannot be nested")
        try:
            return type(self).model_validate({**self.model_dump(exclude={"per_source"}), **update})
        except ValidationError as e:
            where = "; ".join(f"{'.'.join(map(str, err['loc'])) or source}: {err['msg']}" for err in e.errors())
            raise ValueError(f"per_source.{source}: {where}") from None


class HandLimitsParams(_Section):
    sources: list[str] = Field(default_factory=lambda: ["grab"], min_length=1)
    """[paper] the sources with captured hands whose aligned hand poses give the limits (GRAB)."""
    percentile: float = Field(0.5, ge=0, lt=50)
    """[ours] per axis-angle component the limits are the p and 100 - p percentiles ..."""
    margin: float = Field(0.1, ge=0, le=1)
    """[ours] ... widened by this (radians) on each side."""
    out: Path = Path("data/hand_limits/hand_limits.json")
    """Where the hand-limits stage writes the file (correct.hand_limits reads it)."""


class AugmentParams(_Optimisation):
    horizontal_range_m: float = Field(0.10, ge=0, le=2)
    """[ours] the object trajectory moves by one offset drawn uniformly in [-r, r] along x and z ..."""
    vertical_range_m: float = Field(0.05, ge=0, le=2)
    """[ours] ... and in [-r, r] along y, unless the object rests on the ground in some frame
    (lowest point within ``ground_contact_m``), where it moves horizontally only."""
    ground_contact_m: float = Field(0.02, ge=0)
    """[ours] an object this close to y = 0 rests on the ground."""
    n_variants: int = Field(1, ge=0, le=1000)
    """Augmented clips per captured clip (seeded from seed, seq_id and the variant number k)."""
    iterations: int = Field(300, ge=0, le=100000)
    """[paper] Adam iterations of the alignment."""
    lr: float = Field(0.005, gt=0)
    """[ours] Adam learning rate (6D rotations, metres)."""
    lr_anneal: bool = True
    """[ours] cosine-anneal the learning rate to 0 over the iterations."""
    align_weight: float = Field(1.0, ge=0)
    """[paper] E_align = sum (D_hat - D)^2 / (D_hat + eps)^2 over close vertex-point pairs."""
    align_eps_m: float = Field(0.01, gt=0)
    """[ours] the eps of E_align."""
    align_radius_m: float = Field(0.10, gt=0)
    """[ours] human vertices within this of the object (in some frame) enter E_align ..."""
    align_neighbours: int = Field(4, ge=1, le=340)
    """[ours] ... each with its nearest object surface points per frame (their distances fix
    the vertex's place relative to the object); farther pairs weigh ~1/D^2 less and are left out."""
    contact_m: float = Field(0.02, gt=0)
    """[paper] joints owning a vertex this close to the object are in contact (mask m of E_reg)."""
    contact_chain: int = Field(4, ge=0, le=10)
    """[ours] ... and so are this many of their ancestors (from a hand: elbow, shoulder,
    collar, spine3: the limb that has to follow the displaced object, and the chest lean
    that lets it reach; 3 keeps the chest still and fails more alignments)."""
    reg_beta: float = Field(5.0, gt=0)
    """[paper] E_reg = beta * sum m ||h - h*|| + (1 / beta) * sum ||h - h*||, m on non-contact joints."""
    reg_weight: float = Field(1.0, ge=0)
    """[ours] weight of E_reg."""
    non_contact_step_scale: float = Field(0.04, gt=0, le=1)
    """[ours] Adam's steps on the non-contact joints and the root are this fraction of the
    contact joints' (1/beta^2), so the limb in contact does the re-alignment."""
    smooth_velocity_weight: float = Field(10.0, ge=0)
    """[ours] E_smooth: squared frame-to-frame changes of the human pose."""
    smooth_acceleration_weight: float = Field(10.0, ge=0)
    """[ours] E_smooth: squared second differences of the human pose."""
    surface_vertices: int = Field(1000, ge=50, le=20000)
    """[ours] body-surface samples off the hands ..."""
    hand_vertices: int | None = Field(200, ge=10, le=5000)
    """[ours] ... and per hand (null: all) for E_align; the report's figures use all of them."""


class FilterParams(_Section):
    captured: bool = False
    """Also filter captured (corrected) clips, not only augmented ones."""
    max_displacement_m: float = Field(0.12, gt=0)
    """[ours] unreasonable displacement: a larger object offset (below the largest offset
    augment draws, or it never fires: the filter stage stops then) ..."""
    max_object_ground_penetration_m: float = Field(0.02, ge=0)
    """[ours] ... or the displaced object sinking this far below the ground."""
    max_penetration_m: float = Field(0.03, ge=0)
    """[ours] significant human-object penetration: the clip's penetration figure above this ..."""
    max_penetration_increase_m: float = Field(0.01, ge=0)
    """[ours] ... or above its parent's by this much."""
    max_self_penetration_increase_m: float = Field(0.02, ge=0)
    """[ours] self-penetration: forearm/hand vertices deeper inside the torso capsule than in the parent."""
    max_align_error: float = Field(0.05, ge=0)
    """[ours] failed alignment: the final mean relative pair-distance error |D - D_hat| / (D_hat + eps) ..."""
    max_jitter_ratio: float = Field(1.5, ge=1)
    """[ours] ... or the body-joint jitter grown past this times the parent's ..."""
    jitter_floor: float = Field(1.0, ge=0)
    """[ours] ... (m/s^2 added to the parent's jitter, so near-still parents are not over-strict)."""
