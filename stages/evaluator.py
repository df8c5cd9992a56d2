"""``interact evaluator``: train the text <-> interaction evaluator on a release's t2i train
split and score R@1/2/3 on its test split (pipeline/bench/evaluator/run.py).

Writes ``checkpoint.pt`` and ``scores.json`` into --out. Not a DVC stage yet (its CI budget
is still open), so it takes its folders and sizes as options, not from params.yaml.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from stages.common import console, fail

SCORED = ("R@1", "R@2", "R@3", "batch", "chance", "n_train", "n_test")


def sentence_embedder():
    """The frozen text model the evaluator's text head sits on (offline Sentence-BERT)."""
    from pipeline.text.embedding import SentenceEncoder  # here: it loads torch

    return SentenceEncoder()


def evaluator(
    release: Path = typer.Option(..., "--release", help="A release folder (data/release/<InterAct|InterAct-X>)."),
    out: Path = typer.Option(..., "--out", help="Folder for checkpoint.pt and scores.json (made if missing)."),
    epochs: int = typer.Option(10, "--epochs", min=1, help="Passes over the t2i train split."),
    batch_size: int = typer.Option(32, "--batch-size", min=2, help="Training batch (its other items are the negatives)."),
    seed: int = typer.Option(0, "--seed", help="Fixes the weights' start, the shuffle and each clip's text."),
) -> None:
    """Train the evaluator (t2i train split) and score text -> interaction R@1/2/3 (test split)."""
    from pipeline.bench.evaluator.model import TINY  # here: torch loads only when the command runs
    from pipeline.bench.evaluator.run import fit_evaluator, save_checkpoint

    if out.exists() and not out.is_dir():
        fail(f"--out {out}: a file is there; expected a folder")
    try:
        state, scores, history = fit_evaluator(release, TINY, seed, epochs, batch_size, sentence_embedder())
    except (OSError, ValueError) as err:
        fail(str(err))
    out.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out / "checkpoint.pt", state, scores["config"], scores["inputs"])
    report = {**{k: scores[k] for k in SCORED}, "epochs": epochs, "seed": seed, "batch_size": batch_size,
              "final_loss": history[-1], "release": str(release)}
    (out / "scores.json").write_text(json.dumps(report, indent=2) + "\n")
    console.print(f"evaluator: R@1 {scores['R@1']:.3f} R@2 {scores['R@2']:.3f} R@3 {scores['R@3']:.3f} "
                  f"(chance {scores['chance']:.3f}, batch {scores['batch']}), {scores['n_train']} train / "
                  f"{scores['n_test']} test clips, {epochs} epochs, seed {seed} -> {out}", highlight=False)
