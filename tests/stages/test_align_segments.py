"""align cuts clips at user segment annotations (InterAct CSV and HumanML3D text files),
on the SYNTHETIC GRAB fixture sequences of the clean build."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from pipeline.store import StageReader
from pipeline.store.tables import read_table
from tests.stages.conftest import REPO, interact, write_params


@pytest.mark.slow
def test_clips_cut_at_annotated_segments(clean_build, tmp_path):
    resampled = StageReader(clean_build / "data" / "resample" / "grab")
    seq_a, seq_b, seq_c = resampled.seq_ids
    name_a, name_b = seq_a.split("/", 1)[1], seq_b.split("/", 1)[1]
    duration_a = resampled.row(seq_a)["n_frames"] / 30.0
    folder = tmp_path / "annotations"
    folder.mkdir()
    csv = folder / f"{name_a}.csv"
    csv.write_text(
        "a person walks to the table#0.5#2.0\n"
        "a person picks up the mug#1.0#3.5\n"
        "a person drinks from a mug#0.0#0.0\n"  # whole sequence: no cut
        "no separator on this line\n"  # malformed
        f"a person leaves#{duration_a + 5:.1f}#{duration_a + 9:.1f}\n"  # outside the sequence
    )
    txt = folder / f"{name_b}.txt"
    txt.write_text(
        "a person lifts a cube#a/DET person/NOUN lift/VERB a/DET cube/NOUN#1.0#2.0\n"
        "someone raises a cube#someone/PRON raise/VERB a/DET cube/NOUN#1.0#2.0\n"  # paraphrase: same clip
        "a person holds a cube#a/DET person/NOUN hold/VERB#one#2.0\n"  # malformed time
    )
    (folder / f"{name_b}_0.txt").write_text("per-clip file#a/DET#0.0#0.0\n")  # names no sequence: not cut at

    params = write_params(tmp_path, **{"executor.kind": "serial"})
    raw = yaml.safe_load(params.read_text())
    raw["body_models"]["root"] = str(clean_build / "bodies")
    raw["sources"]["grab"]["annotations"] = str(folder)
    params.write_text(yaml.safe_dump(raw))
    out = tmp_path / "align"
    res = interact("align", "--source", "grab", "--in", str(clean_build / "data" / "resample" / "grab"),
                   "--out", str(out), "-p", str(params), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "2 annotation files name a sequence; 4 segments, 3 lines skipped" in res.stderr

    aligned = StageReader(out)
    rows = {sid: aligned.row(sid) for sid in aligned.seq_ids}
    got = sorted((r["sequence"], r["clip_start"], r["clip_stop"], r["segment"]) for r in rows.values())
    even = StageReader(clean_build / "data" / "align" / "grab")  # the same sequences without annotations
    n_c = resampled.row(seq_c)["n_frames"]
    assert got == sorted([
        (seq_a, 15, 60, f"{csv}:1"), (seq_a, 30, 105, f"{csv}:2"),
        (seq_b, 30, 60, f"{txt}:1"),
        *[(seq_c, even.row(s)["clip_start"], even.row(s)["clip_stop"], "") for s in even.seq_ids
          if even.row(s)["sequence"] == seq_c],
    ])
    assert any(r["clip_stop"] == n_c for r in rows.values() if r["sequence"] == seq_c)
    for sid, r in rows.items():
        assert r["n_frames"] == r["clip_stop"] - r["clip_start"]
        # a clip holds exactly its sequence's aligned frames [clip_start, clip_stop)
        whole = next(s for s in even.seq_ids if even.row(s)["sequence"] == r["sequence"]
                     and even.row(s)["clip_start"] <= r["clip_start"] and r["clip_stop"] <= even.row(s)["clip_stop"])
        lo = r["clip_start"] - even.row(whole)["clip_start"]
        np.testing.assert_array_equal(aligned.frames(sid)["body/transl"],
                                      even.frames(whole)["body/transl"][lo:lo + r["n_frames"]])

    # annotation lines are no input items: apart from rejects.parquet, whose ledger they would break
    assert aligned.rejects().num_rows == 0 and aligned.manifest().n_rejected == 0
    rejects = {r["item"]: r["reason"] for r in read_table(out / "annotation_rejects.parquet").to_pylist()}
    assert set(rejects) == {f"{csv}:4", f"{csv}:5", f"{txt}:3"}
    assert "no '#'" in rejects[f"{csv}:4"]
    assert "outside the sequence" in rejects[f"{csv}:5"]
    assert "start time 'one' is not a number" in rejects[f"{txt}:3"]
    assert all(reason.startswith("annotation line skipped: ") for reason in rejects.values())
