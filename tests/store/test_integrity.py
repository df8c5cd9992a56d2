"""Damage in a shard is an error naming the shard, the array and the clip, never data.

Each test damages a real shard on disk the way a disk, a copy or a hand edit does and
guards what the reader did before these checks (issue 11): a missing shard file read as
zeros, flipped bytes as wrong values, a truncated file ended in MemoryError naming nothing,
overlapping or out-of-range frame ranges and a duplicate seq_id passed or ended in a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from pipeline.store import ShardIntegrityError, StageReader, StageWriter
from pipeline.store.arrays import WindowReader
from pipeline.store.tables import read_table, write_table
from tests.store.factories import make_sequences

ARRAY = "body/transl"


@pytest.fixture
def shard(tmp_path) -> tuple[Path, list]:
    """A 6-clip stage output with small shards (several shard files per array)."""
    seqs = make_sequences(6, seed=11, min_frames=120, max_frames=260)
    out = tmp_path / "markers" / "grab"
    with StageWriter(out, "markers", "grab", synthetic=True, chunk_frames=32, shard_frames=256) as w:
        w.n_input = len(seqs)
        for row, frames, statics in seqs:
            w.add_sequence(row, frames, statics)
    return out, seqs


def clip_at(out: Path, row: int) -> str:
    index = read_table(out / "sequences.parquet").to_pylist()
    return next(r["seq_id"] for r in index if r["frame_start"] <= row < r["frame_stop"])


def assert_names(err: pytest.ExceptionInfo, out: Path, array: str, clip: str) -> None:
    text = str(err.value)
    assert str(out) in text and array in text and repr(clip) in text, text
    assert (err.value.shard, err.value.clip) == (str(out), clip)


def assert_scan_and_read_fail(out: Path, match: str, first_row: int) -> None:
    """`check_shards` (what a stage runs before any work) names the clip owning the damaged
    rows; reading that clip names it as the clip being read."""
    reader = StageReader(out)  # the index itself is intact
    with pytest.raises(ShardIntegrityError, match=match) as err:
        reader.check_shards()
    clip = clip_at(out, first_row)
    assert_names(err, out, f"frames.zarr/{ARRAY}", clip)
    with pytest.raises(ShardIntegrityError, match=match) as err:
        reader.frames(clip, [ARRAY])
    assert_names(err, out, f"frames.zarr/{ARRAY}", clip)


def edit_index(out: Path, change) -> None:
    rows = read_table(out / "sequences.parquet").to_pylist()
    change(rows)
    write_table(pa.Table.from_pylist(rows, schema=read_table(out / "sequences.parquet").schema),
                out / "sequences.parquet")


def shard_file(out: Path, shard: int) -> Path:
    return out / "frames.zarr" / ARRAY / "c" / str(shard) / "0"


def test_arrays_carry_chunk_checksums_and_every_chunk(shard):
    """Guards: chunks had no checksum and all-zero chunks were left out (so a missing chunk
    could not be told from zeros)."""
    out, _ = shard
    meta = json.loads((out / "frames.zarr" / ARRAY / "zarr.json").read_text())
    inner = [c["name"] for c in meta["codecs"][0]["configuration"]["codecs"]]
    assert inner == ["bytes", "zstd", "crc32c"]
    zeros = out.parent / "zeros"
    row, frames, statics = make_sequences(1, min_frames=300, max_frames=301)[0]
    frames = {k: np.zeros_like(v) for k, v in frames.items()}
    with StageWriter(zeros, "markers", "grab", synthetic=True, chunk_frames=32, shard_frames=256) as w:
        w.add_sequence(row, frames, statics)
    reader = WindowReader(zeros / "frames.zarr" / ARRAY)
    reader.check()
    index = reader._shard_index(0, 0)
    assert (index[:, 0] != np.uint64(2**64 - 1)).all()  # zeros written, not skipped


def test_missing_shard_file_is_an_error_not_zeros(shard):
    """Guards: a deleted shard file came back as zeros (markers off by 0.9 m, stage exit 0)."""
    out, _ = shard
    shard_file(out, 1).unlink()
    assert_scan_and_read_fail(out, r"shard file c/1/0 is missing", 256)


def test_missing_chunk_inside_a_shard_is_an_error(shard):
    """Guards: a chunk missing from a shard's index read as fill value zeros."""
    out, _ = shard
    path = shard_file(out, 0)
    raw = bytearray(path.read_bytes())
    per_shard = 256 // 32
    index = np.frombuffer(bytes(raw[-(per_shard * 16 + 4):-4]), dtype="<u8").reshape(-1, 2).copy()
    index[3] = 2**64 - 1  # chunk 3 (rows 96..128) dropped from the index, crc32c made to match
    import google_crc32c

    body = index.astype("<u8").tobytes()
    raw[-(per_shard * 16 + 4):] = body + google_crc32c.value(body).to_bytes(4, "little")
    path.write_bytes(bytes(raw))
    assert_scan_and_read_fail(out, r"chunk of rows \[96, 128\) is missing", 96)


