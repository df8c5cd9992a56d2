"""Report figures as Parquet row columns and back: what correct and augment write per clip
(``before_*``, ``after_*``, ``correct_*``, ``augment_*``) and filter and the metrics read."""

from __future__ import annotations

import math

import numpy as np


def figure_columns(report: dict, prefix: str, skip: tuple[str, ...] = ("seconds", "device")) -> dict:
    """Report entries as row columns ``<prefix><key>``: integers kept, other numbers as float
    (None for NaN), strings kept; timings and the device are left out (same inputs give the
    same bytes)."""
    out = {}
    for key, value in report.items():
        if key in skip or key.endswith("_seconds"):
            continue
        if isinstance(value, int | np.integer) and not isinstance(value, bool):
            out[prefix + key] = int(value)
        elif isinstance(value, bool | float | np.floating):
            value = float(value)
            out[prefix + key] = value if math.isfinite(value) else None
        else:
            out[prefix + key] = str(value)
    return out


def prefixed(row: dict, prefix: str) -> dict:
    """The columns of ``row`` starting with ``prefix``, without it (None back to NaN)."""
    return {k[len(prefix):]: (float("nan") if v is None else v) for k, v in row.items() if k.startswith(prefix)}
