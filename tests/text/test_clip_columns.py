from __future__ import annotations

from pipeline.text.attach import ClipText
from pipeline.text.clip_columns import annotate_clips, clip_columns, summary, text_rows, text_table
from pipeline.text.offline import OfflineAnnotator
from pipeline.text.records import clip_action
from schemas.annotate import ACTION_LABELS


def test_columns_rows_and_figures(bow_encoder):
    texts = {"s/a": [ClipText("A person sits on the chair.", "user", "f.csv", 2),
                     ClipText("A person sits down on the chair.", "synthetic")],
             "s/a_x0": [ClipText("A person sits on the chair.", "user", "f.csv", 2),
                        ClipText("A person sits down on the chair.", "synthetic")],
             "s/b": []}
    ann = OfflineAnnotator(encoder=bow_encoder)
    answers = annotate_clips(ann, texts, {"s/a": "chair", "s/a_x0": "chair", "s/b": "box"})
    assert len(bow_encoder.calls[0]) == 2  # the augmented copy is not asked again
    cols = {sid: clip_columns(texts[sid], answers[sid], ACTION_LABELS) for sid in texts}
    assert cols["s/a"] == cols["s/a_x0"]
    assert cols["s/a"]["action"] == "Sit" and cols["s/a"]["text_origin"] == ["user", "synthetic"]
    assert cols["s/a"]["action_origin"] == "text"
    assert cols["s/a"]["text_backend"] == ann.name and cols["s/a"]["text_rephrased"] == []
    assert cols["s/b"] == {"text": [], "text_origin": [], "text_rephrased": [], "text_simplified": [],
                           "action": "", "action_origin": "", "text_backend": ""}
    rows = [r for sid in texts for r in text_rows(sid, texts[sid], answers[sid], ACTION_LABELS)]
    table = text_table(rows)
    assert table.num_rows == 4 and table.column("line").to_pylist() == [2, 0, 2, 0]
    figures = summary(cols, rows, ACTION_LABELS)
    assert figures["clips_with_text"] == 2 and figures["clips_without_text"] == 1
    assert figures["texts_by_origin"] == {"user": 2, "humanml3d": 0, "source": 0, "synthetic": 2}
    assert figures["label_distribution"]["Sit"] == 2
    assert figures["rule_agreement"]["rule_fired"] == 4


def test_the_sources_own_action_label_wins_where_it_is_a_label(bow_encoder):
    texts = {"s/a": [ClipText("A person sits on the chair.", "source")], "s/b": [ClipText("A person sits on the chair.", "source")],
             "s/c": [ClipText("A person sits on the chair.", "source")], "s/d": []}
    answers = annotate_clips(OfflineAnnotator(encoder=bow_encoder), texts, dict.fromkeys(texts, "chair"))
    # InterAct's action.txt writes the label lower-cased; "Bowling" is an official label that is not ours
    shipped = {"s/a": "move", "s/b": "Bowling", "s/c": "", "s/d": "Lift"}
    cols = {sid: clip_columns(texts[sid], answers[sid], ACTION_LABELS, shipped[sid]) for sid in texts}
    assert [(cols[s]["action"], cols[s]["action_origin"]) for s in texts] == [
        ("Move", "source"), ("Sit", "text"), ("Sit", "text"), ("Lift", "source")]
    rows = [r for sid in texts for r in text_rows(sid, texts[sid], answers[sid], ACTION_LABELS)]
    text_labels = {sid: clip_action(answers[sid], ACTION_LABELS) for sid in texts}
    figures = summary(cols, rows, ACTION_LABELS, shipped, text_labels)
    # s/a's texts say Sit where its source says Move: judged, disagrees; s/d has no text to judge
    assert figures["source_actions"] == {"clips": 3, "used": 2, "outside_labels": ["Bowling"],
                                         "text_label_agrees": 0, "text_label_judged": 1}
    assert figures["label_distribution"]["Move"] == 1 and figures["label_distribution"]["Lift"] == 1
