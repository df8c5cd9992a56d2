from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import signal
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr

from pipeline.store import ContractError, SchemaVersionError, StageReader, StageWriter
from pipeline.store.arrays import WindowReader
from schemas.shards import SCHEMA_KEY
from tests.store.factories import make_sequences


def write(out: Path, seqs, shard_frames: int = 512, chunk_frames: int = 64) -> None:
    with StageWriter(out, "ingest", "grab", synthetic=True,
                     chunk_frames=chunk_frames, shard_frames=shard_frames) as w:
        w.n_input = len(seqs) + 1
        for row, frames, statics in seqs:
            w.add_sequence(row, frames, statics)
        w.add_static("v_template/s0", np.arange(30, dtype=np.float32).reshape(10, 3))
        w.add_object("mug", {"vertices": np.ones((8, 3), np.float32),
                             "faces": np.arange(36, dtype=np.int64).reshape(12, 3) % 8},
                     attrs={"watertight": True})
        w.reject("grab/s9_broken", "missing key 'body'", file="s9/broken.npz", field="body")


def tree_digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_round_trip_every_array_and_column(tmp_path, sequences):
    out = tmp_path / "ingest" / "grab"
    write(out, sequences)
    r = StageReader(out)
    assert r.seq_ids == [row["seq_id"] for row, _, _ in sequences]
    start = 0
    for row, frames, statics in sequences:
        got = r.row(row["seq_id"])
        for key, value in row.items():
            assert got[key] == value, key
        assert (got["frame_start"], got["frame_stop"]) == (start, start + row["n_frames"])
        start += row["n_frames"]
        arrays = r.frames(row["seq_id"])
        assert set(arrays) == set(frames)
        for name, value in frames.items():
            assert arrays[name].dtype == np.float32 and arrays[name].shape == value.shape
            np.testing.assert_array_equal(arrays[name], value)
        np.testing.assert_array_equal(r.static(row["seq_id"], "betas"), statics["betas"])
    assert r.statics()["v_template/s0"].shape == (10, 3)
    obj = r.objects()["mug"]
    assert obj["faces"].dtype == np.int64 and obj["vertices"].shape == (8, 3)
    rejects = r.rejects().to_pylist()
    assert rejects == [{"stage": "ingest", "item": "grab/s9_broken", "reason": "missing key 'body'",
                        "file": "s9/broken.npz", "field": "body"}]
    m = r.manifest()
    assert (m.n_input, m.n_sequences, m.n_rejected) == (len(sequences) + 1, len(sequences), 1)
    assert m.n_input == m.n_sequences + m.n_rejected
    assert m.n_frames == start and m.synthetic


def test_window_reads_touch_only_needed_chunks(tmp_path, sequences):
    out = tmp_path / "s"
    write(out, sequences, shard_frames=256, chunk_frames=32)
    r = StageReader(out)
    row, frames, _ = sequences[2]
    got = r.frames(row["seq_id"], ["body/body_pose"], start=40, stop=140)["body/body_pose"]
    np.testing.assert_array_equal(got, frames["body/body_pose"][40:140])
    reader = r._readers["body/body_pose"]
    lo = r.row(row["seq_id"])["frame_start"] + 40
    expected_chunks = (lo + 100 - 1) // 32 - lo // 32 + 1
    assert reader.chunks_read == expected_chunks
    assert set(r._readers) == {"body/body_pose"}  # other arrays never opened


def test_window_reader_matches_zarr_everywhere(tmp_path):
    seqs = make_sequences(6, seed=3)
    out = tmp_path / "s"
    write(out, seqs, shard_frames=128, chunk_frames=32)
    path = out / "frames.zarr" / "body" / "left_hand_pose"
    fast, ref = WindowReader(path), zarr.open_array(str(path), mode="r")
    assert fast._fast
    rng = np.random.default_rng(0)
    n = ref.shape[0]
    for _ in range(50):
        a = int(rng.integers(0, n))
        b = int(rng.integers(a, n + 1))
        np.testing.assert_array_equal(fast.read(a, b), ref[a:b])


