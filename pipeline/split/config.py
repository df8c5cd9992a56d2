"""The `split` section of params.yaml (`schemas.params.Params.split` is this model)."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator

from pipeline.split.assign import PAPER_O2H_TEST_OBJECTS, TASKS, TEST_RATIOS


class SplitParams(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)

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
