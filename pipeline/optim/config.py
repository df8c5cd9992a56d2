"""The knobs of correction, augmentation and filtering: the params.yaml sections, defined
in `schemas.optim` (one definition; the library takes them as they are validated)."""

from schemas.optim import AugmentParams, CorrectParams, FilterParams

__all__ = ["AugmentParams", "CorrectParams", "FilterParams"]
