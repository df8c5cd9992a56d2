"""Parquet tables of the contract (sequences, rejects) with the schema version in their metadata."""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.store.errors import ShardIntegrityError
from schemas.shards import SCHEMA_KEY, SCHEMA_VERSION, schema_major


class SchemaVersionError(RuntimeError):
    """A shard written by an incompatible version of the data contract."""


def check_version(found: str | None, where: str | os.PathLike) -> None:
    if found is None:
        raise SchemaVersionError(
            f"{where}: no '{SCHEMA_KEY}' in its metadata; it was not written by this toolkit "
            f"(expected schema {SCHEMA_VERSION}). Rebuild it with `dvc repro`."
        )
    if schema_major(found) != schema_major(SCHEMA_VERSION):
        raise SchemaVersionError(
            f"{where}: written with data-contract schema {found}, this toolkit reads "
            f"schema {SCHEMA_VERSION}. Rebuild the shard with `dvc repro`, or install the "
            f"toolkit version that wrote it."
        )


def write_table(table: pa.Table, path: str | os.PathLike) -> None:
    """Write ``table`` deterministically (same rows -> same bytes) with the schema version."""
    meta = dict(table.schema.metadata or {})
    meta[SCHEMA_KEY.encode()] = SCHEMA_VERSION.encode()
    table = table.replace_schema_metadata(meta)
    pq.write_table(table, path, compression="zstd", write_statistics=True)


def read_table(path: str | os.PathLike) -> pa.Table:
    """Read a contract table, refusing one written with an incompatible schema; a file that
    is not readable Parquet (truncated, garbled) is a `ShardIntegrityError` naming it."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such shard table; has its stage run?")
    try:
        meta = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as err:  # a truncated or garbled file
        raise ShardIntegrityError(str(path.parent), path.name, None, f"not a readable Parquet file ({str(err).strip()})") from None
    found = meta.get(SCHEMA_KEY.encode())
    check_version(found.decode() if found else None, path)
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError) as err:
        raise ShardIntegrityError(str(path.parent), path.name, None, f"not a readable Parquet file ({str(err).strip()})") from None


REJECT_SCHEMA = pa.schema(
    [
        ("stage", pa.string()),
        ("item", pa.string()),
        ("reason", pa.string()),
        ("file", pa.string()),
        ("field", pa.string()),
    ]
)
