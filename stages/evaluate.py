"""``interact evaluate``: score a predictions file (pipeline/bench/scoring/predictions.py) on
the test split of a task of a release, or with --ground-truth the test split itself (the
"Ground Truth" row), and write the figures as JSON (pipeline/bench/scoring/score.py).

Text metrics (t2i, a2i) need --checkpoint, an `interact evaluator` checkpoint; without it
they are listed as not computed. The DVC stage ``ground-truth`` runs it with --ground-truth
on the param ``task`` and the evaluator stage's checkpoint (the evaluate.checkpoint param).
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from pipeline.store.tables import SchemaVersionError
from schemas.split import TASKS
from stages.common import PARAMS_OPTION, console, elapsed, fail, params_or_exit, stage_dir


def sentence_embedder():
    """The frozen text model the evaluator's text head sits on (offline Sentence-BERT)."""
    from pipeline.text.embedding import SentenceEncoder  # here: it loads torch

    return SentenceEncoder()


def evaluate(
    task: str | None = typer.Option(None, "--task", help=f"The task: one of {', '.join(TASKS)} (default: the "
                                    "task param)."),
    release: Path | None = typer.Option(None, "--release", help="A release folder (default: "
                                        "data/release/<evaluate.release>)."),
    predictions: Path | None = typer.Option(None, "--predictions", help="The model's predictions file (.npz, "
                                            "format in pipeline/bench/scoring/predictions.py)."),
    ground_truth: bool = typer.Option(False, "--ground-truth", help="Score the test split's own ground truth "
                                      "instead of a predictions file."),
    checkpoint: Path | None = typer.Option(None, "--checkpoint", help="Evaluator checkpoint.pt for the text "
                                           "metrics of t2i / a2i (the ground-truth stage passes evaluate.checkpoint)."),
    out: Path | None = typer.Option(None, "--out", help="Metrics file to write (default metrics/<task>.json)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Score predictions (or the ground truth) on a task's test split; write metrics JSON."""
    # here: torch loads only when the command runs
    from pipeline.bench.scoring import score
    from pipeline.bench.scoring.predictions import read_predictions

    p = params_or_exit(params_path)
    task = task or p.task
    release = release or stage_dir(p, "release", p.evaluate.release)
    if task not in TASKS:
        fail(f"--task {task!r}: expected one of {list(TASKS)}")
    if ground_truth == (predictions is not None):
        fail("give either --predictions FILE or --ground-truth (one of them)")
    out = out or Path("metrics") / f"{task}.json"
    if out.is_dir():
        fail(f"--out {out}: a folder is there; expected a .json file path")
    try:
        if ground_truth:
            scored = score.ground_truth_predictions(task, release)
        else:
            scored = read_predictions(predictions, score.prediction_layout(task, release))
        if checkpoint is not None and task not in score.TEXT_TASKS:
            console.print(f"evaluate {task}: --checkpoint is for the text metrics of "
                          f"{'/'.join(score.TEXT_TASKS)}; not used", highlight=False)
            checkpoint = None
        embedder = sentence_embedder() if checkpoint is not None else None
        report = score.score_predictions(task, release, scored, checkpoint, embedder)
    except (OSError, ValueError, ImportError, SchemaVersionError) as err:  # ImportError: the sentence model's package
        fail(str(err))
    report = {**report, "release": str(release),
              "predictions": "ground truth" if ground_truth else str(predictions),
              "checkpoint": None if checkpoint is None else str(checkpoint)}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    shown = ", ".join(f"{k} {v:.4g}" for k, v in report["metrics"].items())
    console.print(f"evaluate {task}: {report['n_samples']} test samples: {shown}; not computed: "
                  f"{', '.join(report['not_computed']) or 'none'} -> {out} {elapsed()}", highlight=False)
