"""Which folders a stage may replace, the input's source, and a stage that rejects everything.

Each test guards a fault of the store before these checks (issue 11): `atomic_dir` replaced
whatever folder it was given, and a writer that rejected every item committed an empty shard.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from pipeline.store import (
    InputSourceError,
    NothingWritten,
    OutputDirError,
    StageReader,
    StageWriter,
    check_output_dir,
)
from pipeline.store.atomic import atomic_dir
from tests.store.factories import make_sequences


def digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def write(out: Path, stage: str = "ingest", source: str = "grab", n: int = 2, **kw) -> None:
    with StageWriter(out, stage, source, synthetic=True, **kw) as w:
        for row, frames, statics in make_sequences(n, seed=4):
            w.n_input += 1
            w.add_sequence(row, frames, statics)


@pytest.fixture
def user_folder(tmp_path) -> Path:
    folder = tmp_path / "thesis"
    (folder / "chapters").mkdir(parents=True)
    (folder / "chapters" / "one.tex").write_text("my own work")
    (folder / "notes.txt").write_text("do not lose")
    return folder


def test_writer_refuses_a_folder_of_the_users_files_before_any_work(user_folder):
    """Guards: StageWriter/atomic_dir replaced a non-empty folder it did not write (the user's
    files were deleted on commit)."""
    before = digest(user_folder)
    with pytest.raises(OutputDirError, match=r"thesis: the folder holds files that no stage") as err:
        StageWriter(user_folder, "ingest", "grab", synthetic=True)
    assert "--force does not replace" in str(err.value)
    with pytest.raises(OutputDirError, match="no stage"):
        check_output_dir(user_folder, "ingest", "grab", force=True)  # force never replaces it
    assert digest(user_folder) == before


def test_a_file_in_place_of_the_output_is_refused(tmp_path):
    """Guards: a file where the output folder should be was replaced by the stage's folder."""
    target = tmp_path / "out"
    target.write_text("a file")
    for force in (False, True):
        with pytest.raises(OutputDirError, match=r"out: is a file, not a folder"):
            check_output_dir(target, "ingest", "grab", force=force)
    assert target.read_text() == "a file"


def test_output_equal_to_inside_or_around_the_input_is_refused(tmp_path):
    """Guards: --out equal to --in deleted the release the stage was reading; inside it, the
    output was written into the input; around it, the commit deleted the input."""
    release = tmp_path / "release"
    write(release)
    before = digest(release)
    cases = {release: "is the stage's input", release / "sub": "lies inside the stage's input",
             tmp_path: "contains the stage's input"}
    for out, why in cases.items():
        with pytest.raises(OutputDirError, match=why):
            StageWriter(out, "ingest", "grab", synthetic=True, inputs=[release], force=True)
    link = tmp_path / "link"
    link.symlink_to(release)  # the same folder under another name
    with pytest.raises(OutputDirError, match="is the stage's input"):
        check_output_dir(link, "ingest", "grab", inputs=[release])
    assert digest(release) == before


def test_rerun_into_own_output_works_and_force_replaces_only_our_outputs(tmp_path, user_folder):
    """Guards: the rules above must not stop the normal rerun (same stage and source), and
    --force replaces another stage's output but nothing else."""
    out = tmp_path / "resample" / "grab"
    write(out, "resample", "grab", n=2)
    write(out, "resample", "grab", n=3)  # the same stage again: no --force needed
    assert len(StageReader(out).seq_ids) == 3
    with pytest.raises(OutputDirError, match=r"holds the output of resample grab, not of align grab.*--force"):
        write(out, "align", "grab")
    with pytest.raises(OutputDirError, match=r"output of resample grab, not of resample behave"):
        write(out, "resample", "behave")
    assert StageReader(out).manifest().stage == "resample"
    write(out, "align", "grab", force=True)
    assert StageReader(out).manifest().stage == "align"
    empty = tmp_path / "empty"
    empty.mkdir()
    write(empty)
    assert len(StageReader(empty).seq_ids) == 2


def test_folder_outputs_without_a_contract_are_marked_as_ours(tmp_path):
    """Guards: the card, release and synth folders carry no stage manifest of their own; the
    mark atomic_dir leaves lets their stage rerun there, and another stage not replace them."""
    target = tmp_path / "card"
    for text in ("first", "second"):
        with atomic_dir(target, stage="card") as tmp:
            (tmp / "index.html").write_text(text)
    assert (target / "index.html").read_text() == "second"
    with pytest.raises(OutputDirError, match="output of card, not of release"), atomic_dir(target, stage="release"):
        pass
    assert (target / "index.html").read_text() == "second"


def test_input_of_another_source_is_refused(tmp_path):
    """Guards: a stage run with --source behave on grab's folder wrote grab's clips as behave."""
    out = tmp_path / "ingest" / "grab"
    write(out)
    with pytest.raises(InputSourceError, match=r"names source 'grab', but the stage runs for source 'behave'"):
        StageReader(out, source="behave")
    assert len(StageReader(out, source="grab").seq_ids) == 2


def test_every_item_rejected_commits_nothing_and_names_the_common_reason(tmp_path):
    """Guards: a writer whose every item was rejected (e.g. body models missing) committed an
    empty shard and the stage exited 0; the next stages then ran on nothing."""
    out = tmp_path / "ingest" / "grab"
    write(out, n=2)
    before = digest(out)
    with pytest.raises(NothingWritten) as err, StageWriter(out, "ingest", "grab", synthetic=True) as w:
        w.n_input = 4
        for i in range(3):  # the same reason, naming another file each time
            w.reject(f"grab/s{i}", f"body model not found: models/s{i}/SMPLX_MALE.npz")
        w.reject("grab/s3", "missing key 'body'")
    e = err.value
    assert e.n_input == e.n_out + e.n_rejected == 4
    assert "4 in, 0 out, 4 rejected" in str(e)
    assert "Most common reason (3 of 4), e.g.: body model not found" in str(e) and "1 other kind" in str(e)
    assert digest(out) == before  # the previous output is kept
    assert sorted(p.name for p in out.parent.iterdir()) == ["grab"]  # no temporary folder left
    survivors = tmp_path / "partial"
    with StageWriter(survivors, "ingest", "grab", synthetic=True) as w:
        row, frames, statics = make_sequences(1)[0]
        w.n_input = 2
        w.add_sequence(row, frames, statics)
        w.reject("grab/bad", "missing key 'body'")
    m = StageReader(survivors).manifest()
    assert m.n_input == m.n_sequences + m.n_rejected == 2


def test_refusals_cross_a_process_pool():
    """Guards: a refusal raised in a worker reaches the stage with its message (pickling)."""
    import pickle

    from pipeline.store import ShardIntegrityError

    for err in (NothingWritten("ingest", "grab", "out", 2, {"x": 2}),
                ShardIntegrityError("data/a", "frames.zarr/body/transl", "grab/s0", "bad"),
                OutputDirError("out: no")):
        again = pickle.loads(pickle.dumps(err))
        assert type(again) is type(err) and str(again) == str(err)
