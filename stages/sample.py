"""``interact sample``: one clip from a trained generator (an `interact train` checkpoint) for
one condition, written as a one-sample predictions file (pipeline/bench/scoring/predictions.py).

The condition: t2i ``--text``, a2i ``--action``; o2h, h2o and p2f the object motion, the
human motion or the past frames of a release clip (``--clip``, ``--start``). Every task also
takes its object's shape (BPS) and the sample's length from that clip; for t2i / a2i it
defaults to the first clip of the test split whose object the text names ("box": boxlarge;
else the first).
"""

from __future__ import annotations

import copy
import re
import shlex
from pathlib import Path

import typer

from pipeline.store.tables import SchemaVersionError
from schemas.split import TASKS
from stages.common import PARAMS_OPTION, console, elapsed, fail, params_or_exit, stage_dir

SPLITS = ("test", "train", "val")
COMMON_WORDS = ("the", "person", "and", "with", "his", "her", "then")  # never an object's name


def sentence_embedder():
    """The frozen text model the generator was trained on (offline Sentence-BERT)."""
    from pipeline.text.embedding import SentenceEncoder  # here: it loads torch

    return SentenceEncoder()


def named_object(clips, text: str) -> int:
    """The first of ``clips`` whose object name is in ``text`` (else whose name holds a word
    of it: "box" names boxlarge), else 0."""
    text = text.lower()
    words = [w for w in re.findall(r"[a-z]+", text) if len(w) >= 3 and w not in COMMON_WORDS]
    names = [str(c["object_name"]).lower() for c in clips]
    for hit in ([i for i, n in enumerate(names) if n in text], [i for i, n in enumerate(names)
                                                                if any(w in n for w in words)]):
        if hit:
            return hit[0]
    return 0


def one_sample(dataset, clip: str | None, start: int | None, text: str | None, action: str | None):
    """A copy of a task dataset holding one sample: the first of ``clip`` (or the one that
    starts at ``start``), its text or action replaced by ``text`` / ``action``. ``clip``
    None: the first clip whose object ``text`` names, else the dataset's first. ValueError
    naming what is not there."""
    by_id = {c["seq_id"]: i for i, c in enumerate(dataset.clips)}
    if clip is None:
        index = named_object(dataset.clips, text or "")
    elif clip in by_id:
        index = by_id[clip]
    else:
        raise ValueError(f"--clip {clip!r}: not a clip of the {dataset.task} {dataset.split} split of "
                         f"{dataset.release}")
    windows = [(s, n) for c, s, n in dataset.samples if c == index]
    if start is not None:
        windows = [(s, n) for s, n in windows if s == start]
        if not windows:
            raise ValueError(f"--start {start}: clip {dataset.clips[index]['seq_id']!r} has {dataset.task} samples "
                             f"starting at {[s for c, s, _ in dataset.samples if c == index]}")
    row = dict(dataset.clips[index])
    if text is not None:
        row["text"] = [text]
    if action is not None:
        if action not in dataset.actions:
            raise ValueError(f"--action {action!r}: expected one of the release's actions {list(dataset.actions)}")
        row["action"] = action
    one = copy.copy(dataset)
    one.clips, one.samples = [row], [(0, *windows[0])]
    return one


