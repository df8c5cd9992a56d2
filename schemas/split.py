"""params.yaml section `split`: the split tasks and the paper's test shares and held-out objects."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, field_validator

from schemas.section import _Section

TASKS = ("t2i", "a2i", "o2h", "h2o", "p2f")
# Test share of the random splits (supplementary, per task).
TEST_RATIOS: dict[str, float] = {"t2i": 1 / 10, "a2i": 1 / 10, "h2o": 1 / 11, "p2f": 1 / 10}

# Held-out test objects of o2h per source (supplementary, table "Data split for the task of
# object-conditioned human generation"; its 'neuraldome' is HODome). Names are compared
# by `pipeline.split.assign.object_key`.
PAPER_O2H_TEST_OBJECTS: dict[str, tuple[str, ...]] = {
    "behave": ("trashbin", "boxlarge", "tablesmall", "yogaball"),
    "chairs": ("15", "17", "24", "25"),
    "grab": ("phone", "cup", "teapot", "spherelarge"),
    "imhd": ("chair", "skateboard", "golf", "tennis"),
    "intercap": ("chair", "toolbox", "umbrella", "cup"),
    "hodome": ("bigsofa", "box", "talltable", "desk"),
    "omomo": ("smalltable", "whitechair", "suitcase", "tripod", "mop"),
}


class SplitParams(_Section):
    ratios: dict[str, float] = dict(TEST_RATIOS)
    """Test share per task of the random splits (t2i, a2i, h2o, p2f)."""
    held_out_objects: dict[str, list[str]] = {k: list(v) for k, v in PAPER_O2H_TEST_OBJECTS.items()}
    """o2h test objects per source (default: the supplementary's table)."""
    official_test: Path | None = None
    """File of clip names, one a line, that are the test split (e.g. InterAct's test_seq.txt)."""
    val_ratio: float = Field(0.0, ge=0.0, lt=1.0)
    """Share of the non-test clips drawn into a val split (0: no val)."""

    @field_validator("ratios")
    @classmethod
    def _ratios(cls, value: dict[str, float]) -> dict[str, float]:
        bad = {k: v for k, v in value.items() if k not in TASKS or not 0.0 <= v <= 1.0}
        if bad:
            raise ValueError(f"expected task in {TASKS} -> test share in [0, 1], found {bad}")
        return value
