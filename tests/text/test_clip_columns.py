from __future__ import annotations

from pipeline.text.attach import ClipText
from pipeline.text.clip_columns import annotate_clips, clip_columns, summary, text_rows, text_table
from pipeline.text.offline import OfflineAnnotator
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
    assert cols["s/a"]["text_backend"] == ann.name and cols["s/a"]["text_rephrased"] == []
    assert cols["s/b"] == {"text": [], "text_origin": [], "text_rephrased": [], "text_simplified": [],
                           "action": "", "text_backend": ""}
    rows = [r for sid in texts for r in text_rows(sid, texts[sid], answers[sid], ACTION_LABELS)]
    table = text_table(rows)
    assert table.num_rows == 4 and table.column("line").to_pylist() == [2, 0, 2, 0]
    figures = summary(cols, rows, ACTION_LABELS)
    assert figures["clips_with_text"] == 2 and figures["clips_without_text"] == 1
    assert figures["texts_by_origin"] == {"user": 2, "humanml3d": 0, "source": 0, "synthetic": 2}
    assert figures["label_distribution"]["Sit"] == 2
    assert figures["rule_agreement"]["rule_fired"] == 4
