from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.text.attach import (
    ClipText,
    clip_texts,
    parse_segment,
    read_annotations,
    source_texts,
    synthetic_texts,
    user_texts,
)


def clip(seq_id: str, start: int, stop: int, segment: str = "", **kw) -> dict:
    seq = kw.pop("sequence", seq_id.rsplit("_", 1)[0])
    return {"seq_id": seq_id, "object": "box", "sequence": seq, "clip_start": start, "clip_stop": stop,
            "n_frames": stop - start, "segment": segment, "origin": "mocap", "parent_id": None, **kw}


@pytest.fixture
def csv_file(tmp_path: Path) -> Path:
    path = tmp_path / "ann" / "Date01_Sub01_box.csv"
    path.parent.mkdir()
    path.write_text("A person lifts the box.#0.0#1.0\n"
                    "A person puts the box down.#1.0#2.0\n"
                    "no hash here\n"
                    "A person handles a box.#0.0#0.0\n"
                    "A person kicks the box.#5.0#6.0\n")
    return path


def test_segments_whole_lines_and_unmatched_lines(csv_file: Path):
    rows = [clip("behave/Date01_Sub01_box_0", 0, 30, f"{csv_file}:1"),
            clip("behave/Date01_Sub01_box_30", 30, 60, f"{csv_file}:2")]
    ann, formats = read_annotations(csv_file.parent)
    got, unmatched = user_texts(rows, ann, formats)
    assert [t.text for t in got["behave/Date01_Sub01_box_0"]] == ["A person lifts the box.", "A person handles a box."]
    assert [t.text for t in got["behave/Date01_Sub01_box_30"]] == ["A person puts the box down.",
                                                                   "A person handles a box."]
    assert {t.origin for ts in got.values() for t in ts} == {"user"}
    assert [(i.line, "no '#'" in i.reason) for i in ann.issues] == [(3, True)]
    assert [i.line for i in unmatched] == [5] and "outside the sequence's clips" in unmatched[0].reason
    assert all(i.file == str(csv_file) for i in ann.issues + unmatched)


def test_segment_found_by_frames_when_align_wrote_no_segment(csv_file: Path):
    rows = [clip("behave/Date01_Sub01_box_0", 0, 30), clip("behave/Date01_Sub01_box_30", 30, 61)]
    got, unmatched = user_texts(rows, *read_annotations(csv_file))
    assert got["behave/Date01_Sub01_box_30"][0].line == 2  # [30, 61) is within one frame of [30, 60)
    assert [i.line for i in unmatched] == [5]


def test_humanml3d_file_names_its_clip(tmp_path: Path):
    path = tmp_path / "Date02_Sub02_ball_0.txt"
    path.write_text("A person kicks the ball.#a/DET person/NOUN kick/VERB the/DET ball/NOUN#0.0#0.0\n")
    rows = [clip("behave/Date02_Sub02_ball_0", 0, 30), clip("behave/Date02_Sub02_ball_30", 30, 60)]
    got, unmatched = user_texts(rows, *read_annotations(path))
    assert list(got) == ["behave/Date02_Sub02_ball_0"] and not unmatched
    assert got["behave/Date02_Sub02_ball_0"][0].origin == "humanml3d"
    assert ("kick", "VERB") in got["behave/Date02_Sub02_ball_0"][0].tokens


def test_order_dedup_and_inheritance():
    rows = [clip("omomo/a_0", 0, 30, text=["Same text.", "Own text."]),
            clip("omomo/a_0_x0", 0, 30, origin="augmented", parent_id="omomo/a_0", text=["Other."]),
            clip("omomo/b_0_x0", 0, 30, origin="augmented", parent_id="omomo/b_0", text=["Orphan text."])]
    user = {"omomo/a_0": [ClipText("User text.", "user", "f.csv", 1)]}
    synthetic = {"omomo/a_0": [ClipText("Same text.", "synthetic")]}
    got, repeats = clip_texts(rows, user, {r["seq_id"]: source_texts(r) for r in rows}, synthetic)
    assert [(t.text, t.origin) for t in got["omomo/a_0"]] == [("User text.", "user"), ("Same text.", "source"),
                                                             ("Own text.", "source")]
    assert repeats == 1
    assert got["omomo/a_0_x0"] == got["omomo/a_0"]  # the child's own copy of the text column is not used
    assert [t.text for t in got["omomo/b_0_x0"]] == ["Orphan text."]  # parent filtered out: its own columns