def test_same_data_gives_identical_bytes(tmp_path):
    a, b = tmp_path / "a" / "x", tmp_path / "b" / "x"
    write(a, make_sequences(5, seed=7))
    write(b, make_sequences(5, seed=7))
    da, db = tree_digest(a), tree_digest(b)
    assert len(da) > 10 and da == db


def test_bad_sequence_names_the_field(tmp_path, sequences):
    row, frames, statics = sequences[0]
    frames = dict(frames)
    frames["body/body_pose"] = frames["body/body_pose"][:, :20]
    with pytest.raises(ContractError, match=r"grab/s0_mug_lift.*'body/body_pose'.*expected"):
        write(tmp_path / "bad", [(row, frames, statics)])
    assert not (tmp_path / "bad").exists()
    nan = {k: v.copy() for k, v in sequences[1][1].items()}
    nan["body/transl"][3, 0] = np.nan
    with pytest.raises(ContractError, match="NaN"):
        write(tmp_path / "bad", [(sequences[1][0], nan, sequences[1][2])])


def test_version_mismatch_is_refused(tmp_path, sequences):
    out = tmp_path / "s"
    write(out, sequences)
    table = pq.read_table(out / "sequences.parquet")
    meta = dict(table.schema.metadata)
    meta[SCHEMA_KEY.encode()] = b"2.0"
    pq.write_table(table.replace_schema_metadata(meta), out / "sequences.parquet")
    with pytest.raises(SchemaVersionError, match=r"sequences.parquet: written with data-contract schema 2.0"):
        StageReader(out)


def test_zarr_version_mismatch_is_refused(tmp_path, sequences):
    out = tmp_path / "s"
    write(out, sequences)
    meta_path = out / "frames.zarr" / "zarr.json"
    meta = json.loads(meta_path.read_text())
    meta["attributes"][SCHEMA_KEY] = "0.3"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(SchemaVersionError, match=r"frames.zarr: written with data-contract schema 0.3"):
        StageReader(out)


def _slow_writer(out: str, ready) -> None:
    seqs = make_sequences(3, seed=1)
    with StageWriter(out, "ingest", "grab", synthetic=True) as w:
        for row, frames, statics in seqs:
            w.add_sequence(row, frames, statics)
        ready.set()
        time.sleep(60)  # killed here, mid-write


@pytest.mark.parametrize("previous", [False, True])
def test_killed_writer_leaves_previous_output_or_none(tmp_path, previous):
    out = tmp_path / "ingest" / "grab"
    if previous:
        write(out, make_sequences(2, seed=5))
        before = tree_digest(out)
    ctx = mp.get_context("spawn")
    ready = ctx.Event()
    proc = ctx.Process(target=_slow_writer, args=(str(out), ready))
    proc.start()
    assert ready.wait(60), "writer never got going"
    os.kill(proc.pid, signal.SIGKILL)
    proc.join()
    if previous:
        assert tree_digest(out) == before
        assert len(StageReader(out).seq_ids) == 2
    else:
        assert not out.exists()
    # the next run cleans the dead run's temporary folder and writes normally
    write(out, make_sequences(3, seed=1))
    assert len(StageReader(out).seq_ids) == 3
    assert [p.name for p in out.parent.iterdir()] == ["grab"]


def test_stage_columns_keep_their_type_and_extra_tables_land_with_the_commit(tmp_path, sequences):
    rows, frames, statics = sequences[0]
    out = tmp_path / "typed"
    texts = pa.table({"seq_id": [rows["seq_id"]], "text": ["a person lifts the box"]})
    with StageWriter(out, "annotate", "grab", synthetic=True) as w:
        w.add_sequence({**rows, "text_rephrased": [], "parent_id": None}, frames, statics)
        w.add_table("texts.parquet", texts)
        with pytest.raises(ContractError, match="sequences.parquet"):
            w.add_table("sequences.parquet", texts)
    index = pq.read_table(out / "sequences.parquet")
    assert index.schema.field("text_rephrased").type == pa.list_(pa.string())  # not list<null>
    assert index.schema.field("parent_id").type == pa.string()
    assert pq.read_table(out / "texts.parquet").column("text").to_pylist() == ["a person lifts the box"]
