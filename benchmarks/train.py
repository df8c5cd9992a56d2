"""Generator cost: training steps per second and sampling seconds per clip, per preset.

Trains `pipeline.bench.generate.train.train_generator` on a built release (default the
fixture build's SYNTHETIC ``data/release/InterAct``; run `dvc repro release` first) for the
``--task`` (default t2i), twice per preset with different step counts, so that the steps per
second are the difference of the two runs (opening the split, embedding its texts and torch's
first Adam step cancel out). Then samples the test split with the longer run's checkpoint
(`generate`, DDIM, guided for t2i/a2i) and prints the seconds per clip. The paper preset is a
GPU job: here it trains for a few steps and samples with ``--paper-sample-steps`` DDIM steps,
and the seconds per clip at its own step count are scaled from those (sampling time is linear
in the DDIM steps), which the output says. Issue 15 asks for these figures on two CPU cores
(``--threads 2``).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch

from pipeline.bench.data import task_dataset
from pipeline.bench.data.representation import Normalisation
from pipeline.bench.generate.presets import PRESETS
from pipeline.bench.generate.sample import generate, load_generator
from pipeline.bench.generate.train import CHECKPOINT, train_generator
from pipeline.bench.scoring.score import TEXT_TASKS


def timed_training(dataset, config, steps: int, seed: int, embedder) -> tuple[float, Path]:
    """(seconds, checkpoint) of a fresh run of ``steps`` steps."""
    out = Path(tempfile.mkdtemp(prefix="bench-train-"))
    config = replace(config, steps=steps, task_steps={}, checkpoint_every=steps, log_every=steps)
    started = time.perf_counter()
    train_generator(dataset, config, out, seed=seed, embedder=embedder)
    return time.perf_counter() - started, out / CHECKPOINT


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--release", type=Path, default=Path("data/release/InterAct"))
    ap.add_argument("--task", default="t2i", choices=["t2i", "a2i", "o2h", "h2o", "p2f"])
    ap.add_argument("--presets", default="tiny,paper", help="comma-separated presets (pipeline.bench.generate.presets)")
    ap.add_argument("--tiny-steps", default="10,40", help="the two step counts of the tiny preset's runs")
    ap.add_argument("--paper-steps", default="1,3", help="the two step counts of the paper preset's runs")
    ap.add_argument("--paper-sample-steps", type=int, default=5,
                    help="DDIM steps the paper preset samples with here (its own: PAPER.sample_steps)")
    ap.add_argument("--threads", type=int, default=2, help="torch CPU threads (issue 15: two cores)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if not (args.release / "manifest.json").is_file():
        ap.error(f"{args.release}: no release here (expected manifest.json); run `dvc repro release` first")
    torch.set_num_threads(args.threads)
    embedder = None
    if args.task in TEXT_TASKS:
        # the offline Sentence-BERT the train stage uses
        from pipeline.text.embedding import SentenceEncoder

        embedder = SentenceEncoder()
    train = task_dataset(args.task, args.release, "train", normalisation="train")
    print(f"{args.task} on {args.release} ({len(train)} train samples), {args.threads} torch threads")
    for name in args.presets.split(","):
        preset = PRESETS[name]
        short, long = (int(s) for s in getattr(args, f"{name}_steps").split(","))
        t_short, _ = timed_training(train, preset, short, args.seed, embedder)
        t_long, checkpoint = timed_training(train, preset, long, args.seed, embedder)
        rate = (long - short) / max(t_long - t_short, 1e-9)
        model, run = load_generator(checkpoint)
        test = task_dataset(args.task, args.release, "test", normalisation=Normalisation.from_dict(run["normalisation"]))
        steps = args.paper_sample_steps if name == "paper" else preset.sample_steps
        started = time.perf_counter()
        generate(model, run, test, embedder=embedder, seed=args.seed, sample_steps=steps)
        per_clip = (time.perf_counter() - started) / max(len(test), 1)
        scaled = per_clip * preset.sample_steps / steps
        print(f"  {name:5s} train: {rate:.3g} steps/s, {1 / rate:.3g} s/step (batch {preset.batch_size}; {short} steps "
              f"{t_short:.1f} s, {long} steps {t_long:.1f} s)")
        print(f"  {name:5s} sample: {per_clip:6.2f} s/clip at {steps} DDIM steps ({len(test)} test clips)"
              + (f" -> {scaled:.2f} s/clip at its {preset.sample_steps} (scaled, linear in the steps)"
                 if steps != preset.sample_steps else ""))
        if name == "paper":
            hours = preset.steps / rate / 3600
            print(f"  paper: its {preset.steps} steps would take {hours:,.0f} h at this rate: a GPU job")


if __name__ == "__main__":
    main()
