"""``interact train``: train the generator (pipeline/bench/generate) on the train split of the
param ``task``, sample its test split and score it, beside the task's trivial baseline
(pipeline/bench/scoring/baselines.py), into ``metrics/<task>.json``.

The DVC stage ``train``: ``train.out`` holds checkpoint.pt (a persisted output: a killed run
resumes from its last checkpoint; a rerun with more steps continues; one of other settings
is replaced by a fresh run) and predictions.npz; ``train.log_dir`` the DVCLive loss plots.
Sizes: the ``train.preset`` param (tiny for CPUs and CI, paper for a GPU), each of its fields
overridable by its own param. Under torchrun the training is DDP; process 0 samples and scores.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import get_args

import typer

from pipeline.store.tables import SchemaVersionError
from schemas.bench import TrainParams
from schemas.split import TASKS
from stages.common import (
    PARAMS_OPTION,
    console,
    elapsed,
    fail,
    note_device,
    params_or_exit,
    stage_dir,
    write_metrics,
)

# the train params that override the GeneratorConfig field of the same name where not null
CONFIG_FIELDS = ("steps", "batch_size", "learning_rate", "latent", "one_stage", "object_weight", "contact_weight",
                 "sample_steps", "guidance", "checkpoint_every", "log_every")
PREDICTIONS = "predictions.npz"


def sentence_embedder():
    """The frozen text model the evaluator's text head sits on (offline Sentence-BERT)."""
    from pipeline.text.embedding import SentenceEncoder  # here: it loads torch

    return SentenceEncoder()


def generator_config(params: TrainParams, **overrides):
    """The preset's GeneratorConfig with each non-null param of CONFIG_FIELDS (``overrides``
    first) in place of its field; ValueError naming the fields a preset refuses."""
    from pipeline.bench.generate.presets import PRESETS

    given = {k: overrides[k] if overrides.get(k) is not None else getattr(params, k) for k in CONFIG_FIELDS}
    chosen = {k: v for k, v in given.items() if v is not None}
    if "steps" in chosen:  # a step count asked for holds for every task, over the preset's per-task counts
        chosen["task_steps"] = {}
    return replace(PRESETS[overrides.get("preset") or params.preset], **chosen)


def finite(figures: dict[str, float], not_computed: dict[str, str]) -> dict[str, float]:
    """The finite figures; the others go to ``not_computed`` (a metrics file holds no NaN)."""
    out = {}
    for k, v in figures.items():
        if math.isfinite(v):
            out[k] = v
        else:
            not_computed[k] = f"not finite ({v})"
    return out


