"""Task datasets over a release folder: t2i, a2i (whole clips, 300 frames, masks), o2h, h2o
(windows), p2f (10 past + 25 future frames), canonicalised to each sample's first frame and
normalised with the task's train-split statistics. `task_dataset` picks one by name."""

from pipeline.bench.data.datasets import (
    DATASETS,
    A2IDataset,
    H2ODataset,
    O2HDataset,
    P2FDataset,
    T2IDataset,
    TaskDataset,
    task_dataset,
)
from pipeline.bench.data.representation import REPRESENTATION, Normalisation
from pipeline.bench.data.tasks import TASK_SPECS, TaskSpec, sample_windows

__all__ = [
    "DATASETS", "REPRESENTATION", "TASK_SPECS", "A2IDataset", "H2ODataset", "Normalisation", "O2HDataset",
    "P2FDataset", "T2IDataset", "TaskDataset", "TaskSpec", "sample_windows", "task_dataset",
]
