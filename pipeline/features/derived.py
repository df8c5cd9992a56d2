"""The stage settings behind a clip's derived arrays (body models, marker sets, foot-contact
thresholds, object surface points) and `clip_derived`, which runs
`pipeline.features.clip.derived_arrays` for one clip with them: the markers stage computes
the arrays, correct and augment recompute them after changing poses.

Apart from `pipeline.features.clip` so that what only builds a clip's body layer (align,
the renderer) does not depend on the marker sets.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from pipeline.body.marker_sets import load_marker_set
from pipeline.body.skinning import SubsetSkinner
from pipeline.features.clip import body_shape, clip_layer, derived_arrays
from pipeline.features.interaction import FeatureConfig
from pipeline.store import StageReader
from schemas.params import Params


@dataclass(frozen=True)
class DerivedConfig:
    """The settings `clip_derived` needs for the clips of one stage input; picklable, so that
    it crosses a process pool (fork or spawn) inside a task's config."""

    body_models_root: str
    sets: dict[str, str]  # body family -> marker set (markers.sets)
    template_keys: tuple[str, ...]  # the input's shared statics, e.g. v_template/<subject>
    sample_points: dict[str, np.ndarray]  # object name -> surface points (P,3)
    features: FeatureConfig


def derived_config(params: Params, reader: StageReader, objects: dict[str, dict]) -> DerivedConfig:
    """The `DerivedConfig` of the clips of ``reader`` (objects: name -> assets, each with
    ``sample_points`` (P,3))."""
    m = params.markers
    statics = reader.statics()
    return DerivedConfig(
        body_models_root=str(params.body_models.root), sets=dict(m.sets),
        template_keys=tuple(sorted(f"{g}/{k}" for g, sub in statics.groups() for k, _ in sub.arrays())),
        sample_points={k: v["sample_points"] for k, v in objects.items()},
        features=FeatureConfig(foot_markers=tuple(_foot_markers(m.sets, params.body_models.root)),
                               contact_markers=tuple(_contact_markers(m.sets, params.body_models.root)),
                               contact_height=m.foot_contact_height, contact_speed=m.foot_contact_speed,
                               fps=params.resample.fps),
    )


def _foot_markers(sets: dict[str, str], root: Path) -> list[int]:
    roles = load_marker_set(sets["smplx"], root).roles
    return [int(i) for i in np.concatenate([roles["right_foot"], roles["left_foot"]])]


def _contact_markers(sets: dict[str, str], root: Path) -> list[int]:
    return [int(i) for i in load_marker_set(sets["smplx"], root).roles["foot_contact"]]


@lru_cache(maxsize=8)
def _skinner(root: str, family: str, gender: str, num_betas: int, marker_set: str,
             subject_key: str | None, in_dir: str) -> SubsetSkinner:
    layer = clip_layer(root, family, gender, num_betas, subject_key, in_dir)
    return SubsetSkinner(layer, load_marker_set(marker_set, root).ids)


def clip_derived(frames: dict, row: dict, statics: dict, cfg: DerivedConfig, in_dir: str) -> tuple[dict, dict]:
    """`derived_arrays` of one clip of the stage folder ``in_dir``: frame arrays (markers,
    joints, features) and statics (canonical frame)."""
    family = row["body_model"]
    num_betas, key = body_shape(row, cfg.template_keys)
    skinner = _skinner(cfg.body_models_root, family, row["gender"], num_betas, cfg.sets[family], key, in_dir)
    return derived_arrays(frames, statics["betas"][:num_betas], skinner, family,
                          cfg.sample_points[row["object"]], cfg.features)