def test_flipped_bytes_fail_the_checksum(shard):
    """Guards: flipped bytes in a chunk decoded to wrong values (60 m jumps) without a word."""
    out, seqs = shard
    path = shard_file(out, 0)
    raw = bytearray(path.read_bytes())
    raw[40] ^= 0xFF  # inside the chunk data at the start of the file (chunk 1 starts later)
    path.write_bytes(bytes(raw))
    reader = StageReader(out)
    reader.check_shards()  # the shard index is intact: the damage shows when the chunk is read
    first = seqs[0][0]["seq_id"]
    with pytest.raises(ShardIntegrityError, match="crc32c checksum mismatch") as err:
        reader.frames(first, [ARRAY])
    assert_names(err, out, f"frames.zarr/{ARRAY}", first)
    other = [n for n in reader.array_names if n != ARRAY][0]
    reader.frames(first, [other])  # the other arrays of the clip still read


def test_truncated_shard_file_is_named(shard):
    """Guards: a truncated shard file gave MemoryError (offsets read from the wrong bytes)."""
    out, _ = shard
    path = shard_file(out, 1)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    assert_scan_and_read_fail(out, "c/1/0: index checksum mismatch", 256)


def test_truncated_chunk_is_named(shard):
    """Guards: a chunk cut short (its shard's index intact at the end of the file) was read
    from whatever bytes lay at its offsets."""
    out, _ = shard
    path = shard_file(out, 0)
    raw = path.read_bytes()
    index_bytes = (256 // 32) * 16 + 4
    data, index = raw[:-index_bytes], raw[-index_bytes:]
    path.write_bytes(data[:-10] + index)  # the last chunk loses its last 10 bytes
    assert_scan_and_read_fail(out, r"c/0/0: chunk of rows \[224, 256\) lies past the file's", 224)


def test_overlapping_frame_ranges_are_refused(shard):
    """Guards: two clips sharing frame rows (a hand-edited or mis-merged index) passed."""
    out, seqs = shard

    def overlap(rows):
        rows[2]["frame_start"] -= 10
        rows[2]["frame_stop"] -= 10

    edit_index(out, overlap)
    with pytest.raises(ShardIntegrityError, match=r"overlaps clip 'grab/s1_mug_lift'") as err:
        StageReader(out)
    assert_names(err, out, "frames.zarr", seqs[2][0]["seq_id"])


def test_frame_range_past_the_array_is_refused(shard):
    """Guards: a frame range past the arrays' end ended in an IndexError traceback at read."""
    out, seqs = shard

    def past(rows):
        rows[-1]["frame_start"] += 10
        rows[-1]["frame_stop"] += 10

    edit_index(out, past)
    with pytest.raises(ShardIntegrityError, match=r"runs past the array's \d+ rows") as err:
        StageReader(out)
    assert_names(err, out, "frames.zarr/", seqs[-1][0]["seq_id"])


def test_duplicate_seq_id_is_refused_by_name(shard):
    """Guards: a seq_id given twice in sequences.parquet silently shadowed the first row."""
    out, seqs = shard
    twice = seqs[0][0]["seq_id"]

    def duplicate(rows):
        rows[3]["seq_id"] = twice

    edit_index(out, duplicate)
    with pytest.raises(ShardIntegrityError, match=r"seq_id appears in rows 0 and 3") as err:
        StageReader(out)
    assert_names(err, out, "sequences.parquet", twice)


def test_a_damaged_input_stops_a_sequence_stage(shard, tmp_path):
    """Guards: with on_error skip, a damaged input chunk would be one more reject; it is not a
    bad item but a damaged shard: the stage stops, naming shard, array and clip."""
    from pipeline.exec import make_executor
    from pipeline.exec.stage_loop import SequenceResult, load_sequence, run_sequence_stage

    out, seqs = shard
    path = shard_file(out, 0)
    raw = bytearray(path.read_bytes())
    raw[40] ^= 0xFF
    path.write_bytes(bytes(raw))

    def copy(task):
        return SequenceResult(outputs=[load_sequence(task)])

    with pytest.raises(ShardIntegrityError) as err:
        run_sequence_stage(stage="resample", source="grab", in_dir=out, out_dir=tmp_path / "next", worker=copy,
                           executor=make_executor("serial", 1, False), on_error="skip")
    assert_names(err, out.resolve(), f"frames.zarr/{ARRAY}", seqs[0][0]["seq_id"])
    assert not (tmp_path / "next").exists()


def test_all_zero_statics_and_objects_are_data_not_a_missing_chunk(tmp_path):
    """Zero betas (the mean shape) and an all-zero object array are written as chunks: zarr
    skips a chunk equal to the fill value unless told not to, which read back as damage."""
    seqs = make_sequences(2, seed=3)
    out = tmp_path / "ingest" / "grab"
    with StageWriter(out, "ingest", "grab", synthetic=True) as w:
        w.n_input = len(seqs)
        for row, frames, statics in seqs:
            w.add_sequence(row, frames, {"betas": np.zeros_like(statics["betas"])})
        w.add_object("mug", {"vertices": np.zeros((4, 3), np.float32), "faces": np.array([[0, 1, 2]], np.int64)})
    reader = StageReader(out)
    reader.check_shards()
    assert not reader.static(seqs[0][0]["seq_id"], "betas").any()
    assert not reader.objects()["mug"]["vertices"].any()
