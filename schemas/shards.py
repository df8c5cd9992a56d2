"""Data contract v1: the shard index row and the per-stage manifest.

Every stage writes ``data/<stage>/<source>/`` with ``sequences.parquet`` (one `SequenceRow`
per clip), ``frames.zarr``, ``statics.zarr``, ``objects.zarr``, ``rejects.parquet`` and
``manifest.json`` (a `StageManifest`).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

# Bump the major part on any change a v1 reader cannot read.
SCHEMA_VERSION = "1.0"
SCHEMA_KEY = "interact_schema_version"


def schema_major(version: str) -> int:
    return int(str(version).split(".", 1)[0])


class SequenceRow(BaseModel):
    """Required columns of ``sequences.parquet``; later stages add more columns."""

    model_config = ConfigDict(extra="allow")

    seq_id: str = Field(description="unique, '<source>/<native name>'")
    source: str
    subject: str
    object: str
    gender: Literal["male", "female", "neutral"]
    body_model: Literal["smplh", "smplx"]
    fps: float = Field(gt=0)
    n_frames: int = Field(ge=0)
    frame_start: int = Field(ge=0, description="first row in the frame arrays")
    frame_stop: int = Field(ge=0, description="one past the last row")


REQUIRED_COLUMNS: tuple[str, ...] = tuple(SequenceRow.model_fields)


class ArrayInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")

    shape: list[int]
    dtype: str


class StageManifest(BaseModel):
    """``manifest.json`` of one stage output: what was written and how counts reconcile."""

    model_config = ConfigDict(extra="forbid")

    schema_version: str = SCHEMA_VERSION
    stage: str
    source: str
    n_input: int = Field(ge=0, description="items the stage was given")
    n_sequences: int = Field(ge=0, description="sequences written")
    n_rejected: int = Field(ge=0, description="items in rejects.parquet")
    n_frames: int = Field(ge=0)
    frame_arrays: dict[str, ArrayInfo]
    objects: list[str]
    synthetic: bool = Field(description="True when built from the toolkit's synthetic fixtures")


OBJECT_SCALE = "object/scale"

# Trailing shapes (after the frame axis) of the contract's frame arrays. Arrays not listed
# here (stage-specific features) are free but must agree across a stage's sequences.
FRAME_ARRAYS: dict[str, tuple[int, ...]] = {
    "body/transl": (3,),
    "body/global_orient": (3,),
    "body/body_pose": (21, 3),
    "body/left_hand_pose": (15, 3),
    "body/right_hand_pose": (15, 3),
    "object/rotation": (3,),
    "object/translation": (3,),
    # the object's size relative to its template per frame (1 where the source has no
    # scale; OMOMO's obj_scale over the median the template is built at)
    "object/scale": (),
    "markers": (77, 3),
    "time": (),  # seconds from the sequence's first frame (real gaps kept, e.g. BEHAVE)
}
