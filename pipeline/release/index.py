"""The release index (sequences.parquet): typed columns, one row per released clip.

Fixed columns have the types of `INDEX_SCHEMA` whatever the upstream stages inferred (an
all-empty ``text`` column would otherwise read back as list<null>); every other upstream
column (quality figures, provenance) passes through with the type the sources agree on.
"""

from __future__ import annotations

from typing import Any

import pyarrow as pa
from pydantic import ValidationError

from schemas.release import ReleaseRow, split_column
from schemas.split import TASKS

_STR, _LIST = pa.string(), pa.list_(pa.string())
INDEX_SCHEMA = pa.schema(
    [
        ("seq_id", _STR), ("source", _STR), ("subject", _STR), ("object", _STR),
        ("gender", _STR), ("body_model", _STR), ("fps", pa.float64()), ("n_frames", pa.int64()),
        ("frame_start", pa.int64()), ("frame_stop", pa.int64()), ("duration_s", pa.float64()),
        ("subject_name", _STR), ("object_name", _STR), ("origin", _STR), ("parent_id", _STR),
        ("text", _LIST), ("text_rephrased", _LIST), ("text_simplified", _LIST), ("action", _STR),
        *[(split_column(t), _STR) for t in TASKS],
    ]
)
FIXED = frozenset(INDEX_SCHEMA.names)
TEXT_COLUMNS = ("text", "text_rephrased", "text_simplified")
# Not released: the absolute path of the user's own download (machine-specific, private).
DROPPED = {"file": "path of the source file on the machine that built the release"}


def passthrough_types(schemas: dict[str, pa.Schema]) -> tuple[dict[str, pa.DataType], dict[str, str]]:
    """Upstream columns beyond the fixed ones -> their common type; and dropped column -> why.

    ``schemas``: source -> its split index schema. A column whose types cannot be unified
    across sources (say int in one, string in another) is dropped and said so.
    """
    types: dict[str, pa.DataType] = {}
    dropped = dict(DROPPED)
    names = sorted({n for s in schemas.values() for n in s.names} - FIXED - set(DROPPED))
    for name in names:
        fields = [s.field(name) for s in schemas.values() if name in s.names]
        try:
            types[name] = pa.unify_schemas([pa.schema([f]) for f in fields],
                                           promote_options="permissive").field(name).type
        except (pa.ArrowInvalid, pa.ArrowTypeError) as err:
            found = {src: str(s.field(name).type) for src, s in schemas.items() if name in s.names}
            dropped[name] = f"types differ between sources {found}: {err}"
    return types, dropped


def release_row(row: dict[str, Any], object_key: str, subject_key: str, keep: set[str]) -> dict[str, Any]:
    """One split index row as a release row (frame columns as given), validated.

    Raises ValueError naming the field and what was expected.
    """
    out = {k: v for k, v in row.items() if k in FIXED or k in keep}
    out.setdefault("parent_id", None)
    for name in TEXT_COLUMNS:
        if out.get(name) is None:  # a clip without descriptions is still a motion clip
            out[name] = []
    out.update(object=object_key, subject=subject_key, object_name=row["object"],
               subject_name=row["subject"], duration_s=float(row["n_frames"]) / float(row["fps"]))
    try:
        ReleaseRow.model_validate(out)
    except ValidationError as err:
        fields = "; ".join(f"field '{'.'.join(map(str, e['loc'])) or 'origin/parent_id'}': {e['msg']}"
                           + ("" if e["type"] == "missing" or not e["loc"] else f" (found {e.get('input')!r})")
                           for e in err.errors())
        raise ValueError(fields) from None
    return out


def typed_index(table: pa.Table, types: dict[str, pa.DataType]) -> pa.Table:
    """``table`` with the fixed columns first in `INDEX_SCHEMA` types, then the others sorted."""
    rest = sorted(n for n in table.column_names if n not in FIXED)
    fields = list(INDEX_SCHEMA) + [pa.field(n, types.get(n, table.schema.field(n).type)) for n in rest]
    schema = pa.schema(fields, metadata=table.schema.metadata)
    if table.num_rows == 0:
        return schema.empty_table()
    return table.select(schema.names).cast(schema)
