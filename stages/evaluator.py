"""``interact evaluator``: train the text <-> interaction evaluator on a release's t2i train
split and score R@1/2/3 on its test split (pipeline/bench/evaluator/run.py).

The DVC stage ``evaluator``: writes ``checkpoint.pt`` and ``scores.json`` into evaluator.out
and a DVCLive log into evaluator.log_dir. Sizes: the ``preset`` param (tiny for CPUs and CI,
paper for a GPU; pipeline/bench/evaluator/model.py).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import get_args

import typer

from pipeline.store.tables import SchemaVersionError
from schemas.bench import EvaluatorParams
from stages.common import PARAMS_OPTION, console, elapsed, fail, params_or_exit, stage_dir

SCORED = ("R@1", "R@2", "R@3", "batch", "chance", "n_train", "n_test")


def sentence_embedder():
    """The frozen text model the evaluator's text head sits on (offline Sentence-BERT)."""
    from pipeline.text.embedding import SentenceEncoder  # here: it loads torch

    return SentenceEncoder()


def evaluator(
    release: Path | None = typer.Option(None, "--release", help="A release folder (default: "
                                        "data/release/<evaluator.release>)."),
    out: Path | None = typer.Option(None, "--out", help="Folder for checkpoint.pt and scores.json, made if "
                                    "missing (default: evaluator.out)."),
    log_dir: Path | None = typer.Option(None, "--log-dir", help="DVCLive folder: metrics.json and the loss "
                                        "plot (default: evaluator.log_dir)."),
    preset: str | None = typer.Option(None, "--preset", help="tiny | paper (default: evaluator.preset)."),
    epochs: int | None = typer.Option(None, "--epochs", min=1, help="Passes over the t2i train split "
                                      "(default: evaluator.epochs)."),
    batch_size: int | None = typer.Option(None, "--batch-size", min=2, help="Training batch; its other items "
                                          "are the negatives (default: evaluator.batch_size)."),
    seed: int | None = typer.Option(None, "--seed", help="Fixes the weights' start, the shuffle and each "
                                    "clip's text (default: seed)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Train the evaluator (t2i train split) and score text -> interaction R@1/2/3 (test split).

    Params: evaluator (release, preset, epochs, batch_size, threads, out, log_dir) and seed; each option
    overrides its param. The loss of each epoch and the final scores are logged through DVCLive
    (its plot rows carry a timestamp: the only bytes that differ between two runs)."""
    p = params_or_exit(params_path)
    ev = p.evaluator
    release = release or stage_dir(p, "release", ev.release)
    out, log_dir = out or ev.out, log_dir or ev.log_dir
    preset, epochs = preset or ev.preset, epochs or ev.epochs
    batch_size, seed = batch_size or ev.batch_size, p.seed if seed is None else seed
    if preset not in get_args(EvaluatorParams.model_fields["preset"].annotation):
        fail(f"--preset {preset!r}: expected tiny or paper (the evaluator.preset param's values)")
    if out.exists() and not out.is_dir():
        fail(f"--out {out}: a file is there; expected a folder")
    # here: torch and DVCLive load only when the command runs
    import torch
    from dvclive import Live

    from pipeline.bench.evaluator.model import PRESETS
    from pipeline.bench.evaluator.run import fit_evaluator, save_checkpoint

    config = PRESETS[preset]
    if ev.threads:
        torch.set_num_threads(ev.threads)
    console.print(f"evaluator: {preset} on {release} (t2i train split), {epochs} epochs, batch {batch_size}, "
                  f"seed {seed}", highlight=False)
    with Live(str(log_dir), save_dvc_exp=False, dvcyaml=None, report=None) as live:
        last = [time.perf_counter()]

        def log(epoch: int, loss: float) -> None:
            live.log_metric("train/loss", loss)
            live.next_step()
            now = time.perf_counter()
            took = f"{now - last[0]:.1f} s" + (", reading and embedding the splits included" if epoch == 0 else "")
            console.print(f"evaluator: epoch {epoch + 1}/{epochs}: loss {loss:.4f} ({took})", highlight=False)
            last[0] = now

        try:
            state, scores, history = fit_evaluator(release, config, seed, epochs, batch_size, sentence_embedder(),
                                                   log)
        except (OSError, ValueError, ImportError, SchemaVersionError) as err:  # ImportError: the sentence model's package
            fail(str(err))
        for k in ("R@1", "R@2", "R@3", "chance"):
            live.log_metric(f"test/{k}", scores[k], plot=False)
    out.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out / "checkpoint.pt", state, scores["config"], scores["inputs"])
    report = {**{k: scores[k] for k in SCORED}, "epochs": epochs, "seed": seed, "batch_size": batch_size,
              "preset": preset, "final_loss": history[-1], "release": str(release)}
    (out / "scores.json").write_text(json.dumps(report, indent=2) + "\n")
    console.print(f"evaluator: R@1 {scores['R@1']:.3f} R@2 {scores['R@2']:.3f} R@3 {scores['R@3']:.3f} "
                  f"(chance {scores['chance']:.3f}, batch {scores['batch']}), {scores['n_train']} train / "
                  f"{scores['n_test']} test clips, {epochs} epochs, seed {seed} -> {out}, {log_dir} {elapsed()}",
                  highlight=False)
