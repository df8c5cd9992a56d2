from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.text.annotations import (
    AnnotationIssue,
    TextRecord,
    annotation_files,
    clip_name,
    parse_line,
    read_file,
    read_folder,
    read_path,
)


def test_humanml3d_line_keeps_text_and_tokens():
    line = "A person lifts a box.#a/DET person/NOUN lift/VERB a/DET box/NOUN#0.0#0.0"
    rec = parse_line(line, "humanml3d", "f.txt", 3)
    assert isinstance(rec, TextRecord)
    assert rec.text == "A person lifts a box."
    assert rec.tokens[2] == ("lift", "VERB")
    assert (rec.start, rec.end, rec.whole, rec.file, rec.line) == (0.0, 0.0, True, "f.txt", 3)


def test_text_holding_a_hash_is_kept_whole():
    rec = parse_line("Box #3 is lifted#2.0#4.5", "interact", "a.csv", 1)
    assert isinstance(rec, TextRecord)
    assert (rec.text, rec.start, rec.end, rec.tokens) == ("Box #3 is lifted", 2.0, 4.5, ())


@pytest.mark.parametrize(("line", "fmt", "reason"), [
    ("no separator at all", "interact", "no '#'"),
    ("", "interact", "empty line"),
    ("text#1.0", "interact", "expected 3"),
    ("caption#tok/NOUN#0.0", "humanml3d", "expected 4"),
    ("  #1.0#2.0", "interact", "empty text"),
    ("walks#3.0#2.0", "interact", "not after start"),
    ("walks#2.0#2.0", "interact", "not after start"),
    ("walks#-1.0#2.0", "interact", "negative"),
    ("walks#0.0#0.0S", "interact", "not a number"),
    ("walks#0.0#nan", "interact", "not finite"),
    ("walks#1.0#20.0", "interact", "outside the sequence"),
])
def test_malformed_lines_are_issues_naming_file_and_line(line, fmt, reason):
    issue = parse_line(line, fmt, "clip.csv", 7, duration=10.0)
    assert isinstance(issue, AnnotationIssue)
    assert (issue.file, issue.line) == ("clip.csv", 7)
    assert reason in issue.reason
    assert str(issue).startswith("clip.csv:7: ")


def test_range_within_tolerance_of_the_end_is_kept():
    rec = parse_line("walks#1.0#10.02", "interact", "a", 1, duration=10.0)
    assert isinstance(rec, TextRecord) and rec.end == 10.02


def test_file_keeps_every_good_line_and_reports_the_rest(tmp_path: Path):
    lines = ["A person sits.#a/DET person/NOUN sit/VERB#0.0#0.0",
             "##0.0#0.0",
             "Caf\u00e9 \u2014 someone waves.  #someone/PRON wave/VERB#1.0#2.5",
             "broken line"]
    path = tmp_path / "Date01_Sub01_stool_3.txt"
    path.write_bytes(("\r\n".join(lines)).encode("utf-8"))  # CRLF, no final newline
    got = read_file(path, "humanml3d")
    assert got.n_lines == len(lines)
    assert [r.line for r in got.records] == [1, 3]
    assert [r.text for r in got.records] == [lines[0].split("#")[0], lines[2].split("#")[0]]
    assert [(i.line, i.reason) for i in got.issues] == [(2, "empty text"), (4, "no '#' (expected caption#tokens#start#end)")]
    assert all(i.file == str(path) for i in got.issues)
    assert clip_name(path) == "Date01_Sub01_stool_3"


def test_a_line_that_is_not_utf8_is_an_issue_and_the_others_are_read(tmp_path: Path):
    """Guards: one undecodable byte dropped the whole file (its other clips' texts lost)."""
    path = tmp_path / "bad.txt"
    path.write_bytes(b"ok#0.0#0.0\r\n\xff\xfe#0.0#0.0\n\xc3\xa9t\xc3\xa9#0.0#0.0\rlast#0.0#0.0")
    got = read_file(path, "interact")
    assert [(r.text, r.line) for r in got.records] == [("ok", 1), ("\u00e9t\u00e9", 3), ("last", 4)]
    assert [(i.line, i.reason) for i in got.issues] == [(2, "not UTF-8 text (invalid start byte at byte 0 of the line)")]
    assert got.n_lines == 4