def train(
    task: str | None = typer.Option(None, "--task", help=f"The task: one of {', '.join(TASKS)} (default: the "
                                    "task param)."),
    release: Path | None = typer.Option(None, "--release", help="A release folder (default: "
                                        "data/release/<train.release>)."),
    out: Path | None = typer.Option(None, "--out", help="Folder of checkpoint.pt and predictions.npz, made if "
                                    "missing; a checkpoint there of the same settings is resumed (default: train.out)."),
    log_dir: Path | None = typer.Option(None, "--log-dir", help="DVCLive folder of the loss plots (default: "
                                        "train.log_dir)."),
    metrics: Path | None = typer.Option(None, "--metrics", help="Metrics file to write (default: "
                                        "metrics/<task>.json)."),
    evaluator: Path | None = typer.Option(None, "--evaluator", help="Evaluator checkpoint.pt for the text metrics "
                                          "of t2i / a2i (default: train.evaluator)."),
    preset: str | None = typer.Option(None, "--preset", help="tiny | paper (default: train.preset)."),
    steps: int | None = typer.Option(None, "--steps", min=1, help="Optimiser steps in all (default: train.steps, "
                                     "else the preset's)."),
    batch_size: int | None = typer.Option(None, "--batch-size", min=1, help="Global batch (default: "
                                          "train.batch_size, else the preset's)."),
    learning_rate: float | None = typer.Option(None, "--learning-rate", min=0.0, help="Adam's learning rate "
                                               "(default: train.learning_rate, else the preset's)."),
    one_stage: bool | None = typer.Option(None, "--one-stage/--multi-task", help="The 1-stage baseline (no eta) "
                                          "or the multi-task model (default: train.one_stage)."),
    sample_steps: int | None = typer.Option(None, "--sample-steps", min=2, help="DDIM steps when sampling "
                                            "(default: train.sample_steps, else the preset's)."),
    guidance: float | None = typer.Option(None, "--guidance", min=0.0, help="Guidance scale on the text of "
                                          "t2i / a2i (default: train.guidance, else the preset's)."),
    log_every: int | None = typer.Option(None, "--log-every", min=1, help="Steps between logged losses and "
                                         "progress lines (default: train.log_every, else the preset's)."),
    threads: int | None = typer.Option(None, "--threads", min=0, help="torch CPU threads, 0: torch's default "
                                       "(default: train.threads)."),
    seed: int | None = typer.Option(None, "--seed", help="Fixes the weights' start, every step's batch and "
                                    "noise, and the samples (default: seed)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Train the generator on a task's train split, sample and score its test split beside the
    task's trivial baseline; write metrics/<task>.json.

    Params: task, seed and train (release, preset and its overrides steps, batch_size,
    learning_rate, latent, one_stage, object_weight, contact_weight, sample_steps, guidance,
    checkpoint_every, log_every; sample_batch_size, threads, device, evaluator, out, log_dir);
    each option overrides its param. The baseline: t2i / a2i random train clips, o2h / h2o the
    train-mean motion, p2f constant-velocity extrapolation."""
    p = params_or_exit(params_path)
    tr = p.train
    task = task or p.task
    if task not in TASKS:
        fail(f"--task {task!r} (or the task param): the generator trains one of {list(TASKS)}")
    if preset is not None and preset not in get_args(TrainParams.model_fields["preset"].annotation):
        fail(f"--preset {preset!r}: expected tiny or paper (the train.preset param's values)")
    release = release or stage_dir(p, "release", tr.release)
    out, log_dir = out or tr.out, log_dir or tr.log_dir
    metrics = metrics or Path("metrics") / f"{task}.json"
    evaluator = evaluator or tr.evaluator
    seed = p.seed if seed is None else seed
    threads = tr.threads if threads is None else threads
    for option, path, kind in (("--out", out, "folder"), ("--metrics", metrics, "file")):
        if path.exists() and path.is_dir() != (kind == "folder"):
            fail(f"{option} {path}: a {'file' if kind == 'folder' else 'folder'} is there; expected a {kind}")
    try:
        config = generator_config(tr, preset=preset, steps=steps, batch_size=batch_size, learning_rate=learning_rate,
                                  one_stage=one_stage, sample_steps=sample_steps, guidance=guidance,
                                  log_every=log_every)
    except ValueError as err:  # GeneratorConfig names the fields
        fail(f"train params: {err}")
    note_device("train", tr.device)
    # here: torch and the generator load only when the command runs
    import torch

    from pipeline.bench.data import task_dataset
    from pipeline.bench.generate.conditioning import TEXT_TASKS
    from pipeline.bench.generate.sample import sample_split
    from pipeline.bench.generate.train import (
        CHECKPOINT,
        CheckpointError,
        dvclive_log,
        load_checkpoint,
        train_generator,
    )
    from pipeline.bench.scoring import baselines, score
    from pipeline.bench.scoring.predictions import read_predictions

    if threads:
        torch.set_num_threads(threads)
    device = "cuda" if tr.device == "cuda" and torch.cuda.is_available() else "cpu"
    ddp = int(os.environ.get("WORLD_SIZE", "1")) > 1
    rank = int(os.environ.get("RANK", "0"))
    checkpoint = out / CHECKPOINT
    try:
        dataset = task_dataset(task, release, "train")
        embedder = sentence_embedder() if task in TEXT_TASKS else None
        done_before = _steps_done(checkpoint, load_checkpoint)
        console.print(f"train {task}: {preset or tr.preset} ({config.latent} wide, {config.layers} layers"
                      f"{', 1-stage' if config.one_stage else ''}) on {release} ({len(dataset)} train samples), "
                      f"{config.steps_for(task)} steps of batch {config.batch_size}, seed {seed}"
                      + (f"; resuming from step {done_before}" if done_before else ""), highlight=False)
        clock = [time.perf_counter()]
        with dvclive_log(log_dir) as live:

            def log(step: int, figures) -> None:
                live(step, figures)
                if step > (done_before or 0) and rank == 0:
                    now = time.perf_counter()
                    console.print(f"train {task}: step {step}/{config.steps_for(task)}: loss {figures['loss']:.4f} "
                                  f"({now - clock[0]:.1f} s)", highlight=False)
                    clock[0] = now

            try:
                result = train_generator(dataset, config, out, seed=seed, embedder=embedder, log=log,
                                         device=None if device == "cuda" else device)
            except CheckpointError as err:
                if ddp or not checkpoint.exists():
                    raise
                console.print(f"train {task}: {err}; training afresh", highlight=False)
                checkpoint.unlink()
                done_before = None
                result = train_generator(dataset, config, out, seed=seed, embedder=embedder, log=log,
                                         device=None if device == "cuda" else device)
        if rank != 0:  # process 0 samples and scores
            return
        trained = (f"{result.steps - (result.resumed_from or 0)} steps trained"
                   + (f" after the checkpoint's {result.resumed_from}" if result.resumed_from else ""))
        console.print(f"train {task}: {trained} {elapsed()}; sampling the test split", highlight=False)
        text_checkpoint = evaluator if task in TEXT_TASKS else None
        sample_split(checkpoint, release, out / PREDICTIONS, embedder=embedder, seed=seed,
                     batch_size=tr.sample_batch_size, device=device)
        layout = score.prediction_layout(task, release)
        model = score.score_predictions(task, release, read_predictions(out / PREDICTIONS, layout), text_checkpoint,
                                        embedder)
        baseline = score.score_predictions(task, release, baselines.baseline_predictions(task, release, seed),
                                           text_checkpoint, embedder)
    except (OSError, ValueError, ImportError, SchemaVersionError) as err:  # CheckpointError is a ValueError
        fail(str(err))
    not_computed = dict(model["not_computed"])
    figures = finite(model["metrics"], not_computed)
    base_figures = finite(baseline["metrics"], {})
    main = baselines.versus(task, figures, base_figures)
    report = {"task": task, "release": str(release), "preset": preset or tr.preset, "one_stage": config.one_stage,
              "seed": seed, "steps": result.steps, "n_samples": model["n_samples"], "n_train": len(dataset),
              "final_loss": result.history[-1]["loss"] if result.history else None,
              "metrics": figures, "not_computed": not_computed,
              "baseline": {"name": baselines.BASELINES[task], "metrics": base_figures}, "main": main}
    write_metrics(metrics, report)
    shown = "; ".join(f"{k} {v['model']:.4g} vs {v['baseline']:.4g} ({'beats' if v['beats'] else 'does not beat'})"
                      for k, v in main.items())
    console.print(f"train {task}: {model['n_samples']} test samples: {shown or 'no main figure computed'} "
                  f"(model vs {baselines.BASELINES[task]}) -> {metrics}, {out / PREDICTIONS} {elapsed()}",
                  highlight=False)


def _steps_done(path: Path, load) -> int | None:
    """The steps a checkpoint there has done (None: none there, or one that cannot be read)."""
    if not path.is_file():
        return None
    try:
        return int(load(path)["step"])
    except (ValueError, KeyError):
        return None
