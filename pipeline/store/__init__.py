"""Shard store: a stage's output folder per data contract v1 (see design.md)."""

from pipeline.store.errors import (
    InputSourceError,
    NothingWritten,
    OutputDirError,
    OutputWriteError,
    ShardIntegrityError,
    StageRefused,
)
from pipeline.store.output import check_output_dir
from pipeline.store.stage import ContractError, StageReader, StageWriter
from pipeline.store.tables import SchemaVersionError

__all__ = [
    "ContractError",
    "InputSourceError",
    "NothingWritten",
    "OutputDirError",
    "OutputWriteError",
    "SchemaVersionError",
    "ShardIntegrityError",
    "StageReader",
    "StageRefused",
    "StageWriter",
    "check_output_dir",
]
