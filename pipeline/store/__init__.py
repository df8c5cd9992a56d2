"""Shard store: a stage's output folder per data contract v1 (see design.md)."""

from pipeline.store.stage import ContractError, StageReader, StageWriter
from pipeline.store.tables import SchemaVersionError

__all__ = ["ContractError", "SchemaVersionError", "StageReader", "StageWriter"]
