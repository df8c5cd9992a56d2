"""params.yaml sections of the benchmark stages: ``evaluator`` (the text <-> interaction
feature extractor behind the text metrics), ``evaluate`` (scoring a task's test split) and
``train`` (the generator of the param ``task``, trained, sampled and scored)."""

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


class TrainParams(_Section):
    release: Literal[RELEASE_NAMES] = "InterAct"
    """Whose train split of the param ``task`` the generator is trained on, and whose test
    split it is scored on."""
    preset: Literal["tiny", "paper"] = "tiny"
    """Sizes and training settings (pipeline/bench/generate/presets.py): tiny (CPUs, CI: 200
    steps of a 64-wide, 2-layer transformer) or paper (MDM's sizes, 600k steps: a GPU job).
    The fields below that are null take the preset's value."""
    steps: int | None = Field(None, ge=1)
    """Optimiser steps in all (a resumed run trains the steps its checkpoint lacks)."""
    batch_size: int | None = Field(None, ge=1)
    """Global batch (split evenly over torchrun's processes)."""
    learning_rate: float | None = Field(None, gt=0)
    """Adam's learning rate."""
    latent: int | None = Field(None, ge=1)
    """Transformer width (p2f's x2 / x3 baselines: twice / three times the preset's)."""
    one_stage: bool = False
    """The 1-stage baseline: no eta (contact) group in the target."""
    object_weight: float | None = Field(None, ge=0)
    """x0-loss weight of the object relative to the human (null: the paper's per task)."""
    contact_weight: float | None = Field(None, ge=0)
    """x0-loss weight of eta relative to the human (null: the paper's per task)."""
    sample_steps: int | None = Field(None, ge=2)
    """DDIM steps when sampling the test split."""
    guidance: float | None = Field(None, ge=0)
    """Classifier-free guidance scale on the text (t2i, a2i); 1: none."""
    checkpoint_every: int | None = Field(None, ge=1)
    """Steps between checkpoints (a killed run resumes from the last one)."""
    log_every: int | None = Field(None, ge=1)
    """Steps between logged losses and progress lines."""
    sample_batch_size: int = Field(16, ge=1)
    """Test samples drawn at once."""
    threads: int = Field(1, ge=0, le=1024)
    """torch CPU threads (0: torch's default); fixed, so that a rerun gives the same weights."""
    device: Literal["cpu", "cuda"] = "cpu"
    """Where the generator trains and samples (cuda: torchrun's LOCAL_RANK device)."""
    evaluator: Path = Path("data/evaluator/checkpoint.pt")
    """The evaluator checkpoint behind the text metrics of t2i / a2i."""
    out: Path = Path("data/generator")
    """Folder of checkpoint.pt (resumed when its settings match) and predictions.npz (the test
    split sampled)."""
    log_dir: Path = Path("metrics/train")
    """The DVCLive log: plots/metrics/train/loss.tsv and one plot per group (`dvc plots show`)."""
