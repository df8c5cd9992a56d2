"""The benchmark's metrics, as pure functions of arrays (shapes in each docstring).

Text-conditioned generation (features of the contrastive evaluator): `fid`, `r_precision`,
`mm_dist`, `diversity`, `multimodality`, with `replicate` / `confidence_interval` for the
95 % intervals. Kinematic tasks (markers and object motion, metres): `mpmpe`,
`local_mpmpe`, `foot_sliding`, `contact_frames` / `contact_scores`, `translation_error`,
`orientation_error`, `quaternion_error`, `rotation_angle_error`, and the plausibility of
generated interactions, `interaction_plausibility`.
"""

from pipeline.bench.metrics.contact import CONTACT_DISTANCE, contact_frames, contact_scores
from pipeline.bench.metrics.frechet import fid, frechet_distance, gaussian_fit
from pipeline.bench.metrics.object_pose import (
    orientation_error,
    quaternion_error,
    rotation_angle_error,
    translation_error,
)
from pipeline.bench.metrics.plausibility import foot_sliding, interaction_plausibility
from pipeline.bench.metrics.position import local_mpmpe, mpmpe
from pipeline.bench.metrics.replication import confidence_interval, replicate
from pipeline.bench.metrics.retrieval import R_PRECISION_BATCH, mm_dist, r_precision
from pipeline.bench.metrics.variety import diversity, multimodality

__all__ = [
    "CONTACT_DISTANCE", "R_PRECISION_BATCH", "confidence_interval", "contact_frames",
    "contact_scores", "diversity", "fid", "foot_sliding", "frechet_distance", "gaussian_fit",
    "interaction_plausibility", "local_mpmpe", "mm_dist", "mpmpe", "multimodality",
    "orientation_error", "quaternion_error", "r_precision", "replicate", "rotation_angle_error",
    "translation_error",
]
