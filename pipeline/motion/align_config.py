"""What an align worker gets beside its sequence: the ``align`` section and the values the
stage derives before the per-sequence pass (the ground plane of each camera set-up, the
annotated segments). Frozen and plain, so it crosses a process pool (fork or spawn).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from pipeline.motion.ground import GroundPlane
from schemas.params import AlignParams


@dataclass(frozen=True)
class SetupGround:
    """The ground plane fitted to one camera set-up's pooled contacts, and how many of its
    sequences fed it."""
    plane: GroundPlane
    sequences: int

    @property
    def normal(self) -> np.ndarray:
        """(3,) float64 unit normal."""
        return np.asarray(self.plane.normal, dtype=np.float64)


@dataclass(frozen=True)
class AlignConfig:
    section: AlignParams
    body_models_root: str
    level_ground: bool
    """The source is in ``align.tilt_correction``: its set-ups are levelled by their planes."""
    grounds: Mapping[str, SetupGround] = field(default_factory=dict)
    """set-up key -> its plane (empty before the ground pass and without tilt correction)."""
    segments: Mapping[str, list[tuple[float, float, str]]] = field(default_factory=dict)
    """seq_id -> annotated (start s, end s, "<file>:<line>") to cut at."""
