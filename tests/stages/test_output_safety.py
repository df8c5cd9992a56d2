"""What a stage will and will not overwrite, run as a user would: the real `interact` CLI in a
subprocess (issue 11).

Each test guards a fault the stages had before these checks: `--out` replaced whatever folder
it named (the user's files, the input release being read, a file), a stage ran on another
source's folder, a stage whose every item was rejected exited 0, and a damaged input shard
was read as data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.store import StageReader, StageWriter
from tests.stages.conftest import REPO, digest, interact, write_params
from tests.store.factories import make_sequences


def ingested(out: Path, source: str = "grab", n: int = 3) -> Path:
    """An ingest-stage output of ``n`` SYNTHETIC random 30 fps sequences (resample's input)."""
    with StageWriter(out, "ingest", source, synthetic=True) as w:
        for row, frames, statics in make_sequences(n, seed=2, min_frames=40, max_frames=90):
            w.n_input += 1
            row = {**row, "seq_id": row["seq_id"].replace("grab/", f"{source}/"), "source": source}
            w.add_sequence(row, {**frames, "time": np.arange(row["n_frames"]) / 30.0}, statics)
    return out


@pytest.fixture
def project(tmp_path) -> tuple[Path, Path]:
    """(params.yaml with a serial executor, an ingest output of grab)."""
    params = write_params(tmp_path, **{"executor.kind": "serial"})
    return params, ingested(tmp_path / "data" / "ingest" / "grab")


def resample(params: Path, *args: str):
    return interact("resample", "--source", "grab", "-p", str(params), *args, cwd=REPO)


def test_users_folder_as_out_survives(tmp_path, project):
    """Guards: `interact ingest/resample --out DIR` on a folder of the user's files deleted them."""
    params, src = project
    mine = tmp_path / "my-results"
    (mine / "figs").mkdir(parents=True)
    (mine / "figs" / "plot.png").write_bytes(b"\x89PNG not really")
    (mine / "paper.tex").write_text("months of work")
    before = digest(mine)
    res = resample(params, "--in", str(src), "--out", str(mine))
    assert res.returncode == 1, res.stderr
    assert "my-results: the folder holds files that no stage of this toolkit wrote" in res.stderr
    res = resample(params, "--in", str(src), "--out", str(mine), "--force")
    assert res.returncode == 1 and "--force does not replace" in res.stderr
    sources = tmp_path / "release-root"
    sources.mkdir()
    res = interact("ingest", "--source", "grab", "--in", str(sources), "--out", str(mine), "-p", str(params), cwd=REPO)
    assert res.returncode == 1 and "no stage of this toolkit wrote" in res.stderr  # before reading any item
    assert digest(mine) == before


def test_out_equal_to_or_inside_the_input_is_refused(project):
    """Guards: `--out` equal to `--in` deleted the input being read; inside it, the stage wrote
    into its own input; `--in` inside `--out` was deleted by the commit."""
    params, src = project
    before = digest(src)
    for out, why in ((src, "is the stage's input"), (src / "again", "lies inside the stage's input"),
                     (src.parent, "contains the stage's input")):
        res = resample(params, "--in", str(src), "--out", str(out), "--force")
        assert res.returncode == 1, res.stderr
        assert why in res.stderr, res.stderr
    assert digest(src) == before
    assert len(StageReader(src).seq_ids) == 3


def test_a_file_in_place_of_out_is_refused(tmp_path, project):
    """Guards: a file where `--out` pointed was replaced by the stage's folder."""
    params, src = project
    target = tmp_path / "results.csv"
    target.write_text("a,b\n1,2\n")
    res = resample(params, "--in", str(src), "--out", str(target), "--force")
    assert res.returncode == 1 and "results.csv: is a file, not a folder" in res.stderr
    assert target.read_text() == "a,b\n1,2\n"


def test_rerun_needs_no_force_and_force_replaces_another_stages_output(tmp_path, project):
    """Guards: the rules must keep the normal rerun working (same stage and source) and let
    --force replace an output of another stage, which a plain run refuses."""
    params, src = project
    out = tmp_path / "data" / "resample" / "grab"
    for _ in range(2):  # the second run replaces its own previous output
        res = resample(params, "--in", str(src))
        assert res.returncode == 0, res.stderr
        assert f"resample grab: 3 in, 3 out, 0 rejected -> {out}" in res.stderr
    assert res.stderr.count(" in, ") == 1  # one counts line, no second summary
    other = ingested(tmp_path / "elsewhere", n=2)
    res = resample(params, "--in", str(src), "--out", str(other))
    assert res.returncode == 1 and "holds the output of ingest grab, not of resample grab" in res.stderr
    assert StageReader(other).manifest().stage == "ingest"
    res = resample(params, "--in", str(src), "--out", str(other), "--force")
    assert res.returncode == 0, res.stderr
    m = StageReader(other).manifest()
    assert m.stage == "resample" and m.n_input == m.n_sequences + m.n_rejected == 3


def test_input_of_another_source_is_refused(project):
    """Guards: `--source behave` on grab's folder wrote grab's clips as a behave output."""
    params, src = project
    res = interact("resample", "--source", "behave", "--in", str(src), "-p", str(params), cwd=REPO)
    assert res.returncode == 1
    assert "names source 'grab', but the stage runs for source 'behave'" in res.stderr, res.stderr


def test_every_item_rejected_exits_1_with_the_reason(tmp_path):
    """Guards: a stage whose every item was rejected (a broken set-up) exited 0 and left an
    empty shard for the next stage."""
    params = write_params(tmp_path, **{"executor.kind": "serial", "resample.min_frames": 1000})
    src = ingested(tmp_path / "data" / "ingest" / "grab")
    res = resample(params, "--in", str(src))
    assert res.returncode == 1, res.stderr
    assert "resample grab: 3 in, 0 out, 3 rejected" in res.stderr  # the ledger: 3 = 0 + 3
    text = " ".join(res.stderr.split())
    assert "Most common reason (3 of 3), e.g.: piece of" in text and "shorter than resample.min_frames" in text
    assert not (tmp_path / "data" / "resample" / "grab").exists()


def test_damaged_input_shard_stops_the_stage(project):
    """Guards: flipped bytes in an input chunk were resampled as motion (exit 0, wrong values)."""
    params, src = project
    shard = src / "frames.zarr" / "body" / "transl" / "c" / "0" / "0"
    raw = bytearray(shard.read_bytes())
    raw[20] ^= 0xFF
    shard.write_bytes(bytes(raw))
    res = resample(params, "--in", str(src))
    assert res.returncode == 1
    text = " ".join(res.stderr.split())
    assert f"{src.resolve()}: frames.zarr/body/transl, clip 'grab/s0_mug_lift'" in text, res.stderr
    assert "crc32c checksum mismatch" in text
