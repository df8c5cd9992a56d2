"""The training loop on the SYNTHETIC release: the step's batch and noise depend on (seed,
step) only, a resumed run ends with the weights of an uninterrupted one (and the same DVCLive
log), a checkpoint of another run is refused, the loss falls, the texts are embedded once,
and a 2-process gloo DDP run follows the single-process loss."""

from __future__ import annotations

import csv
import socket
from dataclasses import replace
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp

from pipeline.bench.data import task_dataset
from pipeline.bench.generate.presets import GeneratorConfig
from pipeline.bench.generate.train import (
    CHECKPOINT,
    CheckpointError,
    batch_rows,
    dvclive_log,
    load_checkpoint,
    split_texts,
    step_noise,
    train_generator,
)
from tests.bench.generate.ddp_worker import train_process
from tests.text.fakes import BagOfWordsEncoder

SMALL = GeneratorConfig(latent=32, layers=1, heads=2, ff=64, diffusion_steps=100, sample_steps=5, batch_size=4,
                        steps=8, checkpoint_every=3, log_every=1)


@pytest.fixture(scope="module")
def p2f(release):
    return task_dataset("p2f", release, "train")


def test_batches_visit_every_item_once_an_epoch():
    rows = [r for step in range(5) for r in batch_rows(5, 3, step, seed=0)]  # 15 positions: 3 epochs of 5
    assert [e for e, _ in rows] == [0] * 5 + [1] * 5 + [2] * 5
    for epoch in range(3):
        assert sorted(i for e, i in rows if e == epoch) == list(range(5))
    orders = [[i for e, i in rows if e == epoch] for epoch in range(3)]
    assert len({tuple(o) for o in orders}) > 1  # a new order each epoch
    assert batch_rows(5, 3, 4, seed=0) == rows[12:]  # a step's batch needs no earlier step
    assert batch_rows(5, 3, 0, seed=1) != batch_rows(5, 3, 0, seed=0)


def test_step_noise_depends_on_seed_and_step_only():
    a, b = step_noise(0, 7, (6, 4, 3), 100, 0.5), step_noise(0, 7, (6, 4, 3), 100, 0.5)
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    assert not torch.equal(a[1], step_noise(0, 8, (6, 4, 3), 100, 0.5)[1])
    assert not torch.equal(a[1], step_noise(1, 7, (6, 4, 3), 100, 0.5)[1])
    t, noise, _ = a
    assert t.dtype == torch.long and int(t.min()) >= 0 and int(t.max()) < 100 and noise.shape == (6, 4, 3)
    assert not step_noise(0, 7, (6, 4, 3), 100, 0.0)[2].any() and step_noise(0, 7, (6, 4, 3), 100, 1.0)[2].all()


class Interrupted(Exception):
    pass


def _logged(log_dir: Path) -> dict[str, list[tuple[str, str]]]:
    """DVCLive's plot rows (step, value) per metric; its timestamps are left out."""
    out = {}
    for tsv in sorted((log_dir / "plots" / "metrics" / "train").glob("*.tsv")):
        with tsv.open() as f:
            out[tsv.stem] = [(row["step"], row[tsv.stem]) for row in csv.DictReader(f, delimiter="\t")]
    return out


def test_a_resumed_run_ends_with_the_weights_of_an_uninterrupted_one(p2f, tmp_path):
    with dvclive_log(tmp_path / "log-whole") as log:
        whole = train_generator(p2f, SMALL, tmp_path / "whole", log=log)
    assert whole.resumed_from is None and whole.steps == 8 and [h["step"] for h in whole.history] == list(range(1, 9))

    def interrupt_at_5(step, metrics, live):
        live(step, metrics)
        if step == 5:
            raise Interrupted

    with dvclive_log(tmp_path / "log-parts") as live, pytest.raises(Interrupted):
        train_generator(p2f, SMALL, tmp_path / "parts", log=lambda s, m: interrupt_at_5(s, m, live))
    assert int(load_checkpoint(tmp_path / "parts" / CHECKPOINT)["step"]) == 3  # the last one before the stop
    with dvclive_log(tmp_path / "log-parts") as log:
        resumed = train_generator(p2f, SMALL, tmp_path / "parts", log=log)
    assert resumed.resumed_from == 3 and resumed.steps == 8
    for name, value in whole.state_dict.items():
        assert torch.equal(resumed.state_dict[name], value), name
    assert resumed.history == whole.history
    whole_log = _logged(tmp_path / "log-whole")
    assert set(whole_log) == {"loss", "human", "object", "contact"} and len(whole_log["loss"]) == 8
    assert _logged(tmp_path / "log-parts") == whole_log
    # the checkpoint on disk is the finished run's, and a rerun has nothing left to do
    saved = load_checkpoint(tmp_path / "parts" / CHECKPOINT)
    assert int(saved["step"]) == 8 and saved["task"] == "p2f" and saved["layout"]["groups"] == ["human", "object",
                                                                                                "contact"]
    again = train_generator(p2f, SMALL, tmp_path / "parts")
    assert again.resumed_from == 8 and all(torch.equal(again.state_dict[k], v) for k, v in whole.state_dict.items())