def sample(
    task: str | None = typer.Option(None, "--task", help=f"The task: one of {', '.join(TASKS)} (default: the "
                                    "task param); the checkpoint's must be the same."),
    text: str | None = typer.Option(None, "--text", help='t2i: the text, e.g. "A person lifts the box".'),
    action: str | None = typer.Option(None, "--action", help="a2i: the action label (one of the release's)."),
    clip: str | None = typer.Option(None, "--clip", help="A release clip id (<source>/<name>): o2h / h2o / p2f "
                                    "its object motion, human motion or past frames; every task its object "
                                    "and length."),
    start: int | None = typer.Option(None, "--start", min=0, help="The clip's frame the sample starts at (one of "
                                     "its task windows; default: its first)."),
    checkpoint: Path | None = typer.Option(None, "--checkpoint", help="Generator checkpoint.pt (default: "
                                           "<train.out>/checkpoint.pt)."),
    release: Path | None = typer.Option(None, "--release", help="The release of --clip (default: "
                                        "data/release/<train.release>)."),
    out: Path | None = typer.Option(None, "--out", help="Predictions file to write (default: samples/<task>.npz)."),
    guidance: float | None = typer.Option(None, "--guidance", min=0.0, help="Guidance scale on the text "
                                          "(default: the checkpoint's)."),
    sample_steps: int | None = typer.Option(None, "--sample-steps", min=2, help="DDIM steps (default: the "
                                            "checkpoint's)."),
    seed: int | None = typer.Option(None, "--seed", help="Fixes the sample's noise (default: seed)."),
    params_path: Path = PARAMS_OPTION,
) -> None:
    """Generate one clip for a condition (--text, --action or --clip) with a trained generator;
    write it as a one-sample predictions file (format 1)."""
    p = params_or_exit(params_path)
    task = task or p.task
    if task not in TASKS:
        fail(f"--task {task!r} (or the task param): expected one of {list(TASKS)}")
    if (text is not None) != (task == "t2i") or (action is not None) != (task == "a2i"):
        fail(f"task {task}: give {'--text' if task == 't2i' else '--action' if task == 'a2i' else '--clip'}"
             f"{' (and optionally --clip)' if task in ('t2i', 'a2i') else ''}; --text is t2i's condition, "
             f"--action a2i's")
    if task not in ("t2i", "a2i") and clip is None:
        fail(f"task {task}: give --clip, the release clip whose "
             f"{'object motion' if task == 'o2h' else 'human motion' if task == 'h2o' else 'past frames'} "
             f"the sample is conditioned on")
    checkpoint = checkpoint or p.train.out / "checkpoint.pt"
    release = release or stage_dir(p, "release", p.train.release)
    out = out or Path("samples") / f"{task}.npz"
    if out.is_dir():
        fail(f"--out {out}: a folder is there; expected a .npz file path")
    # here: torch loads only when the command runs
    from pipeline.bench.data import task_dataset
    from pipeline.bench.data.representation import Normalisation
    from pipeline.bench.generate.conditioning import TEXT_TASKS
    from pipeline.bench.generate.sample import generate, load_generator
    from pipeline.bench.scoring.predictions import write_predictions

    seed = p.seed if seed is None else seed
    try:
        model, run = load_generator(checkpoint)
        if run["task"] != task:
            fail(f"{checkpoint}: field 'task' is {run['task']!r}; --task is {task!r} (train that task with "
                 f"`interact train --task {task}`)")
        norm = Normalisation.from_dict(run["normalisation"])
        dataset, errors = None, []
        for split in SPLITS:
            try:
                dataset = one_sample(task_dataset(task, release, split, normalisation=norm), clip, start, text, action)
                break
            except ValueError as err:  # not in this split (or the split is empty)
                errors.append(str(err))
        if dataset is None:
            fail(f"{release}: no {task} sample for this condition in the splits {list(SPLITS)}: {errors[0]}")
        embedder = sentence_embedder() if task in TEXT_TASKS else None
        predictions = generate(model, run, dataset, embedder=embedder, seed=seed, batch_size=1, guidance=guidance,
                               sample_steps=sample_steps)
    except (OSError, ValueError, ImportError, SchemaVersionError) as err:  # CheckpointError is a ValueError
        fail(str(err))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_predictions(out, predictions)
    row, (_, begin, n) = dataset.clips[0], dataset.samples[0]
    given = f"{text!r}" if text is not None else f"action {action!r}" if action is not None else "its motion"
    console.print(f"sample {task}: {given} on {row['object']} (clip {row['seq_id']} from frame {begin}, {n} of "
                  f"{dataset.spec.length} frames, {dataset.split} split) -> {out} {elapsed()}", highlight=False)
    console.print(f"look at it: interact render --predictions {shlex.quote(str(out))} --release "
                  f"{shlex.quote(str(release))} --out {shlex.quote(str(out.with_suffix('.mp4')))}", highlight=False)
