"""The released datasets: one index row per clip (`ReleaseRow`) and ``manifest.json``
(`ReleaseManifest`) of ``data/release/InterAct`` and ``data/release/InterAct-X``.

A release folder is a stage folder of data contract v1 (sequences.parquet, frames.zarr,
statics.zarr, objects.zarr, rejects.parquet, manifest.json) plus
``normalisation/<task>.npz``. Its manifest carries every `StageManifest` field and the
release's own: dataset version, counts per source, objects, quality figures, hashes.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas.shards import SequenceRow, StageManifest

# Bump the major part on any change a reader of an earlier release manifest cannot read.
RELEASE_SCHEMA_VERSION = "2.0"  # 2.0: marker_sets
RELEASE_NAMES = ("InterAct", "InterAct-X")
Split = Literal["train", "val", "test"]


def split_column(task: str) -> str:
    """Index column holding a clip's split for ``task`` (``split_t2i``, ...)."""
    return f"split_{task}"


class ReleaseRow(SequenceRow):
    """The columns a released clip must have (later columns pass through unchecked).

    ``object`` and ``subject`` are release keys: the native name, or ``<source>.<name>``
    when two sources use that name (``object_name``/``subject_name`` keep the native one).
    """

    duration_s: float = Field(ge=0, description="n_frames / fps")
    object_name: str = Field(description="the object's name in its source")
    subject_name: str = Field(description="the subject's name in its source")
    origin: Literal["mocap", "augmented"]
    parent_id: str | None = Field(None, description="the captured clip an augmented clip was made from")
    text: list[str] = Field(description="the clip's descriptions (human, source or synthetic)")
    text_rephrased: list[str] = []
    text_simplified: list[str] = []
    action: str | None = Field(description="one of the action labels (annotate.actions); null when unlabelled")
    split_t2i: Split
    split_a2i: Split
    split_o2h: Split
    split_h2o: Split
    split_p2f: Split

    @model_validator(mode="after")
    def _parent(self) -> ReleaseRow:
        if self.origin == "augmented" and not self.parent_id:
            raise ValueError("an augmented clip needs parent_id (the captured clip it was made from)")
        if self.origin == "mocap" and self.parent_id:
            raise ValueError(f"a captured (mocap) clip has no parent, found parent_id={self.parent_id!r}")
        return self


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Counts(_Strict):
    """The paper's dataset table for one source or the whole release."""

    clips: int = Field(ge=0)
    captured: int = Field(ge=0, description="clips with origin mocap")
    augmented: int = Field(ge=0, description="clips with origin augmented")
    frames: int = Field(ge=0)
    hours: float = Field(ge=0, description="sum of n_frames / fps over clips, in hours")
    texts: int = Field(ge=0, description="text + rephrased + simplified strings over clips")
    objects: int = Field(ge=0, description="distinct objects used by the released clips")
    subjects: int = Field(ge=0, description="distinct subjects of the released clips")
    hand_motion: bool = Field(description="some released clip moves its hands (hand pose not constant)")


class SourceCounts(Counts):
    """Per source: what came in and where each clip went (n_input = clips + n_rejected + n_excluded)."""

    n_input: int = Field(ge=0, description="clips in data/split/<source>")
    n_rejected: int = Field(ge=0, description="clips of this source in rejects.parquet")
    n_excluded: int = Field(ge=0, description="augmented clips left out by design (InterAct only)")
    readable: bool = Field(description="false when some file of the source's split folder could not be read")
    input_hash: str | None = Field(description="sha256 over the split folder's files (paths and bytes)")


class ReleasedObject(_Strict):
    key: str = Field(description="group name in objects.zarr and value of the index's `object`")
    source: str
    name: str = Field(description="the object's name in its source")


class NormalisationInfo(_Strict):
    file: str = Field(description="path inside the release folder")
    n_clips: int = Field(ge=0, description="train clips of the task")
    n_frames: int = Field(ge=0, description="frames the statistics are over")
    arrays: list[str]


class ReleaseManifest(StageManifest):
    """``manifest.json`` of one release: the stage manifest plus the dataset's own facts."""

    release_schema_version: str = RELEASE_SCHEMA_VERSION
    name: Literal["InterAct", "InterAct-X"]
    dataset_version: str
    description: str
    sources: list[str] = Field(description="enabled sources, in release order")
    totals: Counts
    per_source: dict[str, SourceCounts]
    splits: dict[str, dict[str, int]] = Field(description="task -> split -> clips")
    actions: dict[str, int] = Field(description="action label -> clips")
    object_list: list[ReleasedObject]
    object_keys: str = Field(description="how objects.zarr group names are made unique")
    subject_keys: str = Field(description="how subject names are made unique")
    quality: dict[str, dict[str, Any] | None] = Field(
        description="per source: metrics/quality/<source>.json (raw/corrected/augmented), null when absent")
    normalisation: dict[str, NormalisationInfo]
    marker_sets: dict[str, str] = Field(
        description="body family -> the marker set its clips' markers are (markers.sets): a model trained on "
                    "one release's markers scores another's only where these agree")
    std_floor: float = Field(gt=0, description="std below this is stored as this (constant features)")
    params_hash: str = Field(description="sha256 of the params the release stage reads")
    dropped_columns: dict[str, str] = Field(description="upstream index columns not released -> why")
    notes: list[str]
