"""The paper's unified optimisation framework: interaction correction, augmentation, filtering.

Per clip: `correct_clip` (full-body then hand correction), `augment_clip` (InterAct-X
contact-invariant augmentation), `filter_clip` (why an augmented clip must be dropped);
their knobs in `schemas.optim` (the params.yaml sections correct, augment, filter). Quality figures: `pipeline.quality.clip_quality`.
"""

from pipeline.optim.augment import augment_clip
from pipeline.optim.correct import correct_clip
from pipeline.optim.filter import filter_clip
from schemas.optim import AugmentParams, CorrectParams, FilterParams

__all__ = ["AugmentParams", "CorrectParams", "FilterParams", "augment_clip", "correct_clip", "filter_clip"]
