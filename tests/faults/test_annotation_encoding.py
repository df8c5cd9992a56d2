"""An annotation file with a line that is not UTF-8 (sources.grab.annotations: one InterAct
``text#start#end`` file per sequence), read by align (which cuts clips at the segments) and
by annotate (which attaches the texts).

Guards: one undecodable byte dropped its whole file (`split_lines` decoded the file at once),
so the clip lost the texts of its good lines too. Now only that line is skipped, named by
file and line, in align's output and in annotate's text_rejects.parquet; every clip keeps
its texts, the broken file's good lines included."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.store.tables import read_table
from tests.faults.conftest import (
    N_SEQ,
    SEQ_IDS,
    SOURCE,
    fault_params,
    ledger,
    run_stage,
    stage_output,
)

TEXTS = {sid: f"a person lifts the {sid.split('_')[1]}" for sid in SEQ_IDS}
BROKEN = SEQ_IDS[1]


def _annotations(folder: Path) -> Path:
    folder.mkdir()
    for sid, text in TEXTS.items():
        lines = [f"{text}#0.0#1.0".encode()]
        if sid == BROKEN:
            lines += [b"a person thr\xf6ws the ball#0.0#1.0", f"{text} again#0.0#0.0".encode()]  # Latin-1, then good
        (folder / f"{sid.split('/', 1)[1]}.csv").write_bytes(b"\n".join(lines) + b"\n")
    return folder


@pytest.mark.slow
def test_a_line_that_is_not_utf8_is_named_and_every_clip_keeps_its_texts(chain, tmp_path, body_models_root):
    annotations = _annotations(tmp_path / "annotations")
    broken = f"{annotations / BROKEN.split('/', 1)[1]}.csv:2"
    params = fault_params(tmp_path, body_models_root,
                          sources={SOURCE: {"root": str(tmp_path / "sources" / SOURCE), "annotations": str(annotations)}})
    src, aligned = stage_output(chain, "resample"), tmp_path / "align"
    res = run_stage("align", params, src, aligned)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"align {SOURCE}: {N_SEQ} annotation files name a sequence; {N_SEQ} segments, 1 lines skipped" in res.stderr
    reader, rejects = ledger(src, aligned)
    assert not rejects  # the line is no input item: it is in annotation_rejects.parquet
    (line,) = read_table(aligned / "annotation_rejects.parquet").to_pylist()
    assert (line["item"], line["reason"]) == (
        broken, "annotation line skipped: " f"{broken}: not UTF-8 text (invalid start byte at byte 12 of the line)")
    assert sorted(r["segment"].rsplit(":", 1)[-1] for r in reader.index.to_pylist()) == ["1"] * N_SEQ
    # annotate: every clip keeps its texts; the broken line is in text_rejects.parquet
    out = tmp_path / "annotate"
    res = run_stage("annotate", params, aligned, out, "--metrics", str(tmp_path / "annotate.json"))
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"annotation line skipped {broken}: not UTF-8 text" in " ".join(res.stderr.split())
    reader, rejects = ledger(aligned, out)
    assert not rejects and reader.manifest().n_sequences == N_SEQ
    texts = {row["seq_id"].rsplit("_", 1)[0]: row["text"] for row in reader.index.to_pylist()}
    for sid, text in TEXTS.items():
        assert text in texts[sid], (sid, texts[sid])
    assert f"{TEXTS[BROKEN]} again" in texts[BROKEN]  # the line after the broken one
    (bad,) = read_table(out / "text_rejects.parquet").to_pylist()
    assert bad["item"] == broken and bad["reason"].startswith("not UTF-8 text")