def test_synthetic_texts_matched_by_native_file(tmp_path: Path):
    root = tmp_path / "chairs"
    shared = ["AHOI_Data/DATA_FOLDER/img_name.npy"]
    truth = [{"clip_name": "0001", "files": shared, "text": ["A person sits on the chair."]},
             {"clip_name": "0002", "files": shared, "text": ["A person sits on the armchair."]},
             {"clip_name": "s1/mug", "files": ["grab/s1/mug.npz"], "text": ["A person drinks from the mug."]}]
    rows = [clip("chairs/0002_0", 0, 30, sequence="chairs/0002", file=f"{root}/{shared[0]}#0002"),
            clip("grab/s1_mug_0", 0, 30, sequence="grab/s1_mug", file=f"{root}/grab/s1/mug.npz"),
            clip("chairs/9_0", 0, 30, sequence="chairs/9", file=f"{root}/{shared[0]}#0009")]
    got = synthetic_texts(rows, truth, root)
    assert {k: [t.text for t in v] for k, v in got.items()} == {
        "chairs/0002_0": ["A person sits on the armchair."], "grab/s1_mug_0": ["A person drinks from the mug."]}
    assert all(t.origin == "synthetic" for v in got.values() for t in v)


def test_parse_segment():
    assert parse_segment("/a/b:c.csv:12") == ("/a/b:c.csv", 12)
    assert parse_segment("") is None and parse_segment("file.csv") is None


def test_interact_per_clip_file_attaches_by_official_name(tmp_path: Path):
    """InterAct names a clip ``<sequence>_<first frame>`` (official_clip_name, which align
    writes as ``official_name``); its per-clip text file attaches to that clip even where our
    clip id differs (two clips start at frame 120 here, so ours carry the stop frame too),
    and to no other clip of the sequence. Guards: without the official name such a file
    attached nowhere ("names no clip or sequence")."""
    from pipeline.motion.clips import official_clip_name

    seq = "intercap/Sub01_Object01_Seg_0_suitcase"
    native = seq.split("/", 1)[1]
    rows = [clip(f"{seq}_{a}_{b}", a, b, sequence=seq, official_name=official_clip_name(native, a, "intercap"))
            for a, b in ((0, 120), (120, 260), (120, 300))]
    rows.append(clip(f"{seq}_300", 300, 420, sequence=seq, official_name=official_clip_name(native, 300, "intercap")))
    folder = tmp_path / "texts"
    folder.mkdir()
    (folder / f"{native}_300.txt").write_bytes(
        b"A person drags the suitcase.#a/DET person/NOUN drag/VERB the/DET suitcase/NOUN#0.0#0.0")
    (folder / f"{native}_0.txt").write_bytes(
        b"A person lifts the suitcase.#a/DET#0.0#0.0\rSomeone raises a suitcase.#someone/PRON#0.0#0.0")
    (folder / f"{native}_7.txt").write_bytes(b"Nothing starts here.#x/X#0.0#0.0")
    got, unmatched = user_texts(rows, *read_annotations(folder))
    assert {sid: [t.text for t in ts] for sid, ts in got.items()} == {
        f"{seq}_0_120": ["A person lifts the suitcase.", "Someone raises a suitcase."],
        f"{seq}_300": ["A person drags the suitcase."],
    }
    assert [(Path(i.file).name, "official InterAct name" in i.reason) for i in unmatched] == [(f"{native}_7.txt", True)]
