"""params.yaml sections of the benchmark stages: ``evaluator`` (the text <-> interaction
feature extractor behind the text metrics) and ``evaluate`` (scoring a task's test split)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from schemas.release import RELEASE_NAMES
from schemas.section import _Section


class EvaluatorParams(_Section):
    release: Literal[RELEASE_NAMES] = "InterAct"
    """Which release (data/release/<name>) it is trained on (t2i train split) and scored on
    (t2i test split)."""
    preset: Literal["tiny", "paper"] = "tiny"
    """Model size (pipeline/bench/evaluator/model.py): tiny (0.21 M parameters: CPU, CI) or paper
    (TMR's encoder, 5.1 M: latent 256, 6 layers, 4 heads). Measured on the fixture release, one
    CPU thread: an epoch costs 18 ms per train clip with tiny, 340 ms with paper (19x); for the
    full InterAct's ~10,000 t2i train clips about 3 min and 57 min per epoch on one CPU thread:
    paper is a GPU job."""
    epochs: int = Field(10, ge=1, le=100000)
    """Passes over the t2i train split."""
    batch_size: int = Field(32, ge=2, le=65536)
    """Training batch; its other items are each item's negatives (InfoNCE)."""
    threads: int = Field(1, ge=0, le=1024)
    """torch CPU threads (0: torch's default). Fixed, so that a rerun gives the same weights to
    the last digit: CPU kernels split their sums differently with another thread count."""
    out: Path = Path("data/evaluator")
    """Folder of checkpoint.pt and scores.json."""
    log_dir: Path = Path("metrics/evaluator")
    """The DVCLive log: metrics.json (the test split's R@1/2/3, `dvc metrics show`) and
    plots/metrics/train/loss.tsv (the loss per epoch, `dvc plots show`)."""


class EvaluateParams(_Section):
    release: Literal[RELEASE_NAMES] = "InterAct"
    """Whose test split of the param ``task`` is scored."""
    checkpoint: Path = Path("data/evaluator/checkpoint.pt")
    """The evaluator checkpoint for the text metrics of t2i / a2i."""
