"""split@S through the real CLI on a hand-written input shard (StageWriter) of SYNTHETIC
index rows: captured clips of train and o2h held-out objects, augmented children."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from pipeline.split.assign import SPLITS
from pipeline.store import StageWriter
from schemas.split import PAPER_O2H_TEST_OBJECTS, TASKS
from tests.stages.conftest import interact, write_params

OBJECTS = ["backpack", "chairwood", "stool", "boxlarge", "yogaball"]  # the last two: o2h held out


def clip_rows(n: int) -> list[dict]:
    rows = []
    for k in range(n):
        obj = OBJECTS[k % len(OBJECTS)]
        sid = f"behave/Date0{k % 7 + 1}_Sub0{k % 5 + 1}_{obj}_{k * 300}"
        base = {"source": "behave", "subject": f"Sub0{k % 5 + 1}", "object": obj, "gender": "male",
                "body_model": "smplh", "fps": 30.0, "n_frames": 5}
        rows.append({**base, "seq_id": sid, "origin": "mocap", "parent_id": None})
        if k % 3 == 0:
            rows.append({**base, "seq_id": f"{sid}_x0", "origin": "augmented", "parent_id": sid})
    return rows


def write_input(folder: Path, rows: list[dict]) -> Path:
    with StageWriter(folder, "annotate", "behave", synthetic=True) as w:
        w.n_input = len(rows)
        for i, r in enumerate(rows):
            w.add_sequence(r, {"body/transl": np.full((5, 3), i, np.float32)})
    return folder


def run_split(tmp_path: Path, params: Path, src: Path, name: str) -> tuple[dict[str, dict], dict]:
    res = interact("split", "--source", "behave", "--in", str(src), "--out", str(tmp_path / name),
                   "--metrics", str(tmp_path / f"{name}.json"), "-p", str(params), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    rows = pq.read_table(tmp_path / name / "sequences.parquet").to_pylist()
    return {r["seq_id"]: r for r in rows}, json.loads((tmp_path / f"{name}.json").read_text())


@pytest.mark.slow  # two CLI runs, ~25 s on the shared 2-core machine
def test_splits_disjoint_object_held_out_inherited_and_stable(tmp_path: Path):
    params = write_params(tmp_path, synthetic=True)
    rows = clip_rows(60)
    got, metrics = run_split(tmp_path, params, write_input(tmp_path / "in", rows), "split")
    assert sorted(got) == sorted(r["seq_id"] for r in rows)  # every clip once, nothing lost
    held = set(PAPER_O2H_TEST_OBJECTS["behave"])
    for task in TASKS:
        col = f"split_{task}"
        assert {r[col] for r in got.values()} <= set(SPLITS)
        assert sum(metrics["counts"][task].values()) == len(rows)
        for r in got.values():  # augmented clips follow their parent: no parent test clip leaks into train
            if r["parent_id"]:
                assert r[col] == got[r["parent_id"]][col], (task, r["seq_id"])
    assert all((r["split_o2h"] == "test") == (r["object"] in held) for r in got.values())
    assert metrics["held_out_objects_without_clips"] == {"behave": ["tablesmall", "trashbin"]}
    # 60 captured clips at a 1/10 share: both splits occur (not asserted as exact counts)
    assert 0 < metrics["counts_captured"]["t2i"]["test"] < metrics["counts_captured"]["t2i"]["train"]
    assert all(r["split_a2i"] == r["split_t2i"] for r in got.values())
    print(f"\nsplit of 60 captured + 20 augmented SYNTHETIC clips: {metrics['counts']}")

    more = clip_rows(61)  # one captured clip more (and its child: k = 60 is a multiple of 3)
    again, _ = run_split(tmp_path, params, write_input(tmp_path / "in2", more), "split2")
    assert len(again) == len(got) + 2
    for sid, r in got.items():
        assert {t: again[sid][f"split_{t}"] for t in TASKS} == {t: r[f"split_{t}"] for t in TASKS}, sid


def test_official_list_decides_test_and_unmatched_names_are_reported(tmp_path: Path):
    rows = clip_rows(12)
    captured = [r["seq_id"] for r in rows if r["parent_id"] is None]
    listed = [captured[0].split("/", 1)[1], captured[5], "Date09_Sub09_nothing_0"]  # native name or seq_id
    official = tmp_path / "test_seq.txt"
    official.write_text("\n".join(listed) + "\n")
    params = write_params(tmp_path, synthetic=True)
    p = yaml.safe_load(params.read_text())
    p["split"]["official_test"] = str(official)
    params.write_text(yaml.safe_dump(p))
    got, metrics = run_split(tmp_path, params, write_input(tmp_path / "in", rows), "split")
    test = {sid for sid, r in got.items() if r["split_t2i"] == "test"}
    assert test == {captured[0], captured[0] + "_x0", captured[5]}  # k = 0 has a child, k = 5 none
    assert metrics["official_matched"] == 2 and metrics["official_unmatched_names"] == ["Date09_Sub09_nothing_0"]
