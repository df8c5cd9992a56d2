"""A damaged shard from a previous stage (the resample output align reads): a truncated frame
chunk, a garbled sequences.parquet, flipped bytes in a statics or object array, an object's
chunk file deleted. The next stage stops before any work naming the folder, the file and
what is wrong (`ShardIntegrityError`: damage is never read as data), writes nothing and keeps
its previous output; once the shard is rebuilt the stage writes every clip.

Guards: a garbled sequences.parquet ended align in a pyarrow traceback; flipped bytes in
statics.zarr in a zstd traceback; in objects.zarr (no checksum there) they were read as the
object's vertices, exit 0; a deleted object chunk was never checked (zarr reads a missing chunk
as its fill value, zeros)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.faults.conftest import (
    N_SEQ,
    SEQ_IDS,
    SOURCE,
    copy_output,
    fault_params,
    ledger,
    run_stage,
)
from tests.stages.conftest import digest


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def garble(path: Path) -> None:
    raw = bytearray(path.read_bytes())
    middle = len(raw) // 2
    raw[middle:middle + 16] = bytes(16)
    path.write_bytes(bytes(raw))


def flip(path: Path) -> None:
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))


DAMAGE = {  # file under the resample output -> (damage, what the message says after the folder)
    "frames.zarr/body/body_pose/c/0/0/0": (truncate, f"frames.zarr/body/body_pose, clip '{SEQ_IDS[0]}': shard file "
                                                     "c/0/0/0: index checksum mismatch (file truncated or changed)"),
    "sequences.parquet": (garble, "sequences.parquet: not a readable Parquet file"),
    "statics.zarr/betas/c/0/0": (flip, "statics.zarr/betas: unreadable"),
    "objects.zarr/ball/vertices/c/0/0": (flip, "objects.zarr/ball/vertices: unreadable"),
    "objects.zarr/can/faces/c/0/0": (Path.unlink, "objects.zarr/can/faces: unreadable (ValueError: its chunk file is "
                                                  "missing)"),
}


@pytest.mark.parametrize("damaged", sorted(DAMAGE))
def test_the_next_stage_names_the_damaged_file_and_keeps_its_output(chain, tmp_path, body_models_root, damaged):
    params = fault_params(tmp_path, body_models_root)
    src = copy_output(chain, "resample", tmp_path / "resample")
    out = copy_output(chain, "align", tmp_path / "align")  # align's previous output
    before = digest(out)
    damage, says = DAMAGE[damaged]
    damage(src / damaged)
    res = run_stage("align", params, src, out)
    assert res.returncode == 1, res.stderr[-3000:]
    text = " ".join(res.stderr.split())
    assert f"error: {src}: {says}" in text, text[-3000:]
    assert "The shard is damaged: rebuild it" in text and "Traceback" not in text
    assert digest(out) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".align")]


def test_rebuilt_the_shard_passes_every_clip_on(chain, tmp_path, body_models_root):
    params = fault_params(tmp_path, body_models_root)
    src = copy_output(chain, "resample", tmp_path / "resample")
    truncate(src / "frames.zarr" / "body" / "transl" / "c" / "0" / "0")
    out = tmp_path / "align"
    assert run_stage("align", params, src, out).returncode == 1 and not out.exists()
    shutil.rmtree(src)
    ingest = copy_output(chain, "ingest", tmp_path / "ingest")
    assert run_stage("resample", params, ingest, src).returncode == 0  # the shard rebuilt
    res = run_stage("align", params, src, out)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"align {SOURCE}: {N_SEQ} in, {N_SEQ} out, 0 rejected" in res.stderr
    ledger(src, out)
