"""The predictions file format on a SYNTHETIC release (tests/bench/scoring/conftest.py): a
round trip, and every malformed file refused naming the file and the field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.bench.scoring.predictions import (
    PredictionsError,
    read_predictions,
    write_predictions,
)
from pipeline.bench.scoring.score import ground_truth_predictions, prediction_layout


@pytest.fixture(scope="module")
def truth(release):
    return {task: ground_truth_predictions(task, release) for task in ("o2h", "p2f", "t2i")}


@pytest.mark.parametrize("task", ["o2h", "p2f", "t2i"])
def test_a_file_round_trips_byte_for_byte(release, truth, tmp_path, task):
    layout = prediction_layout(task, release)
    write_predictions(tmp_path / "a.npz", truth[task])
    back = read_predictions(tmp_path / "a.npz", layout)
    assert back.task == task and back.seq_id == truth[task].seq_id and back.text == truth[task].text
    assert np.array_equal(back.start, truth[task].start) and back.start.dtype == np.int64
    assert back.groups.keys() == truth[task].groups.keys()
    assert all(np.array_equal(back.groups[g], truth[task].groups[g]) for g in back.groups)
    assert list(zip(back.seq_id, back.start.tolist(), strict=True)) == list(layout.samples)
    write_predictions(tmp_path / "b.npz", back)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def test_the_layout_follows_the_task(release):
    o2h, p2f = prediction_layout("o2h", release), prediction_layout("p2f", release)
    assert (o2h.length, o2h.widths) == (120, {"human": 231})
    assert (p2f.length, p2f.widths) == (35, {"human": 231, "object": 9})
    assert len({s for s, _ in p2f.samples}) < len(p2f.samples)  # several windows of a clip


def arrays_of(predictions):
    out = {"format": np.int64(1), "task": np.str_(predictions.task), "seq_id": np.asarray(predictions.seq_id),
           "start": predictions.start, **predictions.groups}
    return out


def broken(arrays, change):
    out = dict(arrays)
    change(out)
    return out


def first_seq(a, value):
    a["seq_id"] = a["seq_id"].copy()
    a["seq_id"][0] = value


def first_start(a, value):
    a["start"] = a["start"].copy()
    a["start"][0] = value


def nan_human(a):
    a["human"] = a["human"].copy()
    a["human"][0, 0, 0] = np.nan


CASES = [
    ("shape", lambda a: a.update(human=a["human"][:, :119]), r"field 'human' has dtype float32 shape "
     r"\(5, 119, 231\); expected float32 \(5, 120, 231\)"),
    ("dtype", lambda a: a.update(human=a["human"].astype(np.int32)), r"field 'human' has dtype int32"),
    ("nan", nan_human, r"field 'human' holds NaN"),
    ("missing group", lambda a: a.pop("human"), r"field 'human' is missing"),
    ("extra group", lambda a: a.update(contact=np.zeros((5, 120, 234), np.float32)),
     r"field 'contact' is not part of the format; task 'o2h' predicts groups \['human'\]"),
    ("task", lambda a: a.update(task=np.str_("h2o")), r"field 'task' is 'h2o'; expected 'o2h'"),
    ("format", lambda a: a.update(format=np.int64(2)), r"field 'format' is 2; expected 1"),
    ("unknown seq_id", lambda a: first_seq(a, "grab/nowhere"),
     r"field 'seq_id' \[0\] is 'grab/nowhere', not a clip of the o2h test split"),
    ("start", lambda a: first_start(a, 7), r"field 'start' \[0\] is 7 for clip .*; its o2h samples start at \[0\]"),
    ("twice", lambda a: first_seq(a, a["seq_id"][1]), r"fields 'seq_id', 'start' \[1\]: sample .* given twice"),
    ("fewer samples", lambda a: a.update(seq_id=a["seq_id"][:4]),
     r"field 'seq_id' has dtype <U\d+ shape \(4,\); expected str \(5,\)"),
    ("start dtype", lambda a: a.update(start=a["start"].astype(np.float64)), r"field 'start' has dtype float64"),
]


@pytest.mark.parametrize("change, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_malformed_file_is_refused_naming_file_and_field(release, truth, tmp_path, change, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **broken(arrays_of(truth["o2h"]), change))
    with pytest.raises(PredictionsError, match=rf"{path}: {message}"):
        read_predictions(path, prediction_layout("o2h", release))


def test_a_missing_or_foreign_file_is_refused(release, tmp_path):
    layout = prediction_layout("o2h", release)
    with pytest.raises(PredictionsError, match=rf"{tmp_path / 'none.npz'}: no predictions file here"):
        read_predictions(tmp_path / "none.npz", layout)
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(PredictionsError, match=rf"{tmp_path / 'text.npz'}: cannot read it as an .npz"):
        read_predictions(tmp_path / "text.npz", layout)


def test_a_text_of_the_wrong_length_is_refused(release, truth, tmp_path):
    path = tmp_path / "t2i.npz"
    write_predictions(path, dataclasses.replace(truth["t2i"], text=truth["t2i"].text[:-1]))
    with pytest.raises(PredictionsError, match=rf"{path}: field 'text' has dtype <U\d+ shape \(3,\); "
                                               r"expected str \(4,\)"):
        read_predictions(path, prediction_layout("t2i", release))
