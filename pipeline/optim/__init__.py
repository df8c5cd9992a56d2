"""The paper's unified optimisation framework: interaction correction, augmentation, filtering.

Per clip: `pipeline.optim.correct.correct_clip` (full-body then hand correction),
`pipeline.optim.augment.augment_clip` (InterAct-X contact-invariant augmentation),
`pipeline.optim.filter.filter_clip` (why an augmented clip must be dropped); their knobs in
`schemas.optim` (the params.yaml sections correct, augment, filter). Quality figures:
`pipeline.quality.clip.clip_quality`. Nothing is imported here, so that a numpy-only
caller (the filter stage) does not load the optimiser and torch.
"""