def test_folder_checks_ranges_against_given_durations(tmp_path: Path):
    (tmp_path / "a_0.txt").write_text("x#tok/X#0.0#5.0\n")
    (tmp_path / "b_0.txt").write_text("y#tok/X#0.0#5.0\n")
    got = read_folder(tmp_path, durations={"a_0": 4.0})
    assert list(got) == ["a_0", "b_0"]
    assert len(got["a_0"].issues) == 1 and len(got["b_0"].records) == 1
    with pytest.raises(FileNotFoundError, match="annotation folder"):
        read_folder(tmp_path / "missing")


def test_unknown_format_names_the_choices():
    with pytest.raises(ValueError, match="humanml3d"):
        parse_line("a#0#0", "csv", "f", 1)


@pytest.mark.real
def test_all_real_behave_texts_imported_unaltered(real_dir: Path):
    folder = real_dir / "behave_texts"
    if not folder.is_dir():
        pytest.skip(f"{folder} is absent")
    files = sorted(p for p in folder.iterdir() if p.suffix == ".txt")
    got = read_folder(folder)
    assert len(got) == len(files)
    n_lines = n_records = 0
    for path in files:
        # An independent raw read: bytes split at b"\n", one trailing b"\r" dropped.
        raw = path.read_bytes().split(b"\n")
        if raw and raw[-1] == b"":
            raw.pop()
        raw = [ln.removesuffix(b"\r") for ln in raw]
        ann = got[path.stem]
        assert ann.n_lines == len(raw), path
        by_line = {r.line: r for r in ann.records}
        issue_lines = {i.line for i in ann.issues}
        assert set(by_line) | issue_lines == set(range(1, len(raw) + 1)), path
        assert not set(by_line) & issue_lines
        for line_no, rec in by_line.items():
            assert rec.text.encode("utf-8") == raw[line_no - 1].rsplit(b"#", 3)[0], (path, line_no)
        n_lines += len(raw)
        n_records += len(ann.records)
    issues = [i for a in got.values() for i in a.issues]
    print(f"\nBEHAVE texts: {len(files)} files, {n_lines} lines, {n_records} texts kept, "
          f"{len(issues)} malformed lines reported:")
    for issue in issues:
        print(f"  {Path(issue.file).name}:{issue.line}: {issue.reason}")
    assert n_records + len(issues) == n_lines


def test_unknown_suffix_and_missing_path_are_named(tmp_path: Path):
    (tmp_path / "notes.md").write_text("x")
    assert annotation_files(tmp_path) == []  # a folder's other files are not annotations
    with pytest.raises(ValueError, match="notes.md"):
        annotation_files(tmp_path / "notes.md")
    with pytest.raises(FileNotFoundError, match="absent"):
        annotation_files(tmp_path / "absent")


def test_read_path_merges_both_formats_by_clip_name(tmp_path: Path):
    (tmp_path / "Date01_Sub01_box.csv").write_text("A person lifts the box.#0.0#1.0\n")
    (tmp_path / "Date01_Sub01_box.txt").write_text("A person holds the box.#a/DET person/NOUN#0.0#0.0\nbad\n")
    got = read_path(tmp_path)
    assert list(got) == ["Date01_Sub01_box"]
    assert [r.text for r in got["Date01_Sub01_box"].records] == ["A person lifts the box.", "A person holds the box."]
    assert [(Path(i.file).suffix, i.line) for i in got["Date01_Sub01_box"].issues] == [(".txt", 2)]


def _interact_text_txt(texts: list[str]) -> bytes:
    """A per-clip ``text.txt`` as InterAct's process/process_text.py writes it: one
    ``'%s#%s#%s#%s\\r' % (text, tokens, 0.0, 0.0)`` per text, the whole ``.strip()``-ped."""
    content = "".join(f"{t}#a/DET person/NOUN#{0.0}#{0.0}\r" for t in texts)
    return content.strip().encode("utf-8")


def test_interact_text_files_with_lone_cr_line_ends(tmp_path: Path):
    """Guards: lines were split at \\n only, so InterAct's three \\r-ended texts came back as
    one record whose text held the other two lines."""
    texts = ["A person lifts the suitcase.", "Someone raises a suitcase.", "A person lifts a case."]
    path = tmp_path / "Sub01_Object01_Seg_0_suitcase_0.txt"
    path.write_bytes(_interact_text_txt(texts))
    got = read_file(path, "humanml3d")
    assert [r.text for r in got.records] == texts and not got.issues and got.n_lines == 3
    assert [r.line for r in got.records] == [1, 2, 3] and all(r.whole for r in got.records)