def test_a_checkpoint_of_another_run_is_refused_and_more_steps_resume(p2f, tmp_path):
    config = replace(SMALL, steps=2, checkpoint_every=2)
    train_generator(p2f, config, tmp_path)
    with pytest.raises(CheckpointError, match=r"checkpoint.pt: field 'seed' is 0; this run has 1"):
        train_generator(p2f, config, tmp_path, seed=1)
    with pytest.raises(CheckpointError, match=r"field 'config.latent' is 32; this run has 64"):
        train_generator(p2f, replace(config, latent=64), tmp_path)
    with pytest.raises(CheckpointError, match=r"field 'config.one_stage' is False; this run has True"):
        train_generator(p2f, replace(config, one_stage=True), tmp_path)
    longer = train_generator(p2f, replace(config, steps=3), tmp_path)
    assert longer.resumed_from == 2 and longer.steps == 3 and [h["step"] for h in longer.history] == [1, 2, 3]
    # the task's own step count is the one trained; another task's is no concern of this run
    own = train_generator(p2f, replace(config, steps=3, task_steps={"p2f": 4, "t2i": 1}), tmp_path)
    assert own.resumed_from == 3 and own.steps == 4 and [h["step"] for h in own.history] == [1, 2, 3, 4]
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot read it as a generator checkpoint"):
        train_generator(p2f, config, tmp_path / "bad")


def test_the_loss_falls_and_one_stage_leaves_eta_out(p2f, tmp_path):
    config = replace(SMALL, steps=40, checkpoint_every=40, log_every=5, learning_rate=3e-3)
    history = train_generator(p2f, config, tmp_path / "multi").history
    first, last = history[0]["loss"], sum(h["loss"] for h in history[-3:]) / 3
    assert last < 0.6 * first, [round(h["loss"], 3) for h in history]
    one = train_generator(p2f, replace(config, steps=2, one_stage=True), tmp_path / "one")
    assert set(one.history[0]) == {"step", "loss", "human", "object"}
    assert one.state_dict["output.weight"].shape[0] == 231 + 9  # no eta columns out
    assert load_checkpoint(tmp_path / "multi" / CHECKPOINT)["model"]["output.weight"].shape[0] == 231 + 9 + 234


def test_text_tasks_embed_their_texts_once(release, tmp_path):
    a2i = task_dataset("a2i", release, "train")
    assert split_texts(a2i) == ["A person lifts the bat.", "A person lifts the mug."]  # "A person [action]s the [object]."
    t2i = task_dataset("t2i", release, "train")
    texts = split_texts(t2i)
    two = next(c["text"] for c in t2i.clips if c["seq_id"] == "grab/s1_mug_0")  # the clip with 2 texts
    assert len(two) == 2 and set(two) <= set(texts)
    assert texts == sorted({str(x) for c in t2i.clips for x in c["text"]})
    embedder = BagOfWordsEncoder(16)
    result = train_generator(t2i, replace(SMALL, steps=2), tmp_path, embedder=embedder)
    assert embedder.calls == [texts]  # one sorted call, before the first step
    assert result.state_dict["condition.weight"].shape == (32, 16)
    assert load_checkpoint(tmp_path / CHECKPOINT)["dims"] == {"cond_dim": 16, "seq_cond_dim": None,
                                                               "shape_dim": 64 * 3}
    with pytest.raises(ValueError, match="conditioned on text: give the sentence embedder"):
        train_generator(t2i, replace(SMALL, steps=2), tmp_path / "none")


def test_two_gloo_processes_follow_the_single_process_loss(p2f, tmp_path):
    """Same seed, same global batch of 4 (2 per process): each step's loss agrees to 1e-5
    relative (measured: within 1.2e-7; float sums in another order) and the final weights to
    1e-3 (measured 6.7e-5: Adam divides those differences by small second moments). The
    processes are forked (Linux) so that they need not import torch again."""
    config = replace(SMALL, steps=6, checkpoint_every=3)
    single = train_generator(p2f, config, tmp_path / "single")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    mp.start_processes(train_process, args=(2, port, p2f, config, tmp_path / "ddp", tmp_path), nprocs=2,
                       join=True, start_method="fork")
    ranks = [torch.load(tmp_path / f"rank{k}.pt", weights_only=True) for k in (0, 1)]
    assert [h["step"] for h in ranks[0]["history"]] == [h["step"] for h in single.history] == list(range(1, 7))
    for ours, theirs in zip(single.history, ranks[0]["history"], strict=True):
        assert theirs["loss"] == pytest.approx(ours["loss"], rel=1e-5), (ours, theirs)
    for name, value in single.state_dict.items():
        torch.testing.assert_close(ranks[0]["state_dict"][name], value, rtol=0, atol=1e-3)
        assert torch.equal(ranks[1]["state_dict"][name], ranks[0]["state_dict"][name])  # DDP keeps them equal
    assert int(load_checkpoint(tmp_path / "ddp" / CHECKPOINT)["step"]) == 6  # written by process 0


def test_dvclive_log_is_a_no_op_but_in_process_0(tmp_path, monkeypatch):
    monkeypatch.setenv("RANK", "1")
    with dvclive_log(tmp_path / "log") as log:
        log(1, {"loss": 1.0})
    assert not (tmp_path / "log").exists()
